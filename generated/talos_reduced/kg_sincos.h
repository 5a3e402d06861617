/*
 * kg_sincos.h: the trig kernels of every kanegen-generated C file. Plain C99 (and
 * C++), copied unchanged into each generated package and included by <robot>.c;
 * all functions are static inline, so the header holds no state and no symbol.
 *
 * kg_sincos(x, &s, &c): sin(x) and cos(x) without data-dependent branches.
 * kg_sincos_n(n, x, s, c): the same for n arguments at once, bitwise equal to n calls of
 * kg_sincos; its loop has no branch, so the compiler runs it on SIMD lanes (a function's
 * joint angles: six sincos cost about a third of the scalar calls' arithmetic).
 *
 * libm's sin and cos branch on the range and the quadrant of x; over states the
 * branch predictor cannot learn (a batch of random states) those branches cost more
 * than the arithmetic. Here: x = k pi/2 + r by Cody-Waite reduction (three parts of
 * pi/2, the first two exact in k * part for |k| < 2^20), fdlibm's minimax polynomials
 * on |r| <= pi/4, and the quadrant k mod 4 applied by bit masks (swap, sign).
 * Absolute error <= 2.3e-16 (about 1 ulp of 1) against libm for |x| < 2^19 pi/2;
 * larger, infinite or NaN x go to libm (one branch, always predicted for joint angles).
 */
#ifndef KG_SINCOS_H
#define KG_SINCOS_H

#include <math.h>
#include <stdint.h>
#include <string.h>

/* x = k pi/2 + r (k, r, z = r^2 assigned) and the polynomials s = sin r, c = cos r: the
 * arithmetic of kg_sincos and kg_sincos_n, which differ only in how they apply k. */
#define KG_SINCOS_KERNEL(x, k, r, z, s, c)                                              \
    do {                                                                               \
        (k) = nearbyint((x) * 6.36619772367581382433e-01);          /* 2/pi */         \
        (r) = (((x) - (k) * 1.57079632673412561417e+00)             /* first 33 bits */\
               - (k) * 6.07710050630396597660e-11)                  /* next 33 bits */ \
              - (k) * 2.02226624871116645580e-21;                   /* the rest */     \
        (z) = (r) * (r);                                                               \
        (s) = (r) + (r) * (z) * (-1.66666666666666324348e-01 + (z) * (8.33333333332248946124e-03 \
            + (z) * (-1.98412698298579493134e-04 + (z) * (2.75573137070700676789e-06   \
            + (z) * (-2.50507602534068634195e-08 + (z) * 1.58969099521155010221e-10))))); \
        (c) = 1.0 - 0.5 * (z) + (z) * (z) * (4.16666666666666019037e-02                \
            + (z) * (-1.38888888888741095749e-03 + (z) * (2.48015872894767294178e-05   \
            + (z) * (-2.75573143513906633035e-07 + (z) * (2.08757232129817482790e-09   \
            + (z) * -1.13596475577881948265e-11)))));                                  \
    } while (0)

static inline void kg_sincos(double x, double *sin_x, double *cos_x)
{
    double k, r, z, s, c;
    uint64_t s_bits, c_bits, swap, s_out, c_out;
    int quadrant;

    if (!(fabs(x) < 823549.6)) {
        *sin_x = sin(x);
        *cos_x = cos(x);
        return;
    }
    KG_SINCOS_KERNEL(x, k, r, z, s, c);
    quadrant = (int)k;
    memcpy(&s_bits, &s, sizeof s_bits);
    memcpy(&c_bits, &c, sizeof c_bits);
    swap = (uint64_t)0 - (uint64_t)(quadrant & 1);           /* odd: sin <-> cos */
    s_out = ((s_bits & ~swap) | (c_bits & swap)) ^ ((uint64_t)(quadrant & 2) << 62);
    c_out = ((c_bits & ~swap) | (s_bits & swap)) ^ ((uint64_t)((quadrant + 1) & 2) << 62);
    memcpy(sin_x, &s_out, sizeof s_out);
    memcpy(cos_x, &c_out, sizeof c_out);
}

static inline double kg_sin(double x)
{
    double s, c;
    kg_sincos(x, &s, &c);
    return s;
}

static inline double kg_cos(double x)
{
    double s, c;
    kg_sincos(x, &s, &c);
    return c;
}

static inline void kg_sincos_n(int n, const double *x, double *sin_x, double *cos_x)
{
    int i, out_of_range = 0;

    for (i = 0; i < n; ++i) {
        double k, r, z, s, c, s_swapped, c_swapped;
        long long quadrant;
        out_of_range |= !(fabs(x[i]) < 823549.6);
        KG_SINCOS_KERNEL(x[i], k, r, z, s, c);
        quadrant = (long long)k;      /* selects, not bit masks: the loop vectorizes */
        s_swapped = (quadrant & 1) ? c : s;
        c_swapped = (quadrant & 1) ? s : c;
        sin_x[i] = (quadrant & 2) ? -s_swapped : s_swapped;
        cos_x[i] = ((quadrant + 1) & 2) ? -c_swapped : c_swapped;
    }
    if (out_of_range)
        for (i = 0; i < n; ++i)
            if (!(fabs(x[i]) < 823549.6)) {
                sin_x[i] = sin(x[i]);
                cos_x[i] = cos(x[i]);
            }
}

#endif /* KG_SINCOS_H */
