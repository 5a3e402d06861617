"""K adaptive closed loops in lockstep: :func:`sim.adaptive.simulate_adaptive` vectorised
over a batch, for the sweeps (:mod:`sim.sweep.chunks`).

The law, the plant and the integration are those of :mod:`sim.adaptive` (its docstring
has the equations): with e1 = q_ref − q, e2 = q̇_ref − q̇ (radians),

    q̇_r = q̇_ref + Λ e1 + B sig(e1)^r,   s = q̇ − q̇_r,
    τ   = Y_r(q, q̇, q̇_r, q̈_r) π̂ − K_D s − K sat(s/φ),   π̂̇ = −Γ Y_rᵀ s,

classical RK4 on x = (q, q̇, π̂) with the law evaluated at every stage (continuous
control, no hold: unlike the kernel's laws, :mod:`sim.simulate`, which hold τ over a
step). Y_r is the generated ``base_passivity_regressor`` (π̂ the base parameters, the
default here: the identifiable combinations) or ``passivity_regressor``. Two additions
for the sweeps, both at every stage: a disturbance F(t) on the plant,
M q̈ + C q̇ + G = τ + F, sampled at t = j dt/2 as the kernel samples it, and a
symmetric torque limit (τ clipped before it reaches the plant and the record).

Each loop's arithmetic is independent of the others' (the generated functions evaluate
a leading batch axis row by row), so a loop's result does not depend on its batch. A
loop whose state becomes non-finite is frozen from that step (its later samples NaN)
and flagged, and the others run on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from sim.adaptive import AdaptiveGains

#: ``reference(t) -> (q_ref, qd_ref, qdd_ref)`` for an array of times, each (len(t), n).
Reference = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class AdaptiveBatch:
    """K adaptive loops on the grid t_k = k dt, k = 0..N.

    Attributes
    ----------
    t : (N + 1,)
    q, tau : (K, N + 1, n)
        Joint positions [rad] and the torque the law commands at the samples [N m]
        (after the limit); NaN from a loop's divergence on.
    q_ref : (N + 1, n)
    pi_hat : (K, M, P)
        The estimate at the samples 0, m, 2m, ... (m = ``pi_every``) and at the last one.
    pi_t : (M,)
        Their times.
    diverged : (K,) bool
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    pi_hat: np.ndarray
    pi_t: np.ndarray
    diverged: np.ndarray


def _diagonals(gains: AdaptiveGains, n: int, columns: int) -> dict[str, np.ndarray]:
    gains.validate(n, columns)
    return {name: gains.diagonal(name, n) for name in ("lam", "beta", "kd", "k", "phi")} | {
        "gamma": gains.diagonal("gamma", columns)}


def simulate_adaptive_batch(package: ModuleType, gains: AdaptiveGains, reference: Reference,
                            q0: np.ndarray, qd0: np.ndarray, pi0: np.ndarray, *,
                            duration: float, dt: float, params: np.ndarray,
                            plant_params: np.ndarray, disturbance: np.ndarray | None = None,
                            torque_limit: np.ndarray | None = None,
                            regressor: str = "base_passivity_regressor",
                            pi_every: int = 0) -> AdaptiveBatch:
    """Simulate K adaptive loops (module docstring).

    Parameters
    ----------
    package : module
        The generated package (``forward_dynamics`` and ``regressor``, batch axes).
    gains : AdaptiveGains
        Shared by every loop; ``gamma`` has one value or one per column of Y_r.
    reference : callable
        Sampled at t = j dt / 2, j = 0..2N (the RK4 stages), shared.
    q0, qd0 : (K, n)
        Initial states.
    pi0 : (P,) or (K, P)
        Initial estimates (the controller's model's parameters).
    duration, dt : float
        N = round(duration / dt) steps.
    params : (Pp,)
        The controller's runtime parameters (shared).
    plant_params : (K, Pp)
        Each plant's runtime parameters.
    disturbance : (K, 2N + 1, n), optional
        F at t = j dt / 2 [N m].
    torque_limit : (n,), optional
        |τ| clipped to it.
    pi_every : int
        Record π̂ every ``pi_every`` steps (0: the first and last sample only).
    """
    q0 = np.atleast_2d(np.asarray(q0, dtype=float))
    qd0 = np.atleast_2d(np.asarray(qd0, dtype=float))
    loops, n = q0.shape
    pi0 = np.broadcast_to(np.asarray(pi0, dtype=float), (loops, np.shape(pi0)[-1])).copy()
    g = _diagonals(gains, n, pi0.shape[1])
    r = float(gains.r)
    if not (dt > 0 and duration > 0):
        raise ValueError(f"need dt > 0 and duration > 0, got dt={dt}, duration={duration}")
    steps = round(duration / dt)
    half = np.arange(2 * steps + 1) * (dt / 2)
    ref = [np.asarray(x, dtype=float) for x in reference(half)]
    plant = np.asarray(plant_params, dtype=float)
    y_of = getattr(package, regressor)
    forward = package.forward_dynamics

    def rates(j: int, x: np.ndarray):
        q, qd, pi_hat = x[:, :n], x[:, n:2 * n], x[:, 2 * n:]
        e1, e2 = ref[0][j] - q, ref[1][j] - qd
        qd_r = ref[1][j] + g["lam"] * e1 + g["beta"] * np.sign(e1) * np.abs(e1) ** r
        qdd_r = ref[2][j] + g["lam"] * e2 + r * g["beta"] * np.abs(e1) ** (r - 1) * e2
        s = qd - qd_r
        y = y_of(q, qd, qd_r, qdd_r, p=params)
        tau = (np.einsum("kip,kp->ki", y, pi_hat) - g["kd"] * s
               - g["k"] * np.clip(s / g["phi"], -1.0, 1.0))
        if torque_limit is not None:
            tau = np.clip(tau, -torque_limit, torque_limit)
        applied = tau if disturbance is None else tau + disturbance[:, j]
        qdd = forward(q, qd, applied, p=plant)
        dpi = -g["gamma"] * np.einsum("kip,ki->kp", y, s)
        return np.concatenate([qd, qdd, dpi], axis=1), tau

    x = np.concatenate([q0, qd0, pi0], axis=1)
    q_out = np.full((loops, steps + 1, n), np.nan)
    tau_out = np.full((loops, steps + 1, n), np.nan)
    every = pi_every if pi_every > 0 else steps
    pi_steps = sorted({*range(0, steps + 1, every), steps})
    pi_out = np.full((loops, len(pi_steps), pi0.shape[1]), np.nan)
    alive = np.ones(loops, dtype=bool)
    slot = 0
    with np.errstate(all="ignore"):
        for k in range(steps + 1):
            k1, tau = rates(2 * k, x)
            ok = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(k1), axis=1)
            alive &= ok
            q_out[alive, k] = x[alive, :n]
            tau_out[alive, k] = tau[alive]
            if k == pi_steps[slot]:
                pi_out[alive, slot] = x[alive, 2 * n:]
                slot += 1
            if k == steps:
                break
            k2 = rates(2 * k + 1, x + dt / 2 * k1)[0]
            k3 = rates(2 * k + 1, x + dt / 2 * k2)[0]
            k4 = rates(2 * k + 2, x + dt * k3)[0]
            step = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            x = np.where(alive[:, None], step, x)   # a diverged loop stays frozen
    t = np.arange(steps + 1) * dt
    return AdaptiveBatch(t, q_out, tau_out, ref[0][::2], pi_out, t[pi_steps], ~alive)
