/*
 * kg_simulate_batch.h: the batched closed-loop stepper of the generated simulation
 * kernels (<robot>_simulate.c includes it). Plain C99 with the vector types of
 * kg_simd.h, copied unchanged into each generated package; static functions only.
 *
 * Define before including: SIM_N (joints), SIM_GAINS (the largest gains input),
 * SIM_NUM_PARAMS (size of p, may be 0), and include kg_simd.h. Compiles to nothing
 * when KG_SIMD_W is 1.
 *
 * sim_batch runs `loops` independent loops of the scalar stepper of <robot>_simulate.c
 * (RK4, the controller sampled and held over the step, torques clipped), KG_SIMD_W
 * loops at a time, one per lane: every lane does the scalar stepper's arithmetic, in
 * the same order, on its own loop's data. The last block is padded with copies of its
 * last loop, whose lanes are dropped. A lane whose state is not finite at sample k is
 * marked bad[loop] = k and no longer recorded; the block stops when all its lanes are.
 */
#ifndef KG_SIMULATE_BATCH_H
#define KG_SIMULATE_BATCH_H

#if KG_SIMD_W > 1

#define SIM_P_SIZE (SIM_NUM_PARAMS > 0 ? SIM_NUM_PARAMS : 1)

/* The inputs of a batch, in[] and stride[] of the entry points, in this order. */
enum { SIM_Q0, SIM_QD0, SIM_QREF, SIM_QDREF, SIM_QDDREF, SIM_FORCE, SIM_GAIN, SIM_PCTRL,
       SIM_PPLANT, SIM_LIMIT, SIM_INPUTS };

/* law(q, qd, q_ref, qd_ref, qdd_ref, gains, p, tau); plant(q, qd, tau, p, qdd). */
typedef void (*sim_law_fn)(const kg_vd *, const kg_vd *, const kg_vd *, const kg_vd *,
                           const kg_vd *, const kg_vd *, const kg_vd *, kg_vd *);
typedef void (*sim_plant_fn)(const kg_vd *, const kg_vd *, const kg_vd *, const kg_vd *,
                             kg_vd *);

/* Lanes of `size` values: lane l from src + loop(l) * stride (stride 0: shared). */
static void sim_gather(kg_vd *dst, const double *src, long stride, long size, int count)
{
    long k;
    int l;
    if (count == KG_SIMD_W && stride > 0) {
        kg_vload_rows(dst, src, stride, size);
        return;
    }
    for (k = 0; k < size; ++k)
        for (l = 0; l < KG_SIMD_W; ++l)
            dst[k][l] = src[(l < count ? l : count - 1) * stride + k];
}

/* Loops [0, count) of a block; pointers already offset to the block's first loop. */
static void sim_block(sim_law_fn law, sim_plant_fn plant, long gains_size, int count,
                      long steps, double dt,
                      const double *const *in, const long *stride, long record_every,
                      double *q_out, double *qd_out, double *tau_out, double *q_final,
                      double *qd_final, double *err_sq, double *err_max, double *tau_max,
                      long *bad)
{
    kg_vd q[SIM_N], v[SIM_N], tau[SIM_N], qs[SIM_N], vs[SIM_N], total[SIM_N];
    kg_vd kq[4][SIM_N], kv[4][SIM_N], ref[3][SIM_N], force[3][SIM_N], limit[SIM_N];
    kg_vd gains[SIM_GAINS], p_ctrl[SIM_P_SIZE], p_plant[SIM_P_SIZE];
    kg_vd sq[SIM_N], emax[SIM_N], tmax[SIM_N];
    kg_vu alive = ~(kg_vu){0};
    const double half = 0.5 * dt, sixth = dt / 6.0;
    const long samples = record_every > 0 ? steps / record_every + 1 : 0;
    long k, row;
    int i, l, r, stage, any;

    sim_gather(q, in[SIM_Q0], stride[SIM_Q0], SIM_N, count);
    sim_gather(v, in[SIM_QD0], stride[SIM_QD0], SIM_N, count);
    sim_gather(gains, in[SIM_GAIN], stride[SIM_GAIN], gains_size, count);
    sim_gather(p_ctrl, in[SIM_PCTRL], stride[SIM_PCTRL], SIM_NUM_PARAMS, count);
    sim_gather(p_plant, in[SIM_PPLANT], stride[SIM_PPLANT], SIM_NUM_PARAMS, count);
    for (i = 0; i < SIM_N; ++i) {
        sq[i] = emax[i] = tmax[i] = limit[i] = kg_vset(0.0);
        for (r = 0; r < 3; ++r)
            force[r][i] = kg_vset(0.0);   /* F = 0 without a disturbance */
    }
    if (in[SIM_LIMIT])
        sim_gather(limit, in[SIM_LIMIT], stride[SIM_LIMIT], SIM_N, count);
    for (l = 0; l < count; ++l)
        bad[l] = -1;
    for (k = 0;; ++k) {
        /* a lane stays alive while its state is finite (x - x == 0) */
        kg_vd finite = kg_vset(0.0);
        for (i = 0; i < SIM_N; ++i)
            finite = finite + (q[i] - q[i]) + (v[i] - v[i]);
        alive &= (kg_vu)(finite == 0.0);
        any = 0;
        for (l = 0; l < count; ++l) {
            if (!alive[l] && bad[l] < 0)
                bad[l] = k;
            any |= alive[l] != 0;
        }
        if (!any)
            return;
        for (r = 0; r < 3; ++r)
            sim_gather(ref[r], in[SIM_QREF + r] + k * SIM_N, stride[SIM_QREF + r], SIM_N,
                       count);
        law(q, v, ref[0], ref[1], ref[2], gains, p_ctrl, tau);
        if (in[SIM_LIMIT])
            for (i = 0; i < SIM_N; ++i) {   /* as sim_clip: a NaN stays NaN */
                tau[i] = kg_vblend((kg_vu)(tau[i] > limit[i]), limit[i], tau[i]);
                tau[i] = kg_vblend((kg_vu)(tau[i] < -limit[i]), -limit[i], tau[i]);
            }
        for (i = 0; i < SIM_N; ++i) {
            const kg_vd e = kg_vfabs(ref[0][i] - q[i]), t = kg_vfabs(tau[i]);
            sq[i] = kg_vblend(alive, sq[i] + e * e, sq[i]);
            emax[i] = kg_vblend(alive & (kg_vu)(e > emax[i]), e, emax[i]);
            tmax[i] = kg_vblend(alive & (kg_vu)(t > tmax[i]), t, tmax[i]);
        }
        if (samples > 0 && k % record_every == 0) {
            row = k / record_every;
            for (l = 0; l < count; ++l) {
                double *qo = q_out + (l * samples + row) * SIM_N;
                double *vo = qd_out + (l * samples + row) * SIM_N;
                double *to = tau_out + (l * samples + row) * SIM_N;
                if (!alive[l])
                    continue;
                for (i = 0; i < SIM_N; ++i) {
                    qo[i] = q[i][l];
                    vo[i] = v[i][l];
                    to[i] = tau[i][l];
                }
            }
        }
        if (k == steps)
            break;
        for (r = 0; r < 3; ++r)
            if (in[SIM_FORCE])
                sim_gather(force[r], in[SIM_FORCE] + (2 * k + r) * SIM_N, stride[SIM_FORCE],
                           SIM_N, count);
        for (stage = 0; stage < 4; ++stage) {
            const double h = stage == 0 ? 0.0 : (stage == 3 ? dt : half);
            const int at = stage == 0 ? 0 : (stage == 3 ? 2 : 1);
            for (i = 0; i < SIM_N; ++i) {
                qs[i] = stage ? q[i] + h * kq[stage - 1][i] : q[i];
                vs[i] = stage ? v[i] + h * kv[stage - 1][i] : v[i];
                kq[stage][i] = vs[i];
                total[i] = tau[i] + force[at][i];   /* as sim_accel: tau + F (or + 0.0) */
            }
            plant(qs, vs, total, p_plant, kv[stage]);
        }
        for (i = 0; i < SIM_N; ++i) {
            q[i] = q[i] + sixth * (kq[0][i] + 2.0 * kq[1][i] + 2.0 * kq[2][i] + kq[3][i]);
            v[i] = v[i] + sixth * (kv[0][i] + 2.0 * kv[1][i] + 2.0 * kv[2][i] + kv[3][i]);
        }
    }
    for (l = 0; l < count; ++l) {
        for (i = 0; i < SIM_N; ++i) {
            err_sq[l * SIM_N + i] = sq[i][l];
            err_max[l * SIM_N + i] = emax[i][l];
            tau_max[l * SIM_N + i] = tmax[i][l];
            if (alive[l]) {
                q_final[l * SIM_N + i] = q[i][l];
                qd_final[l * SIM_N + i] = v[i][l];
            }
        }
    }
}

/* Every block of KG_SIMD_W loops of [0, loops); see the entry points' comment. The law
 * takes gains_size (<= SIM_GAINS) gains. */
static void sim_batch(sim_law_fn law, sim_plant_fn plant, long gains_size, long loops,
                      long steps, double dt,
                      const double *const *in, const long *stride, long record_every,
                      double *q_out, double *qd_out, double *tau_out, double *q_final,
                      double *qd_final, double *err_sq, double *err_max, double *tau_max,
                      long *bad)
{
    const long samples = record_every > 0 ? steps / record_every + 1 : 0;
    const double *at[SIM_INPUTS];
    long b, row;
    int i;
    for (b = 0; b < loops; b += KG_SIMD_W) {
        const int count = loops - b < KG_SIMD_W ? (int)(loops - b) : KG_SIMD_W;
        for (i = 0; i < SIM_INPUTS; ++i)
            at[i] = in[i] ? in[i] + b * stride[i] : NULL;
        row = b * samples * SIM_N;
        sim_block(law, plant, gains_size, count, steps, dt, at, stride, record_every,
                  q_out ? q_out + row : NULL, qd_out ? qd_out + row : NULL,
                  tau_out ? tau_out + row : NULL, q_final + b * SIM_N, qd_final + b * SIM_N,
                  err_sq + b * SIM_N, err_max + b * SIM_N, tau_max + b * SIM_N, bad + b);
    }
}

#endif /* KG_SIMD_W > 1 */

#endif /* KG_SIMULATE_BATCH_H */
