/*
 * kg_tanh.h: the hyperbolic tangent of every kanegen-generated C file (the smooth
 * Coulomb friction Fc tanh(qd/eps)). Plain C99 (and C++), copied unchanged into each
 * generated package and included by <robot>.c and <robot>_simd.h; static inline, no
 * state, no symbol.
 *
 *   kg_tanh(x)              tanh(x) without data-dependent branches, in a few ulp;
 *   kg_tanh_array(x, n)     x[i] = kg_tanh(x[i]) for i < n, the n values on W-lane
 *                           vectors (GCC/Clang vector extension; W = 4 with AVX, also
 *                           with AVX-512F: 512-bit lanes measured slower inside scalar
 *                           code; 2 with SSE2 or NEON; KG_TANH_SCALAR or another
 *                           compiler: a loop) so the n tanh of a function cost about n/W
 *                           (the generated C evaluates every tanh(qd_i/eps_i) of a
 *                           function with one call); a plain loop elsewhere;
 *   KG_TANH_VECTOR(name, vd, vu)  defines vd name(vd x), the lane-wise kg_tanh on the
 *                           vector type vd (vu: the same bits as uint64_t lanes); the
 *                           SIMD header's kg_vtanh is one.
 *
 * libm's tanh calls exp/expm1 behind branches on the size of x (about 20 ns a call
 * here, as much as the rest of a 7-joint friction term). Here, with a = min(|x|, 20):
 *   E = expm1(2a) = 2^k (e^r - 1) + (2^k - 1),  2a = k ln2 + r, |r| <= ln2/2 (+ 1 ulp)
 *   (k by the 1.5 * 2^52 shifter, whose low bits are then k: no rounding instruction,
 *   no conversion; Cody-Waite: ln2 in two parts, k ln2_hi exact for k <= 58),
 *   e^r - 1 = r + r^2 P(r), P the Taylor polynomial to r^13 (truncation < 0.13 ulp),
 *   evaluated by Estrin's scheme (4 levels instead of 11 dependent steps),
 *   tanh(a) = E / (E + 2) below tanh = 1/2 (E < 2), 1 - 2 / (E + 2) above it,
 * then the sign of x is copied on (so tanh(-0) = -0). E/(E + 2) has no cancellation at
 * small a (tanh(x) = x for tiny and subnormal x); 1 - 2/(E + 2) keeps the result
 * monotone where E + 2 rounds (a > 18) and rounds to exactly 1 from a = 19.06 on (the
 * clamp at 20 keeps 2^k finite; tanh(+-inf) = +-1). The two forms share one division
 * and are chosen by a select, as NaN -> NaN is. Error <= 3 ulp against libm's tanh
 * (itself within about 1 ulp) and <= 2.5 ulp against tanh at 120 bits, scalar and
 * vector alike (tests/test_tanh.py: millions of points, every magnitude, special values).
 */
#ifndef KG_TANH_H
#define KG_TANH_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#define KG_TANH_INV_LN2 1.44269504088896338700e+00
#define KG_TANH_LN2_HI 6.93147180369123816490e-01   /* trailing bits zero */
#define KG_TANH_LN2_LO 1.90821492927058770002e-10
#define KG_TANH_SHIFTER 6755399441055744.0          /* 1.5 * 2^52 */

/* P(r) = sum_{j=0}^{11} r^j / (j + 2)!, Estrin: pairs, then quadruples, then eights. */
#define KG_TANH_POLY(r, r2, r4, r8)                                                   \
    ((5.00000000000000000000e-01 + (r) * 1.66666666666666666667e-01)                \
     + (r2) * (4.16666666666666666667e-02 + (r) * 8.33333333333333333333e-03)       \
     + (r4) * ((1.38888888888888888889e-03 + (r) * 1.98412698412698412698e-04)      \
               + (r2) * (2.48015873015873015873e-05 + (r) * 2.75573192239858906526e-06)) \
     + (r8) * ((2.75573192239858906526e-07 + (r) * 2.50521083854417187751e-08)      \
               + (r2) * (2.08767569878680989792e-09 + (r) * 1.60590438368216145994e-10)))

static inline double kg_tanh(double x)
{
    double a, y, kk, k, r, r2, r4, p, em1, scale, e, d, t;
    uint64_t bits;

    a = fabs(x);
    a = a < 20.0 ? a : 20.0;                            /* NaN -> 20, fixed below */
    y = a + a;
    kk = y * KG_TANH_INV_LN2 + KG_TANH_SHIFTER;         /* low bits: k, 0 <= k <= 58 */
    k = kk - KG_TANH_SHIFTER;
    r = (y - k * KG_TANH_LN2_HI) - k * KG_TANH_LN2_LO;
    r2 = r * r;
    r4 = r2 * r2;
    p = KG_TANH_POLY(r, r2, r4, r4 * r4);
    em1 = r + r2 * p;                                   /* e^r - 1 */
    memcpy(&bits, &kk, sizeof bits);
    bits = (bits + 1023) << 52;                         /* 2^k */
    memcpy(&scale, &bits, sizeof scale);
    e = scale * em1 + (scale - 1.0);                    /* expm1(2a) */
    d = 1.0 / (e + 2.0);
    t = e < 2.0 ? e * d : 1.0 - (d + d);                /* a select, not a branch */
    t = copysign(t, x);
    return x == x ? t : x;
}

/* The same steps on vectors; comparisons give all-ones lanes, selects are bit blends. */
#define KG_TANH_VECTOR(name, vd, vu)                                                  \
    static inline vd name(vd x)                                                       \
    {                                                                                 \
        const vu magnitude = (vu)x & (uint64_t)0x7fffffffffffffffULL;                 \
        const vu sign = (vu)x ^ magnitude;                                            \
        vd a = (vd)magnitude, y, kk, k, r, r2, r4, p, em1, scale, e, d, t;            \
        vu small, big, nan;                                                           \
        big = (vu)(a < 20.0);                                                         \
        nan = (vu)(x != x);                                                           \
        a = (vd)(((vu)a & big) | ((vu)((vd)(sign ^ sign) + 20.0) & ~big));             \
        y = a + a;                                                                    \
        kk = y * KG_TANH_INV_LN2 + KG_TANH_SHIFTER;                                   \
        k = kk - KG_TANH_SHIFTER;                                                     \
        r = (y - k * KG_TANH_LN2_HI) - k * KG_TANH_LN2_LO;                            \
        r2 = r * r;                                                                   \
        r4 = r2 * r2;                                                                 \
        p = KG_TANH_POLY(r, r2, r4, r4 * r4);                                         \
        em1 = r + r2 * p;                                                             \
        scale = (vd)(((vu)kk + 1023) << 52);                                          \
        e = scale * em1 + (scale - 1.0);                                              \
        d = 1.0 / (e + 2.0);                                                          \
        small = (vu)(e < 2.0);                                                        \
        t = (vd)(((vu)(e * d) & small) | ((vu)(1.0 - (d + d)) & ~small));             \
        t = (vd)((vu)t | sign);                                                       \
        return (vd)(((vu)x & nan) | ((vu)t & ~nan));                                  \
    }

#if (defined(__GNUC__) || defined(__clang__)) && !defined(KG_TANH_SCALAR)
#if defined(__AVX__)                                /* also with AVX-512: see above */
#define KG_TANH_W 4
#elif defined(__SSE2__) || defined(__ARM_NEON) || defined(__aarch64__)
#define KG_TANH_W 2
#endif
#endif

#if defined(KG_TANH_W)
__extension__ typedef double kg_tanh_vd __attribute__((vector_size(8 * KG_TANH_W)));
__extension__ typedef uint64_t kg_tanh_vu __attribute__((vector_size(8 * KG_TANH_W)));
KG_TANH_VECTOR(kg_tanh_vector, kg_tanh_vd, kg_tanh_vu)

__attribute__((always_inline)) static inline void kg_tanh_array(double *x, int n)
{
    kg_tanh_vd v;
    int i;

    for (i = 0; i + KG_TANH_W <= n; i += KG_TANH_W) {
        memcpy(&v, x + i, sizeof v);
        v = kg_tanh_vector(v);
        memcpy(x + i, &v, sizeof v);
    }
    if (i < n) {                                        /* the rest on one zero-padded vector */
        memset(&v, 0, sizeof v);
        memcpy(&v, x + i, (size_t)(n - i) * sizeof(double));
        v = kg_tanh_vector(v);
        memcpy(x + i, &v, (size_t)(n - i) * sizeof(double));
    }
}
#else
static inline void kg_tanh_array(double *x, int n)
{
    int i;

    for (i = 0; i < n; ++i)
        x[i] = kg_tanh(x[i]);
}
#endif

#endif /* KG_TANH_H */
