/*
 * kg_tanh.h: the hyperbolic tangent of every kanegen-generated C file (the smooth
 * Coulomb friction Fc tanh(qd/eps)). Plain C99 (and C++), copied unchanged into each
 * generated package and included by <robot>.c and <robot>_simd.h; static inline, no
 * state, no symbol.
 *
 *   kg_tanh(x)              tanh(x) without data-dependent branches, in a few ulp;
 *   KG_TANH_VECTOR(name, vd, vu)  defines vd name(vd x), the lane-wise kg_tanh on the
 *                           vector type vd (vu: the same bits as uint64_t lanes); the
 *                           SIMD header's kg_vtanh is one;
 *   KG_TANH4_REDUCE(v, x0, x1, x2, x3), KG_TANH4_POLY(v), KG_TANH4_EXPM1(v),
 *   KG_TANH4_DIVIDE(v), KG_TANH4_FINISH(v), then KG_TANH4_LANE(v, i) = tanh(x_i):
 *                           four tanh on one 4-lane vector (GCC/Clang vector extension;
 *                           with SSE2 or NEON the compiler splits it; KG_TANH_SCALAR or
 *                           another compiler: four kg_tanh in REDUCE, the rest empty), in
 *                           five statements the generated C places apart among the
 *                           function's own (codegen/emit/tanh_batch.py): a tanh is a
 *                           chain of ~20 dependent steps (~100 cycles with the division);
 *                           spread out, each step enters the out-of-order core when its
 *                           inputs are about ready instead of holding scheduler entries
 *                           from the top (panda inverse_dynamics: +5 % for 7 tanh spread,
 *                           +13 % together at the top, +22 % through a stored array whose
 *                           4-wide reloads could not forward the scalar stores;
 *                           docs/passivity_and_tanh_timings.md).
 *
 * libm's tanh calls exp/expm1 behind branches on the size of x (about 20 ns a call
 * here, as much as the rest of a 7-joint friction term). Here, with a = min(|x|, 20):
 *   E = expm1(2a) = 2^(k+1) (e^(2h) - 1)/2 + (2^k - 1),  2a = k ln2 + 2h, |h| <= ln2/4
 *   (k by the 1.5 * 2^52 shifter, whose low bits are then k: no rounding instruction,
 *   no conversion; Cody-Waite: ln2/2 in two parts, k ln2_hi/2 exact for k <= 58),
 *   (e^(2h) - 1)/2 = h + h^2 Q(h), Q(h) = 2 P(2h), P the Taylor polynomial of
 *   (e^r - 1 - r)/r^2 to r^11 (truncation < 0.13 ulp), evaluated by Estrin's scheme
 *   (4 levels instead of 11 dependent steps; Q's coefficients are P's times 2^(j+1),
 *   exact, so this is bit for bit the polynomial in r = 2h),
 *   tanh(a) = E / (E + 2) below tanh = 1/2 (E < 2), 1 - 2 / (E + 2) above it,
 * then the sign of x is copied on (so tanh(-0) = -0). E/(E + 2) has no cancellation at
 * small a (tanh(x) = x for tiny and subnormal x); 1 - 2/(E + 2) keeps the result
 * monotone where E + 2 rounds (a > 18) and rounds to exactly 1 from a = 19.06 on (the
 * clamp at 20 keeps 2^k finite; tanh(+-inf) = +-1). The two forms are one division of
 * (E < 2 ? E : 2) by E + 2 and a select; NaN passes the clamp (a > 20 is false) and every
 * later step, so tanh(NaN) is NaN with no test of its own. Error <= 3 ulp against libm's
 * tanh (itself within about 1 ulp) and <= 2.5 ulp against tanh at 120 bits, scalar and
 * vector alike (tests/test_tanh.py: millions of points, every magnitude, special values).
 */
#ifndef KG_TANH_H
#define KG_TANH_H

#include <math.h>
#include <stdint.h>
#include <string.h>

#define KG_TANH_2INV_LN2 2.8853900817779268            /* 2 / ln2 */
#define KG_TANH_LN2_HI_2 0.3465735901845619            /* ln2_hi / 2, trailing bits zero */
#define KG_TANH_LN2_LO_2 9.541074646352939e-11         /* ln2_lo / 2 */
#define KG_TANH_SHIFTER 6755399441055744.0             /* 1.5 * 2^52 */

/* Q(h) = 2 P(2h) = sum_{j=0}^{11} 2^(j+1) h^j / (j + 2)!: pairs, quadruples, eights. */
#define KG_TANH_Q0(h, h2) ((1.0 + (h) * 0.6666666666666666)                          \
                           + (h2) * (0.3333333333333333 + (h) * 0.13333333333333333))
#define KG_TANH_Q1(h, h2) ((0.044444444444444446 + (h) * 0.012698412698412698)       \
                           + (h2) * (0.0031746031746031746 + (h) * 0.0007054673721340388))
#define KG_TANH_Q2(h, h2) ((0.00014109347442680775 + (h) * 2.565335898669232e-05)    \
                           + (h2) * (4.275559831115387e-06 + (h) * 6.577784355562133e-07))

static inline double kg_tanh(double x)
{
    double a, kk, k, h, h2, h4, em1, scale, e, q, t;
    uint64_t bits;
    int below;

    a = fabs(x);
    a = a > 20.0 ? 20.0 : a;                            /* NaN stays NaN */
    kk = a * KG_TANH_2INV_LN2 + KG_TANH_SHIFTER;        /* low bits: k, 0 <= k <= 58 */
    k = kk - KG_TANH_SHIFTER;
    h = (a - k * KG_TANH_LN2_HI_2) - k * KG_TANH_LN2_LO_2;
    h2 = h * h;
    h4 = h2 * h2;
    em1 = h + h2 * ((KG_TANH_Q0(h, h2) + h4 * KG_TANH_Q1(h, h2))
                    + (h4 * h4) * KG_TANH_Q2(h, h2));   /* (e^(2h) - 1) / 2 */
    memcpy(&bits, &kk, sizeof bits);
    bits = (bits + 1024) << 52;                         /* 2^(k+1) */
    memcpy(&scale, &bits, sizeof scale);
    e = scale * em1 + (scale * 0.5 - 1.0);              /* expm1(2a) */
    below = e < 2.0;
    q = (below ? e : 2.0) / (e + 2.0);                  /* selects, not branches */
    t = below ? q : 1.0 - q;
    return copysign(t, x);
}

/* The same steps on vectors, as five statements declaring v##_name (one expression
 * each, in this order); comparisons give all-ones lanes, selects are bit blends. */
#define KG_TANH_REDUCE(vd, vu, v, x)                                                  \
    const vd v##_x = (x);                                                             \
    const vu v##_m = (vu)v##_x & (uint64_t)0x7fffffffffffffffULL;                     \
    const vu v##_s = (vu)v##_x ^ v##_m;                                               \
    const vu v##_o = (vu)((vd)v##_m > 20.0);                                          \
    const vd v##_a = (vd)((v##_m & ~v##_o) | ((vu)((vd)(v##_s ^ v##_s) + 20.0) & v##_o)); \
    const vd v##_kk = v##_a * KG_TANH_2INV_LN2 + KG_TANH_SHIFTER;                     \
    const vd v##_k = v##_kk - KG_TANH_SHIFTER;                                        \
    const vd v##_h = (v##_a - v##_k * KG_TANH_LN2_HI_2) - v##_k * KG_TANH_LN2_LO_2
#define KG_TANH_POLY(vd, vu, v)                                                       \
    const vd v##_h2 = v##_h * v##_h;                                                  \
    const vd v##_h4 = v##_h2 * v##_h2;                                                \
    const vd v##_em1 = v##_h + v##_h2 * ((KG_TANH_Q0(v##_h, v##_h2)                  \
                                          + v##_h4 * KG_TANH_Q1(v##_h, v##_h2))       \
                                         + (v##_h4 * v##_h4) * KG_TANH_Q2(v##_h, v##_h2))
#define KG_TANH_EXPM1(vd, vu, v)                                                      \
    const vd v##_sc = (vd)(((vu)v##_kk + 1024) << 52);                                \
    const vd v##_e = v##_sc * v##_em1 + (v##_sc * 0.5 - 1.0);                         \
    const vu v##_lo = (vu)(v##_e < 2.0)
#define KG_TANH_DIVIDE(vd, vu, v)                                                     \
    const vd v##_q = (vd)(((vu)v##_e & v##_lo) | ((vu)((vd)(v##_s ^ v##_s) + 2.0) & ~v##_lo)) \
                     / (v##_e + 2.0)
#define KG_TANH_FINISH(vd, vu, v)                                                     \
    const vd v##_t = (vd)((((vu)v##_q & v##_lo) | ((vu)(1.0 - v##_q) & ~v##_lo)) | v##_s)

#define KG_TANH_VECTOR(name, vd, vu)                                                  \
    static inline vd name(vd x)                                                       \
    {                                                                                 \
        KG_TANH_REDUCE(vd, vu, s, x);                                                 \
        KG_TANH_POLY(vd, vu, s);                                                      \
        KG_TANH_EXPM1(vd, vu, s);                                                     \
        KG_TANH_DIVIDE(vd, vu, s);                                                    \
        KG_TANH_FINISH(vd, vu, s);                                                    \
        return s_t;                                                                   \
    }

#if (defined(__GNUC__) || defined(__clang__)) && !defined(KG_TANH_SCALAR)
__extension__ typedef double kg_tanh_vd4 __attribute__((vector_size(32)));
__extension__ typedef uint64_t kg_tanh_vu4 __attribute__((vector_size(32)));
#define KG_TANH4_REDUCE(v, x0, x1, x2, x3)                                            \
    KG_TANH_REDUCE(kg_tanh_vd4, kg_tanh_vu4, v, ((kg_tanh_vd4){x0, x1, x2, x3}))
#define KG_TANH4_POLY(v) KG_TANH_POLY(kg_tanh_vd4, kg_tanh_vu4, v)
#define KG_TANH4_EXPM1(v) KG_TANH_EXPM1(kg_tanh_vd4, kg_tanh_vu4, v)
#define KG_TANH4_DIVIDE(v) KG_TANH_DIVIDE(kg_tanh_vd4, kg_tanh_vu4, v)
#define KG_TANH4_FINISH(v) KG_TANH_FINISH(kg_tanh_vd4, kg_tanh_vu4, v)
#else
#define KG_TANH4_REDUCE(v, x0, x1, x2, x3)                                            \
    const double v##_t[4] = {kg_tanh(x0), kg_tanh(x1), kg_tanh(x2), kg_tanh(x3)}
#define KG_TANH4_POLY(v) (void)0
#define KG_TANH4_EXPM1(v) (void)0
#define KG_TANH4_DIVIDE(v) (void)0
#define KG_TANH4_FINISH(v) (void)0
#endif
#define KG_TANH4_LANE(v, i) (v##_t[i])

#endif /* KG_TANH_H */
