/*
 * kg_rk4.h: the linearization of a generated robot's dynamics, one classical Runge-Kutta
 * step and its Jacobian, composed at run time of the generated forward_dynamics and
 * forward_dynamics_derivatives (four calls each for the step) instead of one straight-line
 * function (60767 operations for panda's step Jacobian).
 * Plain C99, copied into a generated package with the derivative functions; <robot>.c
 * includes it and defines <robot>_linearize, <robot>_rk4_step and
 * <robot>_rk4_step_jacobian on it.
 *
 * x = (q, qd) (2n), u = tau (n) held over the step, f(x, u) = (qd, qdd(q, qd, u)):
 *     k1 = f(x), k2 = f(x + dt/2 k1), k3 = f(x + dt/2 k2), k4 = f(x + dt k3)
 *     x+ = x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
 * and, with J_i = d z_i / d(x, u) (2n x 3n, J_1 = [I 0]) and, at stage i's state,
 * A_i = [[0, I], [dqdd/dq, dqdd/dqd]], B_i = [[0], [dqdd/dtau]]:
 *     dk_i = A_i J_i + [0 B_i],  J_(i+1) = [I 0] + c_i dt dk_i  (c = 1/2, 1/2, 1)
 *     d x+ / d(x, u) = [I 0] + dt/6 (dk_1 + 2 dk_2 + 2 dk_3 + dk_4).
 * A_i is used by its blocks: dk's top rows are J_i's bottom rows (a copy), its bottom
 * rows dqdd/dq J_i(q) + dqdd/dqd J_i(qd) + [0 dqdd/dtau].
 * Matrices are row-major. n <= KG_RK4_MAX_N (work arrays on the stack, no heap).
 */
#ifndef KG_RK4_H
#define KG_RK4_H

#include <string.h>

#ifndef KG_RK4_MAX_N
#define KG_RK4_MAX_N 16
#endif

/* qdd = forward dynamics (q, qd, tau; p: the runtime parameters, may be unused). */
typedef void (*kg_rk4_fd)(const double *q, const double *qd, const double *tau,
                          const double *p, double *qdd);
/* dqdd/dq, dqdd/dqd, dqdd/dtau (n x n each) at (q, qd, tau). */
typedef void (*kg_rk4_fdd)(const double *q, const double *qd, const double *tau,
                           const double *p, double *dq, double *dqd, double *dtau);

static const double kg_rk4_c[3] = {0.5, 0.5, 1.0};
static const double kg_rk4_w[4] = {1.0, 2.0, 2.0, 1.0};

/* A = [[0, I], [dqdd/dq, dqdd/dqd]] (2n x 2n) and B = [[0], [dqdd/dtau]] (2n x n) of
   xdot = f(x, u) at x = (q, qd), u = tau: one call of forward_dynamics_derivatives, its
   three blocks copied into A's and B's bottom rows. */
static void
kg_linearize(int n, kg_rk4_fdd fdd, const double *p, const double *q, const double *qd,
             const double *tau, double *a, double *b)
{
    enum { N2 = KG_RK4_MAX_N * KG_RK4_MAX_N };
    double aq[N2], av[N2], bu[N2];
    const int m = 2 * n;
    int i;
    fdd(q, qd, tau, p, aq, av, bu);
    memset(a, 0, (size_t)(n * m) * sizeof(double));
    memset(b, 0, (size_t)(n * n) * sizeof(double));
    for (i = 0; i < n; ++i) {
        a[i * m + n + i] = 1.0;
        memcpy(a + (n + i) * m, aq + i * n, (size_t)n * sizeof(double));
        memcpy(a + (n + i) * m + n, av + i * n, (size_t)n * sizeof(double));
        memcpy(b + (n + i) * n, bu + i * n, (size_t)n * sizeof(double));
    }
}

/* x_next (2n) of one step. */
static void
kg_rk4_step(int n, kg_rk4_fd fd, const double *p, const double *x, const double *u,
            double dt, double *x_next)
{
    double z[2 * KG_RK4_MAX_N], k[2 * KG_RK4_MAX_N], total[2 * KG_RK4_MAX_N];
    int s, i;
    memcpy(z, x, (size_t)(2 * n) * sizeof(double));
    for (i = 0; i < 2 * n; ++i) {
        total[i] = 0.0;
    }
    for (s = 0; s < 4; ++s) {
        memcpy(k, z + n, (size_t)n * sizeof(double));
        fd(z, z + n, u, p, k + n);
        for (i = 0; i < 2 * n; ++i) {
            total[i] += kg_rk4_w[s] * k[i];
        }
        if (s < 3) {
            for (i = 0; i < 2 * n; ++i) {
                z[i] = x[i] + kg_rk4_c[s] * dt * k[i];
            }
        }
    }
    for (i = 0; i < 2 * n; ++i) {
        x_next[i] = x[i] + dt / 6.0 * total[i];
    }
}

/* x_next (2n), dx (d x+/dx, 2n x 2n) and du (d x+/du, 2n x n) of one step. */
static void
kg_rk4_step_jacobian(int n, kg_rk4_fd fd, kg_rk4_fdd fdd, const double *p,
                     const double *x, const double *u, double dt, double *x_next,
                     double *dx, double *du)
{
    enum { M = 2 * KG_RK4_MAX_N, W = 3 * KG_RK4_MAX_N };
    double z[M], k[M], total[M];
    enum { N2 = KG_RK4_MAX_N * KG_RK4_MAX_N };
    double aq[N2], av[N2], bu[N2];
    double jz[M * W], dk[M * W], dtotal[M * W];
    const int m = 2 * n, w = 3 * n;
    int s, i, j, l;
    memcpy(z, x, (size_t)m * sizeof(double));
    for (i = 0; i < m; ++i) {
        total[i] = 0.0;
        for (j = 0; j < w; ++j) {
            jz[i * w + j] = i == j ? 1.0 : 0.0;
            dtotal[i * w + j] = 0.0;
        }
    }
    for (s = 0; s < 4; ++s) {
        memcpy(k, z + n, (size_t)n * sizeof(double));
        fd(z, z + n, u, p, k + n);
        fdd(z, z + n, u, p, aq, av, bu);
        /* dk = A jz + [0 B]: the top n rows of A are [0 I] (a copy of jz's lower rows) */
        for (i = 0; i < n; ++i) {
            memcpy(dk + i * w, jz + (n + i) * w, (size_t)w * sizeof(double));
        }
        for (i = 0; i < n; ++i) {
            double *row = dk + (n + i) * w;
            if (s == 0) {   /* J_1 = [I 0]: dk_1's bottom rows are [dq dqd dtau] */
                memcpy(row, aq + i * n, (size_t)n * sizeof(double));
                memcpy(row + n, av + i * n, (size_t)n * sizeof(double));
                memcpy(row + m, bu + i * n, (size_t)n * sizeof(double));
                continue;
            }
            for (j = 0; j < w; ++j) {
                row[j] = j >= m ? bu[i * n + (j - m)] : 0.0;
            }
            for (l = 0; l < m; ++l) {
                const double ail = l < n ? aq[i * n + l] : av[i * n + (l - n)];
                const double *jrow = jz + l * w;
                for (j = 0; j < w; ++j) {
                    row[j] += ail * jrow[j];
                }
            }
        }
        for (i = 0; i < m; ++i) {
            total[i] += kg_rk4_w[s] * k[i];
        }
        for (i = 0; i < m * w; ++i) {
            dtotal[i] += kg_rk4_w[s] * dk[i];
        }
        if (s < 3) {
            const double h = kg_rk4_c[s] * dt;
            for (i = 0; i < m; ++i) {
                z[i] = x[i] + h * k[i];
                for (j = 0; j < w; ++j) {
                    jz[i * w + j] = (i == j ? 1.0 : 0.0) + h * dk[i * w + j];
                }
            }
        }
    }
    for (i = 0; i < m; ++i) {
        x_next[i] = x[i] + dt / 6.0 * total[i];
        for (j = 0; j < m; ++j) {
            dx[i * m + j] = (i == j ? 1.0 : 0.0) + dt / 6.0 * dtotal[i * w + j];
        }
        for (j = 0; j < n; ++j) {
            du[i * n + j] = dt / 6.0 * dtotal[i * w + m + j];
        }
    }
}

#endif /* KG_RK4_H */
