/*
 * kg_rls.h: one step of weighted recursive least squares on the equations Y pi = tau,
 * the estimator of the adaptive FNTSM kernel (<robot>_simulate.c; sim/adaptive_fntsm.py
 * has its derivation and the numpy twin). Plain C99, copied unchanged into each package
 * whose kernel has the adaptive law; compiles as C++11..20.
 *
 *   kg_rls_step(n, cols, weight, cov, pi, y, tau, work)
 *       P+  = P - P Y^T (I / w + Y P Y^T)^-1 Y P,
 *       pi+ = pi + w P+ Y^T (tau - Y pi),
 *   the continuous P' = -P Y^T Y P, pi' = P Y^T (tau - Y pi) in the form that keeps P
 *   positive semi-definite for any weight w > 0 (w = dt).
 *       cov    cols x cols, row-major, symmetric: P in, P+ out (both triangles; the
 *              update is computed on the upper one and mirrored, so it stays exactly
 *              symmetric)
 *       pi     cols: the estimate, updated in place
 *       y      n x cols, row-major; tau n
 *       work   at least 2 n cols + n n + n + 2 cols doubles
 *   Returns 0, or 1 (nothing updated) when I / w + Y P Y^T is not positive definite:
 *   a P that is not positive semi-definite, or a non-finite input.
 * O(n cols^2) multiply-adds, the inner loops over contiguous rows (they vectorize).
 */
#ifndef KG_RLS_H
#define KG_RLS_H

#include <math.h>

#include "kg_common.h"

static int kg_rls_step(int n, int cols, double weight, double *KG_RESTRICT cov,
                       double *KG_RESTRICT pi, const double *KG_RESTRICT y,
                       const double *KG_RESTRICT tau, double *KG_RESTRICT work)
{
    double *gt = work;                  /* n x cols: Y P = (P Y^T)^T (P symmetric) */
    double *x = gt + n * cols;          /* n x cols: S^-1 Y P */
    double *s = x + n * cols;           /* n x n: S = I / w + Y P Y^T, then its Cholesky L */
    double *miss = s + n * n;           /* n: tau - Y pi */
    double *z = miss + n;               /* cols: Y^T miss */
    double *step = z + cols;            /* cols: P+ z */
    int a, b, i, j, k;

    for (i = 0; i < n; ++i) {
        for (a = 0; a < cols; ++a)
            gt[i * cols + a] = 0.0;
        for (b = 0; b < cols; ++b) {
            const double yb = y[i * cols + b];
            for (a = 0; a < cols; ++a)
                gt[i * cols + a] += yb * cov[b * cols + a];
        }
    }
    for (i = 0; i < n; ++i)
        for (j = 0; j <= i; ++j) {
            double acc = i == j ? 1.0 / weight : 0.0;
            for (a = 0; a < cols; ++a)
                acc += y[i * cols + a] * gt[j * cols + a];
            s[i * n + j] = acc;
        }
    /* S = L L^T, L in the lower triangle of s */
    for (j = 0; j < n; ++j) {
        double d = s[j * n + j];
        for (k = 0; k < j; ++k)
            d -= s[j * n + k] * s[j * n + k];
        if (!(d > 0.0))
            return 1;
        d = sqrt(d);
        s[j * n + j] = d;
        for (i = j + 1; i < n; ++i) {
            double acc = s[i * n + j];
            for (k = 0; k < j; ++k)
                acc -= s[i * n + k] * s[j * n + k];
            s[i * n + j] = acc / d;
        }
    }
    /* X = L^-T L^-1 (Y P), all cols columns of a row at once */
    for (i = 0; i < n; ++i) {
        const double inv = 1.0 / s[i * n + i];
        for (a = 0; a < cols; ++a)
            x[i * cols + a] = gt[i * cols + a];
        for (k = 0; k < i; ++k) {
            const double l = s[i * n + k];
            for (a = 0; a < cols; ++a)
                x[i * cols + a] -= l * x[k * cols + a];
        }
        for (a = 0; a < cols; ++a)
            x[i * cols + a] *= inv;
    }
    for (i = n - 1; i >= 0; --i) {
        const double inv = 1.0 / s[i * n + i];
        for (k = i + 1; k < n; ++k) {
            const double l = s[k * n + i];
            for (a = 0; a < cols; ++a)
                x[i * cols + a] -= l * x[k * cols + a];
        }
        for (a = 0; a < cols; ++a)
            x[i * cols + a] *= inv;
    }
    /* P -= (Y P)^T X on the upper triangle, mirrored */
    for (a = 0; a < cols; ++a) {
        for (i = 0; i < n; ++i) {
            const double ga = gt[i * cols + a];
            for (b = a; b < cols; ++b)
                cov[a * cols + b] -= ga * x[i * cols + b];
        }
        for (b = a + 1; b < cols; ++b)
            cov[b * cols + a] = cov[a * cols + b];
    }
    for (a = 0; a < cols; ++a)
        z[a] = step[a] = 0.0;
    for (i = 0; i < n; ++i) {
        double acc = tau[i];
        for (a = 0; a < cols; ++a)
            acc -= y[i * cols + a] * pi[a];
        miss[i] = acc;
        for (a = 0; a < cols; ++a)
            z[a] += y[i * cols + a] * acc;
    }
    for (b = 0; b < cols; ++b) {
        const double zb = z[b];
        for (a = 0; a < cols; ++a)
            step[a] += cov[b * cols + a] * zb;
    }
    for (a = 0; a < cols; ++a)
        pi[a] += weight * step[a];
    return 0;
}

#endif /* KG_RLS_H */
