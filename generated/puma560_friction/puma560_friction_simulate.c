/*
 * puma560_friction: closed-loop simulation kernel, rendered by kanegen from
 * templates/c/simulate.c.j2 and linked with the generated puma560_friction.c.
 * Do not edit.
 *
 * Plant M(q) qdd + C(q, qd) qd + G(q) + tau_f(qd) = tau + F(t), M with the joints'
 * armature (as puma560_friction_forward_dynamics), integrated with fixed-step
 * RK4. The controller is sampled and held (zero-order hold): tau is computed once
 * at the start of each step from the sampled state and reference, clipped to the
 * torque limits, and held over the four RK4 stages; the step is the control period.
 *
 * No heap, no static mutable state: every buffer is on the stack (n = 6 is a
 * compile-time constant) or provided by the caller, so the kernel is re-entrant.
 */
#include <math.h>
#include <stddef.h>

#include "puma560_friction.h"

#define SIM_N 6
#define SIM_NUM_PARAMS 1
#define SIM_GAINS 29   /* the largest gains input of the laws */

/* Status codes returned by the entry points. */
#define SIM_OK 0
#define SIM_NONFINITE 1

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
    puma560_friction_forward_dynamics(q, qd, total, p_plant, qdd);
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
 * puma560_friction_simulate_ntsm: `steps` steps of RK4 + zero-order hold under
 * puma560_friction_ntsm_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[29]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (1 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int puma560_friction_simulate_ntsm(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double kq[4][SIM_N], kv[4][SIM_N], qs[SIM_N], vs[SIM_N];
    const double *f0, *fh, *f1;
    double *qk, *vk, *uk;
    long k;
    int i, stage;
    const double half = 0.5 * dt, sixth = dt / 6.0;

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
        puma560_friction_ntsm_torque(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        f0 = force ? force + (2 * k) * SIM_N : NULL;
        fh = force ? force + (2 * k + 1) * SIM_N : NULL;
        f1 = force ? force + (2 * k + 2) * SIM_N : NULL;
        /* RK4 on x = (q, qd), x' = (qd, qdd(q, qd, tau + F(t))) */
        for (stage = 0; stage < 4; ++stage) {
            const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
            const double *force_at = stage == 0 ? f0 : (stage == 3 ? f1 : fh);
            for (i = 0; i < SIM_N; ++i) {
                qs[i] = stage ? qk[i] + h * kq[stage - 1][i] : qk[i];
                vs[i] = stage ? vk[i] + h * kv[stage - 1][i] : vk[i];
                kq[stage][i] = vs[i];
            }
            sim_accel(qs, vs, uk, force_at, p_plant, kv[stage]);
        }
        for (i = 0; i < SIM_N; ++i) {
            qk[SIM_N + i] = qk[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            vk[SIM_N + i] = vk[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * puma560_friction_simulate_fntsm: `steps` steps of RK4 + zero-order hold under
 * puma560_friction_fntsm_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[29]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (1 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int puma560_friction_simulate_fntsm(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double kq[4][SIM_N], kv[4][SIM_N], qs[SIM_N], vs[SIM_N];
    const double *f0, *fh, *f1;
    double *qk, *vk, *uk;
    long k;
    int i, stage;
    const double half = 0.5 * dt, sixth = dt / 6.0;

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
        puma560_friction_fntsm_torque(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        f0 = force ? force + (2 * k) * SIM_N : NULL;
        fh = force ? force + (2 * k + 1) * SIM_N : NULL;
        f1 = force ? force + (2 * k + 2) * SIM_N : NULL;
        /* RK4 on x = (q, qd), x' = (qd, qdd(q, qd, tau + F(t))) */
        for (stage = 0; stage < 4; ++stage) {
            const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
            const double *force_at = stage == 0 ? f0 : (stage == 3 ? f1 : fh);
            for (i = 0; i < SIM_N; ++i) {
                qs[i] = stage ? qk[i] + h * kq[stage - 1][i] : qk[i];
                vs[i] = stage ? vk[i] + h * kv[stage - 1][i] : vk[i];
                kq[stage][i] = vs[i];
            }
            sim_accel(qs, vs, uk, force_at, p_plant, kv[stage]);
        }
        for (i = 0; i < SIM_N; ++i) {
            qk[SIM_N + i] = qk[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            vk[SIM_N + i] = vk[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * puma560_friction_simulate_computed_torque: `steps` steps of RK4 + zero-order hold under
 * puma560_friction_computed_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[12]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (1 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int puma560_friction_simulate_computed_torque(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double kq[4][SIM_N], kv[4][SIM_N], qs[SIM_N], vs[SIM_N];
    const double *f0, *fh, *f1;
    double *qk, *vk, *uk;
    long k;
    int i, stage;
    const double half = 0.5 * dt, sixth = dt / 6.0;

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
        puma560_friction_computed_torque(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        f0 = force ? force + (2 * k) * SIM_N : NULL;
        fh = force ? force + (2 * k + 1) * SIM_N : NULL;
        f1 = force ? force + (2 * k + 2) * SIM_N : NULL;
        /* RK4 on x = (q, qd), x' = (qd, qdd(q, qd, tau + F(t))) */
        for (stage = 0; stage < 4; ++stage) {
            const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
            const double *force_at = stage == 0 ? f0 : (stage == 3 ? f1 : fh);
            for (i = 0; i < SIM_N; ++i) {
                qs[i] = stage ? qk[i] + h * kq[stage - 1][i] : qk[i];
                vs[i] = stage ? vk[i] + h * kv[stage - 1][i] : vk[i];
                kq[stage][i] = vs[i];
            }
            sim_accel(qs, vs, uk, force_at, p_plant, kv[stage]);
        }
        for (i = 0; i < SIM_N; ++i) {
            qk[SIM_N + i] = qk[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            vk[SIM_N + i] = vk[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * puma560_friction_simulate_pd_gravity: `steps` steps of RK4 + zero-order hold under
 * puma560_friction_pd_gravity.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   q_ref, qd_ref, qdd_ref  reference at the samples, (N + 1) x n each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[12]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (1 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int puma560_friction_simulate_pd_gravity(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT q_ref, const double *KG_RESTRICT qd_ref,
    const double *KG_RESTRICT qdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double kq[4][SIM_N], kv[4][SIM_N], qs[SIM_N], vs[SIM_N];
    const double *f0, *fh, *f1;
    double *qk, *vk, *uk;
    long k;
    int i, stage;
    const double half = 0.5 * dt, sixth = dt / 6.0;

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
        puma560_friction_pd_gravity(qk, vk, q_ref + k * SIM_N, qd_ref + k * SIM_N,
            qdd_ref + k * SIM_N, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        f0 = force ? force + (2 * k) * SIM_N : NULL;
        fh = force ? force + (2 * k + 1) * SIM_N : NULL;
        f1 = force ? force + (2 * k + 2) * SIM_N : NULL;
        /* RK4 on x = (q, qd), x' = (qd, qdd(q, qd, tau + F(t))) */
        for (stage = 0; stage < 4; ++stage) {
            const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
            const double *force_at = stage == 0 ? f0 : (stage == 3 ? f1 : fh);
            for (i = 0; i < SIM_N; ++i) {
                qs[i] = stage ? qk[i] + h * kq[stage - 1][i] : qk[i];
                vs[i] = stage ? vk[i] + h * kv[stage - 1][i] : vk[i];
                kq[stage][i] = vs[i];
            }
            sim_accel(qs, vs, uk, force_at, p_plant, kv[stage]);
        }
        for (i = 0; i < SIM_N; ++i) {
            qk[SIM_N + i] = qk[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            vk[SIM_N + i] = vk[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    *bad = -1;
    return SIM_OK;
}

/*
 * puma560_friction_simulate_task_fntsm: `steps` steps of RK4 + zero-order hold under
 * puma560_friction_task_fntsm_torque.
 *   steps                 number of steps N; samples k = 0..N at t_k = k dt
 *   dt                    step = control period [s]
 *   q0[n], qd0[n]         initial state
 *   x_ref, xd_ref, xdd_ref  reference at the samples, (N + 1) x 3 each, row-major
 *   force                 F at t = j dt / 2, j = 0..2N, (2N + 1) x n; or NULL (F = 0)
 *   gains[17]           gains of the law (layout of the header)
 *   p_ctrl, p_plant       runtime parameters of the controller's model and of the
 *                         plant (1 each; unused when there are none)
 *   tau_limit[n]          |tau_i| <= tau_limit[i]; or NULL (no limit)
 *   t[N + 1], q[(N + 1) x n], qd[(N + 1) x n]   trajectory out
 *   tau[(N + 1) x n]      out: tau[k] is held over [t_k, t_k+1); tau[N] is what the
 *                         controller commands at the last sample (not applied)
 *   bad                   out: on SIM_NONFINITE, the first sample k whose state is
 *                         not finite (rows from k on are not written)
 * Returns SIM_OK (0), or SIM_NONFINITE (1) at the first non-finite state.
 */
int puma560_friction_simulate_task_fntsm(
    long steps, double dt, const double *KG_RESTRICT q0, const double *KG_RESTRICT qd0,
    const double *KG_RESTRICT x_ref, const double *KG_RESTRICT xd_ref,
    const double *KG_RESTRICT xdd_ref, const double *KG_RESTRICT force,
    const double *KG_RESTRICT gains, const double *KG_RESTRICT p_ctrl,
    const double *KG_RESTRICT p_plant, const double *KG_RESTRICT tau_limit,
    double *KG_RESTRICT t, double *KG_RESTRICT q, double *KG_RESTRICT qd, double *KG_RESTRICT tau,
    long *KG_RESTRICT bad)
{
    double kq[4][SIM_N], kv[4][SIM_N], qs[SIM_N], vs[SIM_N];
    const double *f0, *fh, *f1;
    double *qk, *vk, *uk;
    long k;
    int i, stage;
    const double half = 0.5 * dt, sixth = dt / 6.0;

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
        puma560_friction_task_fntsm_torque(qk, vk, x_ref + k * 3, xd_ref + k * 3,
            xdd_ref + k * 3, gains, p_ctrl, uk);
        sim_clip(uk, tau_limit);
        if (k == steps)
            break;
        f0 = force ? force + (2 * k) * SIM_N : NULL;
        fh = force ? force + (2 * k + 1) * SIM_N : NULL;
        f1 = force ? force + (2 * k + 2) * SIM_N : NULL;
        /* RK4 on x = (q, qd), x' = (qd, qdd(q, qd, tau + F(t))) */
        for (stage = 0; stage < 4; ++stage) {
            const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
            const double *force_at = stage == 0 ? f0 : (stage == 3 ? f1 : fh);
            for (i = 0; i < SIM_N; ++i) {
                qs[i] = stage ? qk[i] + h * kq[stage - 1][i] : qk[i];
                vs[i] = stage ? vk[i] + h * kv[stage - 1][i] : vk[i];
                kq[stage][i] = vs[i];
            }
            sim_accel(qs, vs, uk, force_at, p_plant, kv[stage]);
        }
        for (i = 0; i < SIM_N; ++i) {
            qk[SIM_N + i] = qk[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            vk[SIM_N + i] = vk[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    *bad = -1;
    return SIM_OK;
}

/* ---- batched loops in SIMD lanes (kg_simulate_batch.h) ---- */
#include "kg_simd.h"
#include "puma560_friction_simd.h"
#include "kg_simulate_batch.h"

/* Loops per SIMD block: KG_SIMD_W, 1 when built without lanes (no batch entry points). */
int puma560_friction_simd_width(void)
{
    return KG_SIMD_W;
}
#if KG_SIMD_W > 1

static void sim_plant_simd(const kg_vd *q, const kg_vd *qd, const kg_vd *tau,
                           const kg_vd *p, kg_vd *qdd)
{
    puma560_friction_forward_dynamics_simd(q, qd, tau, p, qdd);
}

static void sim_law_ntsm(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    puma560_friction_ntsm_torque_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * puma560_friction_simulate_batch_ntsm: `loops` independent runs of
 * puma560_friction_simulate_ntsm, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (29), p_ctrl, p_plant
 *               (1 each), tau_limit (n, or NULL: no limit)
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
int puma560_friction_simulate_batch_ntsm(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_ntsm, sim_plant_simd, 29, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

static void sim_law_fntsm(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    puma560_friction_fntsm_torque_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * puma560_friction_simulate_batch_fntsm: `loops` independent runs of
 * puma560_friction_simulate_fntsm, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (29), p_ctrl, p_plant
 *               (1 each), tau_limit (n, or NULL: no limit)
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
int puma560_friction_simulate_batch_fntsm(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_fntsm, sim_plant_simd, 29, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

static void sim_law_computed_torque(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    puma560_friction_computed_torque_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * puma560_friction_simulate_batch_computed_torque: `loops` independent runs of
 * puma560_friction_simulate_computed_torque, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (12), p_ctrl, p_plant
 *               (1 each), tau_limit (n, or NULL: no limit)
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
int puma560_friction_simulate_batch_computed_torque(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_computed_torque, sim_plant_simd, 12, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

static void sim_law_pd_gravity(const kg_vd *q, const kg_vd *qd, const kg_vd *q_ref,
                         const kg_vd *qd_ref, const kg_vd *qdd_ref, const kg_vd *gains,
                         const kg_vd *p, kg_vd *tau)
{
    puma560_friction_pd_gravity_simd(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau);
}

/*
 * puma560_friction_simulate_batch_pd_gravity: `loops` independent runs of
 * puma560_friction_simulate_pd_gravity, KG_SIMD_W at a time in SIMD lanes.
 *   in[10]      q0 (n), qd0 (n), q_ref, qd_ref, qdd_ref ((N + 1) x n each), force
 *               ((2N + 1) x n, or NULL: F = 0), gains (12), p_ctrl, p_plant
 *               (1 each), tau_limit (n, or NULL: no limit)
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
int puma560_friction_simulate_batch_pd_gravity(
    long loops, long steps, double dt, const double *const *in, const long *stride,
    long record_every, double *q_out, double *qd_out, double *tau_out, double *q_final,
    double *qd_final, double *err_sq, double *err_max, double *tau_max, long *bad)
{
    sim_batch(sim_law_pd_gravity, sim_plant_simd, 12, loops, steps, dt, in, stride,
              record_every,
              q_out, qd_out, tau_out, q_final, qd_final, err_sq, err_max, tau_max, bad);
    return SIM_OK;
}

#endif /* KG_SIMD_W > 1 */
