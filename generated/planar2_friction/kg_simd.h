/*
 * kg_simd.h: W-lane double vectors for the SIMD variants of the generated functions
 * (<robot>_simd.h). Plain C99 with the GCC/Clang vector extension, copied unchanged
 * into each generated package; everything is static inline (no state, no symbol).
 *
 *   KG_SIMD_W  lanes: 8 with AVX-512F, 4 with AVX, 2 with SSE2 or NEON, chosen from
 *              the compiler's target macros (so by -march=native at build time);
 *              1 (no SIMD) for other targets, other compilers, or when the build
 *              defines KG_SIMD=0 (kanegen does so for KANEGEN_SIMD=0). A build may
 *              define KG_SIMD_W itself (2, 4 or 8; wider than the target's registers
 *              compiles to several registers per vector).
 *   kg_vd      W doubles (lane l of element k of an input: in[k][l]); kg_vu the
 *              same bits as unsigned 64-bit integers.
 *
 * The generated SIMD bodies are the scalar straight-line programs printed with kg_vd
 * for double: + - * / and comparisons are lane-wise vector operations (a scalar
 * operand is broadcast), and every function call is one of the kg_v* below. Each
 * lane computes what the scalar code computes for its state: kg_vsincos is
 * kg_sincos (kg_sincos.h) lane-wise with the same reduction, polynomials and
 * quadrant masks, its libm branch replaced by a blend of the (rare) lanes with
 * |x| >= 2^19 pi/2 or non-finite x; sqrt is the correctly rounded vector sqrt;
 * kg_vtanh is kg_tanh (kg_tanh.h) lane-wise; pow and the other transcendental
 * functions call libm lane by lane (they occur in the control laws only).
 * Results equal the scalar code's up to the compiler's multiply-add contraction.
 */
#ifndef KG_SIMD_H
#define KG_SIMD_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#ifndef KG_SIMD
#define KG_SIMD 1
#endif

#if defined(KG_SIMD_W)
/* given by the build (e.g. -DKG_SIMD_W=4 to measure narrower lanes); 1 disables */
#elif KG_SIMD && (defined(__GNUC__) || defined(__clang__))
#if defined(__AVX512F__)
#define KG_SIMD_W 8
#elif defined(__AVX__)
#define KG_SIMD_W 4
#elif defined(__SSE2__) || defined(__ARM_NEON) || defined(__aarch64__)
#define KG_SIMD_W 2
#else
#define KG_SIMD_W 1
#endif
#else
#define KG_SIMD_W 1
#endif

#if KG_SIMD_W > 1

#if defined(__SSE2__)
#include <immintrin.h>
#endif

__extension__ typedef double kg_vd __attribute__((vector_size(8 * KG_SIMD_W)));
__extension__ typedef uint64_t kg_vu __attribute__((vector_size(8 * KG_SIMD_W)));
__extension__ typedef int64_t kg_vi __attribute__((vector_size(8 * KG_SIMD_W)));

/* Every lane x. */
static inline kg_vd kg_vset(double x)
{
    kg_vd v = {0};
    return v + x;
}

/* Lane-wise bit select: mask lanes (all ones) from a, the others from b. */
static inline kg_vd kg_vblend(kg_vu mask, kg_vd a, kg_vd b)
{
    return (kg_vd)(((kg_vu)a & mask) | ((kg_vu)b & ~mask));
}

static inline kg_vd kg_vfabs(kg_vd x)
{
    return (kg_vd)((kg_vu)x & (uint64_t)0x7fffffffffffffffULL);
}

/* sign(x) in {-1, 0, 1} (0 for NaN), as the scalar ((x > 0) - (x < 0)). */
static inline kg_vd kg_vsign(kg_vd x)
{
    const kg_vu one = (kg_vu)kg_vset(1.0);
    return (kg_vd)(one & (kg_vu)(x > 0.0)) - (kg_vd)(one & (kg_vu)(x < 0.0));
}

/* Whether any lane of a mask is set. */
static inline int kg_vany(kg_vu mask)
{
#if defined(__AVX512F__) && KG_SIMD_W == 8
    return _mm512_test_epi64_mask((__m512i)mask, (__m512i)mask) != 0;
#elif defined(__AVX__) && KG_SIMD_W == 4
    return !_mm256_testz_si256((__m256i)mask, (__m256i)mask);
#elif defined(__SSE4_1__) && KG_SIMD_W == 2
    return !_mm_testz_si128((__m128i)mask, (__m128i)mask);
#else
    uint64_t any = 0;
    int l;
    for (l = 0; l < KG_SIMD_W; ++l)
        any |= mask[l];
    return any != 0;
#endif
}

/* Round to the nearest integer, ties to even (nearbyint in the default mode). */
static inline kg_vd kg_vround(kg_vd x)
{
#if defined(__AVX512F__) && KG_SIMD_W == 8
    return (kg_vd)_mm512_roundscale_pd((__m512d)x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
#elif defined(__AVX__) && KG_SIMD_W == 4
    return (kg_vd)_mm256_round_pd((__m256d)x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
#elif defined(__SSE4_1__) && KG_SIMD_W == 2
    return (kg_vd)_mm_round_pd((__m128d)x, _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
#else
    kg_vd r;
    int l;
    for (l = 0; l < KG_SIMD_W; ++l)
        r[l] = nearbyint(x[l]);
    return r;
#endif
}

static inline kg_vd kg_vsqrt(kg_vd x)
{
#if defined(__AVX512F__) && KG_SIMD_W == 8
    return (kg_vd)_mm512_sqrt_pd((__m512d)x);
#elif defined(__AVX__) && KG_SIMD_W == 4
    return (kg_vd)_mm256_sqrt_pd((__m256d)x);
#elif defined(__SSE2__) && KG_SIMD_W == 2
    return (kg_vd)_mm_sqrt_pd((__m128d)x);
#else
    kg_vd r;
    int l;
    for (l = 0; l < KG_SIMD_W; ++l)
        r[l] = sqrt(x[l]);
    return r;
#endif
}

/*
 * Rows <-> lanes for a full block of W states: kg_vload_rows sets dst[k][l] =
 * src[l * stride + k] and kg_vstore_rows sets dst[l * stride + k] = src[k][l], for
 * k < size and every lane l. With AVX-512 (W = 8), 8 x 8 tiles are transposed in
 * registers (unpack, then two rounds of 128-bit lane shuffles) with masked loads and
 * stores at a row's end; with AVX (W = 4), 4 x 4 tiles (kg_vtranspose4_from) and plain
 * loops for the last size % 4 entries; so no byte outside the rows is touched.
 * Elsewhere plain loops.
 */
#if defined(__AVX512F__) && KG_SIMD_W == 8
static inline void kg_vtranspose8(__m512d r[8])
{
    __m512d t[8], u[8];
    int i;
    for (i = 0; i < 4; ++i) {
        t[2 * i] = _mm512_unpacklo_pd(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_pd(r[2 * i], r[2 * i + 1]);
    }
    for (i = 0; i < 2; ++i) {   /* rows 4i..4i+3 */
        u[4 * i] = _mm512_shuffle_f64x2(t[4 * i], t[4 * i + 2], 0x88);
        u[4 * i + 1] = _mm512_shuffle_f64x2(t[4 * i], t[4 * i + 2], 0xDD);
        u[4 * i + 2] = _mm512_shuffle_f64x2(t[4 * i + 1], t[4 * i + 3], 0x88);
        u[4 * i + 3] = _mm512_shuffle_f64x2(t[4 * i + 1], t[4 * i + 3], 0xDD);
    }
    r[0] = _mm512_shuffle_f64x2(u[0], u[4], 0x88);
    r[4] = _mm512_shuffle_f64x2(u[0], u[4], 0xDD);
    r[2] = _mm512_shuffle_f64x2(u[1], u[5], 0x88);
    r[6] = _mm512_shuffle_f64x2(u[1], u[5], 0xDD);
    r[1] = _mm512_shuffle_f64x2(u[2], u[6], 0x88);
    r[5] = _mm512_shuffle_f64x2(u[2], u[6], 0xDD);
    r[3] = _mm512_shuffle_f64x2(u[3], u[7], 0x88);
    r[7] = _mm512_shuffle_f64x2(u[3], u[7], 0xDD);
}
#endif

#if defined(__AVX__) && KG_SIMD_W == 4
/* r[j] = (p0[j], p1[j], p2[j], p3[j]), j < 4, from 4 doubles at each p_i: the 128-bit
   halves by loads with an insert from memory (a load, no shuffle: on Zen 1 a 256-bit
   lane shuffle costs several), then one unpack round, 4 shuffles per 4 x 4 tile. */
static inline void kg_vtranspose4_from(const double *p0, const double *p1, const double *p2,
                                       const double *p3, __m256d r[4])
{
    const __m256d t0 = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p0)),
                                            _mm_loadu_pd(p2), 1);
    const __m256d t1 = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p1)),
                                            _mm_loadu_pd(p3), 1);
    const __m256d t2 = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p0 + 2)),
                                            _mm_loadu_pd(p2 + 2), 1);
    const __m256d t3 = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(p1 + 2)),
                                            _mm_loadu_pd(p3 + 2), 1);
    r[0] = _mm256_unpacklo_pd(t0, t1);
    r[1] = _mm256_unpackhi_pd(t0, t1);
    r[2] = _mm256_unpacklo_pd(t2, t3);
    r[3] = _mm256_unpackhi_pd(t2, t3);
}
#endif

static inline void kg_vload_rows(kg_vd *dst, const double *src, long stride, long size)
{
#if defined(__AVX512F__) && KG_SIMD_W == 8
    __m512d r[8];
    long k;
    int l, j, n;
    for (k = 0; k < size; k += 8) {
        n = size - k < 8 ? (int)(size - k) : 8;
        for (l = 0; l < 8; ++l)
            r[l] = _mm512_maskz_loadu_pd((__mmask8)((1u << n) - 1u), src + l * stride + k);
        kg_vtranspose8(r);
        for (j = 0; j < n; ++j)
            dst[k + j] = (kg_vd)r[j];
    }
#elif defined(__AVX__) && KG_SIMD_W == 4
    const long whole = size & ~3L;   /* the 4 x 4 tiles; then size % 4 entries */
    __m256d r[4];
    long k;
    int l, j;
    for (k = 0; k < whole; k += 4) {
        kg_vtranspose4_from(src + k, src + stride + k, src + 2 * stride + k,
                            src + 3 * stride + k, r);
        for (l = 0; l < 4; ++l)
            dst[k + l] = (kg_vd)r[l];
    }
    for (j = 0; j < (int)(size & 3); ++j)   /* a bound gcc sees is below 4 */
        for (l = 0; l < 4; ++l)
            dst[whole + j][l] = src[l * stride + whole + j];
#else
    long k;
    int l;
    for (l = 0; l < KG_SIMD_W; ++l)
        for (k = 0; k < size; ++k)
            dst[k][l] = src[l * stride + k];
#endif
}

#if defined(__AVX512F__) && KG_SIMD_W == 8
/* r[l][j] = a[j][l] for 8 vectors a in memory: the first round (256-bit halves) by loads
   with an insert from memory, which a shuffle port does not execute, then the unpack and
   the 128-bit lane round: 16 shuffles instead of kg_vtranspose8's 24 (the bound of the
   output transposition of M and C). */
static inline void kg_vtranspose8_from(const kg_vd *a, __m512d r[8])
{
    const double *d = (const double *)a;
    __m512d t[8], x, y;
    int h, i;
    for (h = 0; h < 2; ++h) {   /* lanes 4h..4h+3 */
        for (i = 0; i < 4; ++i) {   /* t[4h + i] = [a_j[4h..4h+3] | a_{j+2}[4h..4h+3]] */
            const int j = i < 2 ? i : i + 2;   /* 0, 1, 4, 5 */
            t[4 * h + i] = _mm512_insertf64x4(
                _mm512_castpd256_pd512(_mm256_loadu_pd(d + 8 * j + 4 * h)),
                _mm256_loadu_pd(d + 8 * (j + 2) + 4 * h), 1);
        }
    }
    for (h = 0; h < 2; ++h) {
        x = _mm512_unpacklo_pd(t[4 * h], t[4 * h + 1]);       /* (a0, a1), (a2, a3) */
        y = _mm512_unpacklo_pd(t[4 * h + 2], t[4 * h + 3]);   /* (a4, a5), (a6, a7) */
        r[4 * h] = _mm512_shuffle_f64x2(x, y, 0x88);
        r[4 * h + 2] = _mm512_shuffle_f64x2(x, y, 0xDD);
        x = _mm512_unpackhi_pd(t[4 * h], t[4 * h + 1]);
        y = _mm512_unpackhi_pd(t[4 * h + 2], t[4 * h + 3]);
        r[4 * h + 1] = _mm512_shuffle_f64x2(x, y, 0x88);
        r[4 * h + 3] = _mm512_shuffle_f64x2(x, y, 0xDD);
    }
}
#endif

static inline void kg_vstore_rows(double *dst, long stride, const kg_vd *src, long size)
{
#if defined(__AVX512F__) && KG_SIMD_W == 8
    __m512d r[8];
    long k;
    int l, j, n;
    for (k = 0; k < size; k += 8) {
        n = size - k < 8 ? (int)(size - k) : 8;
        if (n == 8) {
            kg_vtranspose8_from(src + k, r);
            for (l = 0; l < 8; ++l)
                _mm512_storeu_pd(dst + l * stride + k, r[l]);
            continue;
        }
        for (j = 0; j < 8; ++j)
            r[j] = j < n ? (__m512d)src[k + j] : _mm512_setzero_pd();
        kg_vtranspose8(r);
        for (l = 0; l < 8; ++l)
            _mm512_mask_storeu_pd(dst + l * stride + k, (__mmask8)((1u << n) - 1u), r[l]);
    }
#elif defined(__AVX__) && KG_SIMD_W == 4
    const double *lanes = (const double *)src;   /* src[k][l] at lanes[4 * k + l] */
    const long whole = size & ~3L;
    __m256d r[4];
    long k;
    int l, j;
    for (k = 0; k < whole; k += 4) {
        kg_vtranspose4_from(lanes + 4 * k, lanes + 4 * k + 4, lanes + 4 * k + 8,
                            lanes + 4 * k + 12, r);
        for (l = 0; l < 4; ++l)
            _mm256_storeu_pd(dst + l * stride + k, r[l]);
    }
    for (l = 0; l < 4; ++l)
        for (j = 0; j < (int)(size & 3); ++j)
            dst[l * stride + whole + j] = src[whole + j][l];
#else
    long k;
    int l;
    for (l = 0; l < KG_SIMD_W; ++l)
        for (k = 0; k < size; ++k)
            dst[l * stride + k] = src[k][l];
#endif
}

/*
 * The rows of consecutive blocks to one contiguous output, a whole line of the output
 * (KG_VLINE doubles, KG_VLINE_BYTES-aligned: a 64-byte cache line on x86 whatever the
 * vector width, by 1, 2 or 4 vector stores back to back; 1 double elsewhere) at a time.
 * (With 4 lanes the lines were 32 bytes, so a streamed cache line could leave in halves
 * from two blocks; whole lines measured panda's M 0.60 -> 0.58 of the scalar loop on an
 * AVX2 Zen 1, after the 4 x 4 transposes had taken it from 0.74 to 0.60.) The caller
 * transposes a block into `stage` (KG_VLINE_BYTES-aligned) at dst's offset in its line,
 * kg_vline_offset(dst), after the `carry` doubles left by the previous block, which
 * are the output just before dst: the stage's lines are then the output's lines, and
 * kg_vlines writes every whole one by aligned vector stores (and loads it aligned),
 * by a non-temporal (streaming) store when `stream`: that writes memory without first
 * reading the line into the cache (no write-allocate), so an output larger than the
 * cache costs its bytes once instead of twice and does not evict the inputs. The last,
 * partial line moves to the stage's front (the next block's carry); kg_vlines_flush
 * writes it by plain stores after the last block. So only a run's first and last lines
 * are partial; a line split across two blocks is not written twice with plain stores
 * (with out= 16 bytes past a line, numpy's usual alignment, that cost panda's M a read
 * of the line from memory per block: 48 ns per state instead of 34). The first `skip`
 * doubles of the stage are not the run's (it starts inside a line); kg_vlines clears
 * skip once a line is written. Streaming stores are weakly ordered:
 * kg_vstream_fence() before another thread may read the output.
 */
#if defined(__SSE2__)
#define KG_VLINE 8   /* a 64-byte cache line, whatever the vector width */
#else
#define KG_VLINE 1
#endif
#define KG_VLINE_BYTES (8 * KG_VLINE)

/* dst's offset in its line, in doubles (dst 8-byte aligned). */
static inline long kg_vline_offset(const double *dst)
{
    return (long)(((uintptr_t)dst % KG_VLINE_BYTES) / 8u);
}

/* Line j of stage to line j of `line` (both aligned); doubles [from, KG_VLINE) only
   when from > 0 (plain stores). */
static inline void kg_vline_store(double *line, const double *stage, long from, int stream)
{
#if defined(__AVX512F__)
    if (from > 0) {
        const __mmask8 mask = (__mmask8)(0xffu << from);
        _mm512_mask_store_pd(line, mask, _mm512_load_pd(stage));
    }
    else if (stream) {
        _mm512_stream_pd(line, _mm512_load_pd(stage));
    }
    else {
        _mm512_store_pd(line, _mm512_load_pd(stage));
    }
#elif defined(__AVX__)   /* the line's two halves back to back: one full line to memory */
    if (from > 0) {
        for (; from < KG_VLINE; ++from)
            line[from] = stage[from];
    }
    else if (stream) {
        _mm256_stream_pd(line, _mm256_load_pd(stage));
        _mm256_stream_pd(line + 4, _mm256_load_pd(stage + 4));
    }
    else {
        _mm256_store_pd(line, _mm256_load_pd(stage));
        _mm256_store_pd(line + 4, _mm256_load_pd(stage + 4));
    }
#elif defined(__SSE2__)
    int j;
    if (from > 0) {
        for (; from < KG_VLINE; ++from)
            line[from] = stage[from];
    }
    else if (stream) {
        for (j = 0; j < KG_VLINE; j += 2)
            _mm_stream_pd(line + j, _mm_load_pd(stage + j));
    }
    else {
        for (j = 0; j < KG_VLINE; j += 2)
            _mm_store_pd(line + j, _mm_load_pd(stage + j));
    }
#else
    (void)stream;
    for (; from < KG_VLINE; ++from)
        line[from] = stage[from];
#endif
}

/* stage[*skip .. n) to line[*skip .. n) (line: the aligned start of dst's line), whole
   lines only; the rest (n % KG_VLINE doubles) to carry[0 ..) (the next block's stage,
   or stage itself): returns its count. */
static inline long kg_vlines(double *line, const double *stage, long n, long *skip,
                             int stream, double *carry)
{
    const long whole = n / KG_VLINE, rest = n - whole * KG_VLINE;
    long j;
    if (whole > 0) {
        kg_vline_store(line, stage, *skip, stream);
        *skip = 0;
    }
    for (j = 1; j < whole; ++j)
        kg_vline_store(line + j * KG_VLINE, stage + j * KG_VLINE, 0, stream);
    if (carry != stage || whole > 0) {
        for (j = 0; j < rest; ++j)
            carry[j] = stage[whole * KG_VLINE + j];
    }
    return rest;
}

/* The carry stage[skip .. carry) to line[skip .. carry) by plain stores. */
static inline void kg_vlines_flush(double *line, const double *stage, long carry, long skip)
{
    for (; skip < carry; ++skip)
        line[skip] = stage[skip];
}

/* Prefetch the lines of src[0 .. n) into the cache (a hint: never faults). */
static inline void kg_vprefetch(const double *src, long n)
{
    uintptr_t at = (uintptr_t)src & ~(uintptr_t)63, end = (uintptr_t)src + (uintptr_t)n * 8u;
    for (; at < end; at += 64)
        __builtin_prefetch((const void *)at, 0, 3);
}

static inline void kg_vstream_fence(void)
{
#if defined(__SSE2__)
    _mm_sfence();
#endif
}

/* libm lane by lane: kg_v<name>(x) and kg_v<name>(x, y) (sin and cos: kg_vsin, kg_vcos). */
#define KG_VLANES1(name)                                                      \
    static inline kg_vd kg_v##name(kg_vd x)                                   \
    {                                                                         \
        kg_vd r;                                                              \
        int l;                                                                \
        for (l = 0; l < KG_SIMD_W; ++l)                                       \
            r[l] = name(x[l]);                                                \
        return r;                                                             \
    }
#define KG_VLANES2(name)                                                      \
    static inline kg_vd kg_v##name(kg_vd x, kg_vd y)                          \
    {                                                                         \
        kg_vd r;                                                              \
        int l;                                                                \
        for (l = 0; l < KG_SIMD_W; ++l)                                       \
            r[l] = name(x[l], y[l]);                                          \
        return r;                                                             \
    }
KG_VLANES1(tan)
KG_VLANES1(exp)
KG_VLANES1(expm1)
KG_VLANES1(log)
KG_VLANES1(log1p)
KG_VLANES1(sinh)
KG_VLANES1(cosh)
KG_VLANES1(asin)
KG_VLANES1(acos)
KG_VLANES1(atan)
KG_VLANES1(cbrt)
KG_VLANES1(erf)
KG_VLANES2(pow)
KG_VLANES2(atan2)
KG_VLANES2(hypot)
KG_VLANES2(fmax)
KG_VLANES2(fmin)

/* tanh: kg_tanh (kg_tanh.h) on the lanes, the same steps (issue 13, helper real13). */
#include "kg_tanh.h"
KG_TANH_VECTOR(kg_vtanh, kg_vd, kg_vu)

/* kg_sincos (kg_sincos.h) lane by lane, branch-free but for lanes out of range. */
static inline void kg_vsincos(kg_vd x, kg_vd *sin_x, kg_vd *cos_x)
{
    const double two_over_pi = 6.36619772367581382433e-01;
    const double pio2_1 = 1.57079632673412561417e+00;
    const double pio2_2 = 6.07710050630396597660e-11;
    const double pio2_3 = 2.02226624871116645580e-21;
    kg_vd k, r, z, s, c;
    kg_vu quadrant, swap, s_out, c_out, out_of_range;
    int l;

    k = kg_vround(x * two_over_pi);
    r = ((x - k * pio2_1) - k * pio2_2) - k * pio2_3;
    z = r * r;
    s = r + r * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03
        + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06
        + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
    c = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02
        + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05
        + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09
        + z * -1.13596475577881948265e-11)))));
    out_of_range = ~(kg_vu)(kg_vfabs(x) < 823549.6);   /* also NaN */
    k = kg_vblend(out_of_range, kg_vset(0.0), k);     /* keep the conversion defined */
    quadrant = (kg_vu)__builtin_convertvector(k, kg_vi);
    swap = (kg_vu){0} - (quadrant & 1);                /* odd: sin <-> cos */
    s_out = (((kg_vu)s & ~swap) | ((kg_vu)c & swap)) ^ ((quadrant & 2) << 62);
    c_out = (((kg_vu)c & ~swap) | ((kg_vu)s & swap)) ^ (((quadrant + 1) & 2) << 62);
    *sin_x = (kg_vd)s_out;
    *cos_x = (kg_vd)c_out;
    if (kg_vany(out_of_range)) {   /* huge, infinite or NaN lanes: libm, as the scalar kernel */
        for (l = 0; l < KG_SIMD_W; ++l) {
            if (out_of_range[l]) {
                (*sin_x)[l] = sin(x[l]);
                (*cos_x)[l] = cos(x[l]);
            }
        }
    }
}

static inline kg_vd kg_vsin(kg_vd x)
{
    kg_vd s, c;
    kg_vsincos(x, &s, &c);
    return s;
}

static inline kg_vd kg_vcos(kg_vd x)
{
    kg_vd s, c;
    kg_vsincos(x, &s, &c);
    return c;
}

#endif /* KG_SIMD_W > 1 */

#endif /* KG_SIMD_H */
