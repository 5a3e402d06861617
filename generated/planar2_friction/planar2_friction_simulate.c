/*
 * planar2_friction: closed-loop simulation kernel, rendered by kanegen from
 * templates/c/simulate.c.j2 and linked with the generated planar2_friction.c.
 * Do not edit.
 *
 * Plant M(q) qdd + C(q, qd) qd + G(q) + tau_f(qd) = tau + F(t), M with the joints'
 * armature (as planar2_friction_forward_dynamics), integrated with fixed-step
 * RK4. The controller is sampled and held (zero-order hold): tau is computed once
 * at the start of each step from the sampled state and reference, clipped to the
 * torque limits, and held over the four RK4 stages; the step is the control period.
 *
 * No heap, no static mutable state: every buffer is on the stack (n = 2 is a
 * compile-time constant) or provided by the caller, so the kernel is re-entrant.
 */
#include <math.h>
#include <stddef.h>

#include "planar2_friction.h"

#define SIM_N 2
#define SIM_NUM_PARAMS 13
#define SIM_GAINS 13   /* the largest gains input of the laws */

/* Status codes returned by the entry points. */
#define SIM_OK 0
#define SIM_NONFINITE 1
#define SIM_NOT_PSD 2

static int sim_finite(const double *KG_RESTRICT q, const double *KG_RESTRICT qd)
{
    int i;
    for (i = 0; i < SIM_N; ++i)
        if (!isfinite(q[i]) || !isfinite(qd[i]))
            return 0;
    return 1;
}

/* qdd = forward dynamics of the plant at (q, qd) under tau + F. */
static void sim_accel(const double *KG_RESTRICT q, const double *KG_RESTRICT qd,
                      const double *KG_RESTRICT tau, const double *KG_RESTRICT force,
                      const double *KG_RESTRICT p_plant, double *KG_RESTRICT qdd)
{
    double total[SIM_N];
    int i;
    for (i = 0; i < SIM_N; ++i)
        total[i] = tau[i] + (force ? force[i] : 0.0);
    planar2_friction_forward_dynamics(q, qd, total, p_plant, qdd);
}

/* One RK4 step of x = (q, qd), x' = (qd, qdd(q, qd, tau + F(t))), from sample k
   (q, qd at row k) to row k + 1, tau held; F at t = j dt / 2 (rows 2k..2k+2 of force,
   or NULL: F = 0). */
static void sim_step(long k, double dt, double *KG_RESTRICT q, double *KG_RESTRICT qd,
                     const double *KG_RESTRICT tau, const double *KG_RESTRICT force,
                     const double *KG_RESTRICT p_plant)
{
    double kq[4][SIM_N], kv[4][SIM_N], qs[SIM_N], vs[SIM_N];
    const double half = 0.5 * dt, sixth = dt / 6.0;
    int i, stage;
    for (stage = 0; stage < 4; ++stage) {
        const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
        const long row = 2 * k + (stage == 0 ? 0 : (stage == 3 ? 2 : 1));
        for (i = 0; i < SIM_N; ++i) {
            qs[i] = stage ? q[i] + h * kq[stage - 1][i] : q[i];
            vs[i] = stage ? qd[i] + h * kv[stage - 1][i] : qd[i];
            kq[stage][i] = vs[i];
        }
        sim_accel(qs, vs, tau, force ? force + row * SIM_N : NULL, p_plant, kv[stage]);
    }
    for (i = 0; i < SIM_N; ++i) {
        q[SIM_N + i] = q[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
        qd[SIM_N + i] = qd[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
    }
}

/* |tau_i| <= limit_i; written with comparisons so that a NaN stays NaN. */
static void sim_clip(double *KG_RESTRICT tau, const double *KG_RESTRICT limit)
{
    int i;
    if (!limit)
        return;
    for (i = 0; i < SIM_N; ++i) {
        if (tau[i] > limit[i])
            tau[i] = limit[i];
        else if (tau[i] < -limit[i])
            tau[i] = -limit[i];
    }
}

/*
 * planar2_friction_simulate_ntsm: `steps` steps of RK4 + zero-order hold under
 * planar2_friction_ntsm_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[13]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (13 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int planar2_friction_simulate_ntsm(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double *qk, *vk, *uk;
    long k;
    int i;

    for (i = 0; i < SIM_N; ++i) {
        q[i] = q0[i];
        qd[i] = qd0[i];
    }
    for (k = 0;; ++k) {
        qk = q + k * SIM_N;
        vk = qd + k * SIM_N;
        uk = tau + k * SIM_N;
        t[k] = (double)k * dt;
        if (!sim_finite(qk, vk)) {
            *bad = k;
            return SIM_NONFINITE;
        }
        /* zero-order hold: one controller sample per step */
        planar2_friction_ntsm_torque(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        sim_step(k, dt, qk, vk, uk, force, p_plant);
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * planar2_friction_simulate_fntsm: `steps` steps of RK4 + zero-order hold under
 * planar2_friction_fntsm_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[13]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (13 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int planar2_friction_simulate_fntsm(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double *qk, *vk, *uk;
    long k;
    int i;

    for (i = 0; i < SIM_N; ++i) {
        q[i] = q0[i];
        qd[i] = qd0[i];
    }
    for (k = 0;; ++k) {
        qk = q + k * SIM_N;
        vk = qd + k * SIM_N;
        uk = tau + k * SIM_N;
        t[k] = (double)k * dt;
        if (!sim_finite(qk, vk)) {
            *bad = k;
            return SIM_NONFINITE;
        }
        /* zero-order hold: one controller sample per step */
        planar2_friction_fntsm_torque(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        sim_step(k, dt, qk, vk, uk, force, p_plant);
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * planar2_friction_simulate_computed_torque: `steps` steps of RK4 + zero-order hold under
 * planar2_friction_computed_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[4]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (13 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int planar2_friction_simulate_computed_torque(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double *qk, *vk, *uk;
    long k;
    int i;

    for (i = 0; i < SIM_N; ++i) {
        q[i] = q0[i];
        qd[i] = qd0[i];
    }
    for (k = 0;; ++k) {
        qk = q + k * SIM_N;
        vk = qd + k * SIM_N;
        uk = tau + k * SIM_N;
        t[k] = (double)k * dt;
        if (!sim_finite(qk, vk)) {
            *bad = k;
            return SIM_NONFINITE;
        }
        /* zero-order hold: one controller sample per step */
        planar2_friction_computed_torque(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        sim_step(k, dt, qk, vk, uk, force, p_plant);
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * planar2_friction_simulate_pd_gravity: `steps` steps of RK4 + zero-order hold under
 * planar2_friction_pd_gravity.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[4]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (13 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int planar2_friction_simulate_pd_gravity(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double *qk, *vk, *uk;
    long k;
    int i;

    for (i = 0; i < SIM_N; ++i) {
        q[i] = q0[i];
        qd[i] = qd0[i];
    }
    for (k = 0;; ++k) {
        qk = q + k * SIM_N;
        vk = qd + k * SIM_N;
        uk = tau + k * SIM_N;
        t[k] = (double)k * dt;
        if (!sim_finite(qk, vk)) {
            *bad = k;
            return SIM_NONFINITE;
        }
        /* zero-order hold: one controller sample per step */
        planar2_friction_pd_gravity(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        sim_step(k, dt, qk, vk, uk, force, p_plant);
    }
    *bad = -1;
    return SIM_OK;
}

/* ---- adaptive FNTSM (sim/adaptive_fntsm.py: the law, the estimator, the numpy twin) ---- */
#include "kg_rls.h"

#define SIM_COLS 12   /* base parameters: the columns of the base passivity regressor */

/* Whether every entry of pi (SIM_COLS) is finite. */
static int sim_finite_cols(const double *KG_RESTRICT pi)
{
    int j;
    for (j = 0; j < SIM_COLS; ++j)
        if (!isfinite(pi[j]))
            return 0;
    return 1;
}

/* sig(x)^r = sign(x) |x|^r */
static double sim_sig(double x, double r)
{
    return (double)((x > 0) - (x < 0)) * pow(fabs(x), r);
}

/* FNTSM's reference acceleration a = qdd_ref + u and switching K sw(s) (gains in
   Gains.vector's layout [c, beta, k, phi (n each), p, q, r, mass_scaled, error scale]):
   E = kappa e, s = E1 + beta sig(E1)^r + c sig(E2)^(p/q),
   u = (q/p) c^-1 kappa^-1 (1 + r beta |E1|^(r-1)) sig(E2)^(2 - p/q),
   sw = sat(s / phi) for phi > 0, sgn(s) for phi = 0. */
static void sim_fntsm_terms(const double *KG_RESTRICT q, const double *KG_RESTRICT qd,
                            const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
                            const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT gains,
                            double *KG_RESTRICT a, double *KG_RESTRICT k_sw)
{
    const double *c = gains, *beta = gains + SIM_N, *k = gains + 2 * SIM_N;
    const double *phi = gains + 3 * SIM_N;
    const double pq = gains[4 * SIM_N] / gains[4 * SIM_N + 1], r = gains[4 * SIM_N + 2];
    const double kappa = gains[4 * SIM_N + 4];
    int i;
    for (i = 0; i < SIM_N; ++i) {
        const double e1 = kappa * (q_ref[i] - q[i]), e2 = kappa * (qd_ref[i] - qd[i]);
        const double s = e1 + beta[i] * sim_sig(e1, r) + c[i] * sim_sig(e2, pq);
        double sw;
        a[i] = qdd_ref[i] + (1.0 + r * beta[i] * pow(fabs(e1), r - 1.0)) * sim_sig(e2, 2.0 - pq)
               / (pq * c[i] * kappa);
        if (phi[i] > 0) {
            sw = s / phi[i];
            sw = sw > 1.0 ? 1.0 : (sw < -1.0 ? -1.0 : sw);
        } else {
            sw = (double)((s > 0) - (s < 0));
        }
        k_sw[i] = k[i] * sw;
    }
}

/*
 * planar2_friction_simulate_adaptive_fntsm: `steps` steps of RK4 + zero-order hold under
 * adaptive FNTSM, tau = Y(q, qd, qd, qdd_ref + u) pi + [m M0(q) + (1 - m) I] K sw(s)
 * (Y planar2_friction_base_passivity_regressor, M0 planar2_friction_mass_matrix, both at p_ctrl),
 * pi updated once per sample by kg_rls_step on the low-passed equation
 * Y(q_k, qd_k, qd_k, (qd_k - qd_k-1) / dt) pi = tau_k-1.
 *   steps, dt, q0, qd0, q_ref, qd_ref, qdd_ref, force, p_ctrl, p_plant, tau_limit
 *                         as planar2_friction_simulate_fntsm
 *   gains[13]             FNTSM's gains
 *   estimation[2]         the low-pass bandwidth lambda_f [1/s] and the time from which
 *                         pi is updated [s]
 *   pi[12]               in: pi(0), base parameters; out: pi at t_N
 *   cov[12 x 12]        in: P(0), symmetric positive semi-definite; out: P at t_N;
 *                         or NULL: pi is held (FNTSM with the model Y pi)
 *   lower, upper[12]     pi is clipped into [lower, upper] after each update; or NULL
 *   pi_every              record pi at the samples 0, m, 2m, ... and N (m = pi_every; 0:
 *                         0 and N only)
 *   t, q, qd, tau         trajectory out, as planar2_friction_simulate_fntsm
 *   pi_out                out: the recorded pi, one row of 12 per recorded sample
 *   bad                   out: on SIM_NONFINITE, the first sample whose state or pi is
 *                         not finite (its rows and the later ones are not all written)
 * Returns SIM_OK, SIM_NONFINITE, or SIM_NOT_PSD (2) when cov is not positive
 * semi-definite (bad: the sample).
 */
int planar2_friction_simulate_adaptive_fntsm(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT estimation,
    double *KG_RESTRICT pi, double *KG_RESTRICT cov, const double *KG_RESTRICT lower,
    const double *KG_RESTRICT upper, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit, long pi_every,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd,
    double *KG_RESTRICT tau, double *KG_RESTRICT pi_out, long *KG_RESTRICT bad)
{
    double a[SIM_N], k_sw[SIM_N], y[SIM_N * SIM_COLS], acc[SIM_N];
    double y_f[SIM_N * SIM_COLS] = {0.0}, tau_f[SIM_N] = {0.0};   /* set at k = 1 */
    double mass[SIM_N * SIM_N];
    double work[2 * SIM_N * SIM_COLS + SIM_N * SIM_N + SIM_N + 2 * SIM_COLS];
    double *qk, *vk, *uk;
    const double blend = dt * estimation[0], start = estimation[1];
    const long every = pi_every > 0 ? pi_every : (steps > 0 ? steps : 1);
    const int mass_scaled = gains[4 * SIM_N + 3] != 0.0;
    long k, row = 0;
    int i, j;

    for (i = 0; i < SIM_N; ++i) {
        q[i] = q0[i];
        qd[i] = qd0[i];
    }
    for (k = 0;; ++k) {
        qk = q + k * SIM_N;
        vk = qd + k * SIM_N;
        uk = tau + k * SIM_N;
        t[k] = (double)k * dt;
        if (k > 0 && cov) {   /* the last period's equation, low-passed (Euler) */
            for (i = 0; i < SIM_N; ++i)
                acc[i] = (vk[i] - vk[i - SIM_N]) / dt;
            planar2_friction_base_passivity_regressor(qk, vk, vk, acc, p_ctrl, y);
            for (j = 0; j < SIM_N * SIM_COLS; ++j)
                y_f[j] = k == 1 ? y[j] : y_f[j] + blend * (y[j] - y_f[j]);
            for (i = 0; i < SIM_N; ++i)
                tau_f[i] = k == 1 ? uk[i - SIM_N] : tau_f[i] + blend * (uk[i - SIM_N] - tau_f[i]);
            if (t[k] >= start) {
                if (kg_rls_step(SIM_N, SIM_COLS, dt, cov, pi, y_f, tau_f, work)) {
                    *bad = k;
                    return SIM_NOT_PSD;
                }
                for (j = 0; lower && j < SIM_COLS; ++j)
                    pi[j] = pi[j] < lower[j] ? lower[j] : pi[j];
                for (j = 0; upper && j < SIM_COLS; ++j)
                    pi[j] = pi[j] > upper[j] ? upper[j] : pi[j];
            }
        }
        if (!sim_finite(qk, vk) || !sim_finite_cols(pi)) {
            *bad = k;
            return SIM_NONFINITE;
        }
        if (k % every == 0 || k == steps) {
            for (j = 0; j < SIM_COLS; ++j)
                pi_out[row * SIM_COLS + j] = pi[j];
            ++row;
        }
        /* zero-order hold: one controller sample per step */
        sim_fntsm_terms(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N, qdd_ref + k * SIM_N,
                        gains, a, k_sw);
        planar2_friction_base_passivity_regressor(qk, vk, vk, a, p_ctrl, y);
        if (mass_scaled)
            planar2_friction_mass_matrix(qk, p_ctrl, mass);
        for (i = 0; i < SIM_N; ++i) {
            double sum = mass_scaled ? 0.0 : k_sw[i];
            for (j = 0; j < SIM_COLS; ++j)
                sum += y[i * SIM_COLS + j] * pi[j];
            for (j = 0; mass_scaled && j < SIM_N; ++j)
                sum += mass[i * SIM_N + j] * k_sw[j];
            uk[i] = sum;
        }
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        sim_step(k, dt, qk, vk, uk, force, p_plant);
    }
    *bad = -1;
    return SIM_OK;
}

/* ---- batched loops in SIMD lanes (kg_simulate_batch.h) ---- */
#include "kg_simd.h"
#include "planar2_friction_simd.h"
#include "kg_simulate_batch.h"

/* Loops per SIMD block: KG_SIMD_W, 1 when built without lanes (no batch entry points). */
int planar2_friction_simd_width(void)
{
    return KG_SIMD_W;
}
#if KG_SIMD_W > 1

static void sim_plant_simd(const kg_vd *q, const kg_vd *qd, const kg_vd *tau,
                           const kg_vd *p, kg_vd *qdd)
{
    planar2_friction_forward_dynamics_simd(q, qd, tau, p, qdd);
}

static void sim_law_ntsm(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    planar2_friction_ntsm_torque_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * planar2_friction_simulate_batch_ntsm: `loops` independent runs of
 * planar2_friction_simulate_ntsm, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (13), p_ctrl, p_plant
 *               (13 each), tau_limit (n, or NULL: no limit)
 *   stride[10]  doubles from one loop's in[i] to the next's (0: shared by all loops)
 *   record_every  keep samples k = 0, m, 2m, ... (m = record_every); 0 keeps none
 *   q_out, qd_out, tau_out  loops x M x n (M = N / m + 1), or NULL when m = 0; rows
 *               at and after a loop's divergence are not written
 *   q_final, qd_final  loops x n: state at t_N (not written for a diverged loop)
 *   err_sq, err_max, tau_max  loops x n: sum of e1^2 over the samples, max |e1|, max
 *               |tau| (e1 = q_ref - q), over the samples before divergence
 *   bad[loops]  the first sample whose state is not finite, or -1
 * Returns SIM_OK.
 */
int planar2_friction_simulate_batch_ntsm(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_ntsm, sim_plant_simd, 13, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

static void sim_law_fntsm(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    planar2_friction_fntsm_torque_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * planar2_friction_simulate_batch_fntsm: `loops` independent runs of
 * planar2_friction_simulate_fntsm, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (13), p_ctrl, p_plant
 *               (13 each), tau_limit (n, or NULL: no limit)
 *   stride[10]  doubles from one loop's in[i] to the next's (0: shared by all loops)
 *   record_every  keep samples k = 0, m, 2m, ... (m = record_every); 0 keeps none
 *   q_out, qd_out, tau_out  loops x M x n (M = N / m + 1), or NULL when m = 0; rows
 *               at and after a loop's divergence are not written
 *   q_final, qd_final  loops x n: state at t_N (not written for a diverged loop)
 *   err_sq, err_max, tau_max  loops x n: sum of e1^2 over the samples, max |e1|, max
 *               |tau| (e1 = q_ref - q), over the samples before divergence
 *   bad[loops]  the first sample whose state is not finite, or -1
 * Returns SIM_OK.
 */
int planar2_friction_simulate_batch_fntsm(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_fntsm, sim_plant_simd, 13, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

static void sim_law_computed_torque(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    planar2_friction_computed_torque_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * planar2_friction_simulate_batch_computed_torque: `loops` independent runs of
 * planar2_friction_simulate_computed_torque, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (4), p_ctrl, p_plant
 *               (13 each), tau_limit (n, or NULL: no limit)
 *   stride[10]  doubles from one loop's in[i] to the next's (0: shared by all loops)
 *   record_every  keep samples k = 0, m, 2m, ... (m = record_every); 0 keeps none
 *   q_out, qd_out, tau_out  loops x M x n (M = N / m + 1), or NULL when m = 0; rows
 *               at and after a loop's divergence are not written
 *   q_final, qd_final  loops x n: state at t_N (not written for a diverged loop)
 *   err_sq, err_max, tau_max  loops x n: sum of e1^2 over the samples, max |e1|, max
 *               |tau| (e1 = q_ref - q), over the samples before divergence
 *   bad[loops]  the first sample whose state is not finite, or -1
 * Returns SIM_OK.
 */
int planar2_friction_simulate_batch_computed_torque(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_computed_torque, sim_plant_simd, 4, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

static void sim_law_pd_gravity(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    planar2_friction_pd_gravity_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * planar2_friction_simulate_batch_pd_gravity: `loops` independent runs of
 * planar2_friction_simulate_pd_gravity, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (4), p_ctrl, p_plant
 *               (13 each), tau_limit (n, or NULL: no limit)
 *   stride[10]  doubles from one loop's in[i] to the next's (0: shared by all loops)
 *   record_every  keep samples k = 0, m, 2m, ... (m = record_every); 0 keeps none
 *   q_out, qd_out, tau_out  loops x M x n (M = N / m + 1), or NULL when m = 0; rows
 *               at and after a loop's divergence are not written
 *   q_final, qd_final  loops x n: state at t_N (not written for a diverged loop)
 *   err_sq, err_max, tau_max  loops x n: sum of e1^2 over the samples, max |e1|, max
 *               |tau| (e1 = q_ref - q), over the samples before divergence
 *   bad[loops]  the first sample whose state is not finite, or -1
 * Returns SIM_OK.
 */
int planar2_friction_simulate_batch_pd_gravity(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_pd_gravity, sim_plant_simd, 4, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

#endif /* KG_SIMD_W > 1 */
