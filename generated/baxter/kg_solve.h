/*
 * kg_solve.h: the LDL^T solve epilogue of the generated functions
 * (codegen.emit.program.Solve): X = (L D L^T)^-1 B on SIMD lanes, after the straight
 * line. Plain C99 (the GCC/Clang vector extension through kg_simd.h; a scalar loop when
 * KG_SIMD_W is 1, e.g. a build defining KG_SIMD=0), copied unchanged into each generated
 * package; compiles as C++11..20.
 *
 *   kg_ldlt_solve(n, m, ld, scale, l, inv_d, b, out)
 *       l      n x n row-major, L's entries below the diagonal (l[i*n + k], k < i; the
 *              others are not read), L unit lower triangular;
 *       inv_d  D^-1 (n);
 *       b      n rows ld apart: B = [B_0 | B_1 | ...], target t's m columns from column
 *              t * w on (w = m rounded up to KG_SOLVE_PAD, ld = w * targets), the
 *              padding columns finite (zero them); n * ld <= KG_SOLVE_MAX; with vector
 *              lanes it is read once (the rows are solved in local vectors), with the
 *              scalar fallback overwritten;
 *       out    the targets' pointers: out[t] (n x m, row-major, out[t][i*m + j]) =
 *              scale * ((L D L^T)^-1 B_t)[i][j].
 *   Rows of b are ld / KG_SIMD_W vectors; the sweeps
 *       y_i = b_i - sum_{k<i} L_ik y_k,  z_i = y_i / D_i,  x_i = z_i - sum_{k>i} L_ki x_k
 *   are one broadcast multiply-add per vector and step (the forward sweep right-looking:
 *   y_k, once known, updates every row below it; the backward one with the term of the
 *   row just solved last: one multiply-add per row on the critical path); row i of
 *   every target is stored as soon as x_i is known (a masked vector store at a row's
 *   end). The call sites pass n, m and ld as constants, so the loops unroll.
 *
 *   kg_ltdl_solve(n, m, ld, scale, targets, parent, end, l, inv_d, b, out)
 *       the same for a kinematic tree, M = L^T D L (L_ij != 0 only for j an ancestor of
 *       i, parent[i] < i the parent of row i, -1 the base; end[j] one past j's last
 *       descendant, or NULL): the sweeps along the tree's paths, leaves first then
 *       from the base; b's targets follow each other (target t's columns from t * m
 *       on, ld >= targets * m), so that fewer vectors hold them.
 *
 *   kg_rows_solve(rows, split, m, ld, scale, targets, count, dst, src, f, b, out)
 *       a row program on b's rows (a KKT system's), count operations: row dst[s] -=
 *       f[s] * row src[s], or *= f[s] where src[s] < 0; the rows below split are the
 *       targets', the others those of the outputs out[targets + t] below them.
 *
 *   KG_SOLVE_ROW8(p, a0, ..., a7) writes 8 entries of b as whole vectors.
 * Results agree with the scalar sweeps up to the compiler's multiply-add contraction.
 */
#ifndef KG_SOLVE_H
#define KG_SOLVE_H

#include "kg_common.h"
#include "kg_simd.h"

/* Row stride unit of b: the widest KG_SIMD_W (AVX-512's 8), so one generated layout
   serves every width. */
#define KG_SOLVE_PAD 8

/* The largest n * ld of the calls (the kernel's rows are local vectors); the generated
   code defines it for its own solves before including this header. */
#ifndef KG_SOLVE_MAX
#define KG_SOLVE_MAX 1024
#endif

/* Aligns b to the vector loads (GCC/Clang; else unaligned loads). */
#if defined(__GNUC__) || defined(__clang__)
#define KG_SOLVE_ALIGNED __attribute__((aligned(64)))
#else
#define KG_SOLVE_ALIGNED
#endif

/* Unrolls the sweeps completely (n and ld are constants at the call sites): GCC's own
   heuristics leave the triangular loops rolled, with a branch per step. */
#if defined(__clang__)
#define KG_SOLVE_UNROLL _Pragma("unroll")
#elif defined(__GNUC__) && __GNUC__ >= 8
#define KG_SOLVE_UNROLL _Pragma("GCC unroll 64")
#else
#define KG_SOLVE_UNROLL
#endif

/* Eight consecutive entries of b (p 64-byte aligned, a multiple of 8 from b's start):
   as whole vectors, so that the kernel's vector loads of them are forwarded from one
   store each; a vector load of several recent scalar stores waits for all of them to
   leave the store buffer. */
#if KG_SIMD_W == 8
#define KG_SOLVE_ROW8(p, a0, a1, a2, a3, a4, a5, a6, a7) do { \
        const kg_vd kg_v0_ = {a0, a1, a2, a3, a4, a5, a6, a7}; \
        memcpy((p), &kg_v0_, sizeof kg_v0_); } while (0)
#elif KG_SIMD_W == 4
#define KG_SOLVE_ROW8(p, a0, a1, a2, a3, a4, a5, a6, a7) do { \
        const kg_vd kg_v0_ = {a0, a1, a2, a3}, kg_v1_ = {a4, a5, a6, a7}; \
        memcpy((p), &kg_v0_, sizeof kg_v0_); memcpy((p) + 4, &kg_v1_, sizeof kg_v1_); \
    } while (0)
#elif KG_SIMD_W == 2
#define KG_SOLVE_ROW8(p, a0, a1, a2, a3, a4, a5, a6, a7) do { \
        const kg_vd kg_v0_ = {a0, a1}, kg_v1_ = {a2, a3}, kg_v2_ = {a4, a5}, \
            kg_v3_ = {a6, a7}; \
        memcpy((p), &kg_v0_, sizeof kg_v0_); memcpy((p) + 2, &kg_v1_, sizeof kg_v1_); \
        memcpy((p) + 4, &kg_v2_, sizeof kg_v2_); memcpy((p) + 6, &kg_v3_, sizeof kg_v3_); \
    } while (0)
#else
#define KG_SOLVE_ROW8(p, a0, a1, a2, a3, a4, a5, a6, a7) do { \
        (p)[0] = a0; (p)[1] = a1; (p)[2] = a2; (p)[3] = a3; \
        (p)[4] = a4; (p)[5] = a5; (p)[6] = a6; (p)[7] = a7; } while (0)
#endif

/* The kernel is kept out of line (GCC still specializes it to the call's constants):
   inlined into a long generated body, panda's forward_dynamics_derivatives measured
   ~100 ns slower (2026-12-15). */
#if defined(__GNUC__) || defined(__clang__)
#define KG_SOLVE_NOINLINE __attribute__((noinline))
#define KG_SOLVE_UNUSED __attribute__((unused))   /* a package calls one of the two */
#else
#define KG_SOLVE_NOINLINE
#define KG_SOLVE_UNUSED
#endif

#if KG_SIMD_W > 1
#include <string.h>

static inline kg_vd kg_solve_load_(const double *p)
{
    kg_vd v;
    memcpy(&v, p, sizeof v);
    return v;
}

/* The first `left` (1..KG_SIMD_W) lanes of v to out: one (masked) vector store, never a
   wider store and a narrower reload (a store-forwarding stall). */
static inline void kg_solve_store_(double *out, kg_vd v, int left)
{
#if KG_SIMD_W == 8 && defined(__AVX512F__)
    _mm512_mask_storeu_pd(out, (__mmask8)((1u << left) - 1u), (__m512d)v);
#elif KG_SIMD_W == 4 && defined(__AVX2__)
    const __m256i lanes = _mm256_set_epi64x(3, 2, 1, 0);
    _mm256_maskstore_pd(out, _mm256_cmpgt_epi64(_mm256_set1_epi64x(left), lanes), (__m256d)v);
#else
    int l;
    if (left == KG_SIMD_W) {
        memcpy(out, &v, sizeof v);
        return;
    }
    for (l = 0; l < left; ++l) {
        out[l] = v[l];
    }
#endif
}

/* Lanes first .. first + count - 1 of v to out[0 .. count - 1] (a tree's packed targets:
   a vector may end one target and start the next). */
static inline void kg_solve_store_from_(double *out, kg_vd v, int first, int count)
{
    if (first == 0) {
        kg_solve_store_(out, v, count);
        return;
    }
#if KG_SIMD_W == 8 && defined(__AVX512F__)
    kg_solve_store_(out, (kg_vd)_mm512_maskz_compress_pd((__mmask8)(0xffu << first),
                                                         (__m512d)v), count);
#else
    {
        double lanes[KG_SIMD_W];
        int k;
        memcpy(lanes, &v, sizeof v);
        for (k = 0; k < count; ++k) {
            out[k] = lanes[first + k];
        }
    }
#endif
}

/* Vector c of row r of packed targets (target t's m columns from t * m on, `columns` in
   all) to the targets' row r: the pieces of it each target holds. */
static inline void kg_solve_store_packed_(double *const *to, int r, int m, int columns,
                                          int c, kg_vd v)
{
    int col = c * KG_SIMD_W;
    const int stop = col + KG_SIMD_W < columns ? col + KG_SIMD_W : columns;
    while (col < stop) {
        const int t = col / m;
        const int hi = (t + 1) * m < stop ? (t + 1) * m : stop;
        kg_solve_store_from_(to[t] + r * m + col - t * m, v, col - c * KG_SIMD_W, hi - col);
        col = hi;
    }
}
#endif

KG_SOLVE_NOINLINE KG_SOLVE_UNUSED static void kg_ldlt_solve(
    int n, int m, int ld, double scale, const double *KG_RESTRICT l,
    const double *KG_RESTRICT inv_d, double *KG_RESTRICT b, double *const *out)
{
    const int width = (m + KG_SOLVE_PAD - 1) / KG_SOLVE_PAD * KG_SOLVE_PAD;   /* a target's */
    int i, k, c;
#if KG_SIMD_W > 1
    kg_vd x[KG_SOLVE_MAX / KG_SIMD_W];   /* the rows, vector g of row i at i * g_n + g */
    const int g_n = ld / KG_SIMD_W;
    KG_SOLVE_UNROLL
    for (i = 0; i < n; ++i) {
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            x[i * g_n + c] = kg_solve_load_(b + i * ld + c * KG_SIMD_W);
        }
    }
    KG_SOLVE_UNROLL
    for (k = 0; k < n; ++k) {              /* L y = b, right-looking: y_k done, update */
        KG_SOLVE_UNROLL
        for (i = k + 1; i < n; ++i) {
            KG_SOLVE_UNROLL
            for (c = 0; c < g_n; ++c) {
                x[i * g_n + c] -= l[i * n + k] * x[k * g_n + c];
            }
        }
    }
    KG_SOLVE_UNROLL
    for (i = n - 1; i >= 0; --i) {         /* z = D^-1 y, L^T x = z; row i out */
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            kg_vd v = inv_d[i] * x[i * g_n + c];
            KG_SOLVE_UNROLL
            for (k = n - 1; k > i; --k) {
                v -= l[k * n + i] * x[k * g_n + c];
            }
            x[i * g_n + c] = v;
            if ((c * KG_SIMD_W) % width < m) {
                kg_solve_store_(out[c * KG_SIMD_W / width] + i * m + (c * KG_SIMD_W) % width,
                                scale * v, m - (c * KG_SIMD_W) % width < KG_SIMD_W
                                ? m - (c * KG_SIMD_W) % width : KG_SIMD_W);
            }
        }
    }
#else   /* the scalar fallback: left to the compiler's unrolling */
    for (c = 0; c < ld; ++c) {
        for (i = 1; i < n; ++i) {
            double v = b[i * ld + c];
            for (k = 0; k < i; ++k) {
                v -= l[i * n + k] * b[k * ld + c];
            }
            b[i * ld + c] = v;
        }
        for (i = n - 1; i >= 0; --i) {
            double v = inv_d[i] * b[i * ld + c];
            for (k = n - 1; k > i; --k) {
                v -= l[k * n + i] * b[k * ld + c];
            }
            b[i * ld + c] = v;
            if (c % width < m) {
                out[c / width][i * m + c % width] = scale * v;
            }
        }
    }
#endif
}

/* The largest ld / KG_SIMD_W of the tree calls: a row's vectors held in registers. */
#define KG_SOLVE_ROW_MAX (KG_SOLVE_MAX / KG_SIMD_W)

/* The tree's form, M = L^T D L (codegen.ldlt.TreeFactors): parent[i] < i the parent of
   row i (-1 the base), l[i*n + j] read for j an ancestor of i only; end[j] one past the
   last descendant of j when every subtree is a contiguous range of rows (depth-first
   order; else end is NULL). Each sweep follows the tree's paths (sum of depths
   multiply-adds a vector instead of n(n - 1)/2), every row summed in registers:
       L^T y = b, leaves first:  y_j = b_j - sum_{i descendant of j} L_ij y_i,
       x_i = y_i / D_i - sum_{j ancestor of i} L_ij x_j,  from the base;
   row i of every target stored as soon as x_i is known. Without end, the first sweep
   is right-looking (y_i, once known, updates its ancestors in memory). */
KG_SOLVE_NOINLINE KG_SOLVE_UNUSED static void kg_ltdl_solve(
    int n, int m, int ld, double scale, int targets, const int *KG_RESTRICT parent,
    const int *KG_RESTRICT end, const double *KG_RESTRICT l, const double *KG_RESTRICT inv_d,
    double *KG_RESTRICT b, double *const *out)
{
    const int columns = m * targets;
    int i, j, c;
#if KG_SIMD_W > 1
    kg_vd x[KG_SOLVE_MAX / KG_SIMD_W];   /* the rows, vector g of row i at i * g_n + g */
    const int g_n = ld / KG_SIMD_W;
    KG_SOLVE_UNROLL
    for (i = 0; i < n; ++i) {
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            x[i * g_n + c] = kg_solve_load_(b + i * ld + c * KG_SIMD_W);
        }
    }
    if (end) {                             /* L^T y = b: leaves first, left-looking */
        for (j = n - 2; j >= 0; --j) {
            kg_vd acc[KG_SOLVE_ROW_MAX];
            kg_vd *const row = x + j * g_n;
            const kg_vd *from = row + g_n;
            const double *f = l + (j + 1) * n + j;
            KG_SOLVE_UNROLL
            for (c = 0; c < g_n; ++c) {
                acc[c] = row[c];
            }
            for (i = j + 1; i < end[j]; ++i, from += g_n, f += n) {
                KG_SOLVE_UNROLL
                for (c = 0; c < g_n; ++c) {
                    acc[c] -= *f * from[c];
                }
            }
            KG_SOLVE_UNROLL
            for (c = 0; c < g_n; ++c) {
                row[c] = acc[c];
            }
        }
    } else {                               /* right-looking: into the ancestors */
        for (i = n - 1; i > 0; --i) {
            const kg_vd *const from = x + i * g_n;
            for (j = parent[i]; j >= 0; j = parent[j]) {
                kg_vd *const row = x + j * g_n;
                const double f = l[i * n + j];
                KG_SOLVE_UNROLL
                for (c = 0; c < g_n; ++c) {
                    row[c] -= f * from[c];
                }
            }
        }
    }
    for (i = 0; i < n; ++i) {              /* x = D^-1 y - L x's ancestors; row i out */
        kg_vd acc[KG_SOLVE_ROW_MAX];
        kg_vd *const row = x + i * g_n;
        const double *const f = l + i * n;
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            acc[c] = inv_d[i] * row[c];
        }
        for (j = parent[i]; j >= 0; j = parent[j]) {
            const kg_vd *const from = x + j * g_n;
            KG_SOLVE_UNROLL
            for (c = 0; c < g_n; ++c) {
                acc[c] -= f[j] * from[c];
            }
        }
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            row[c] = acc[c];
            kg_solve_store_packed_(out, i, m, columns, c, scale * acc[c]);
        }
    }
#else   /* the scalar fallback */
    (void) end;
    for (i = n - 1; i > 0; --i) {
        for (j = parent[i]; j >= 0; j = parent[j]) {
            for (c = 0; c < ld; ++c) {
                b[j * ld + c] -= l[i * n + j] * b[i * ld + c];
            }
        }
    }
    for (i = 0; i < n; ++i) {
        for (c = 0; c < ld; ++c) {
            double v = inv_d[i] * b[i * ld + c];
            for (j = parent[i]; j >= 0; j = parent[j]) {
                v -= l[i * n + j] * b[j * ld + c];
            }
            b[i * ld + c] = v;
            if (c < columns) {
                out[c / m][i * m + c % m] = scale * v;
            }
        }
    }
#endif
}

/* A row program (codegen.emit.program.RowSolve): operation s is
       row_dst[s] -= f[s] * row_src[s]   (src[s] >= 0),   row_dst[s] *= f[s]   (src[s] < 0),
   on the rows of b (rows x ld, the targets side by side as for kg_ltdl_solve); the
   consecutive operations on one row are summed in registers. Then row i of every
   target is stored, scaled: rows below `split` to out[t], the others to out[targets + t]
   (the outputs below the targets). */
KG_SOLVE_NOINLINE KG_SOLVE_UNUSED static void kg_rows_solve(
    int rows, int split, int m, int ld, double scale, int targets, int count,
    const int *KG_RESTRICT dst, const int *KG_RESTRICT src, const double *KG_RESTRICT f,
    double *KG_RESTRICT b, double *const *out)
{
    const int columns = m * targets;
    int i, s, c;
#if KG_SIMD_W > 1
    kg_vd x[KG_SOLVE_MAX / KG_SIMD_W];   /* the rows, vector g of row i at i * g_n + g */
    const int g_n = ld / KG_SIMD_W;
    KG_SOLVE_UNROLL
    for (i = 0; i < rows; ++i) {
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            x[i * g_n + c] = kg_solve_load_(b + i * ld + c * KG_SIMD_W);
        }
    }
    for (s = 0; s < count;) {
        kg_vd acc[KG_SOLVE_ROW_MAX];
        kg_vd *const row = x + dst[s] * g_n;
        const int here = dst[s];
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            acc[c] = row[c];
        }
        for (; s < count && dst[s] == here; ++s) {
            if (src[s] < 0) {
                KG_SOLVE_UNROLL
                for (c = 0; c < g_n; ++c) {
                    acc[c] *= f[s];
                }
            } else {
                const kg_vd *const from = x + src[s] * g_n;
                KG_SOLVE_UNROLL
                for (c = 0; c < g_n; ++c) {
                    acc[c] -= f[s] * from[c];
                }
            }
        }
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            row[c] = acc[c];
        }
    }
    for (i = 0; i < rows; ++i) {
        double *const *const to = i < split ? out : out + targets;
        const int r = i < split ? i : i - split;
        KG_SOLVE_UNROLL
        for (c = 0; c < g_n; ++c) {
            kg_solve_store_packed_(to, r, m, columns, c, scale * x[i * g_n + c]);
        }
    }
#else   /* the scalar fallback */
    for (s = 0; s < count; ++s) {
        for (c = 0; c < ld; ++c) {
            if (src[s] < 0) {
                b[dst[s] * ld + c] *= f[s];
            } else {
                b[dst[s] * ld + c] -= f[s] * b[src[s] * ld + c];
            }
        }
    }
    for (i = 0; i < rows; ++i) {
        for (c = 0; c < columns; ++c) {
            (i < split ? out[c / m] + i * m : out[targets + c / m] + (i - split) * m)[c % m]
                = scale * b[i * ld + c];
        }
    }
#endif
}

#endif /* KG_SOLVE_H */
