"""Adaptive FNTSM: the paper's FNTSM law with its model terms Y π̂ and π̂ estimated online
by recursive least squares on the filtered torque prediction error (issue 32, item 2).
K loops in lockstep, numpy over the batch.

Law. With e1 = q_ref − q, e2 = q̇_ref − q̇, E = κ e and the FNTSM gains
(:class:`codegen.gains.Gains`, :mod:`codegen.control` has the derivation)::

    s  = E1 + β sig(E1)^r + c sig(E2)^{p/q},
    u  = (q/p) c⁻¹ κ⁻¹ (1 + rβ|E1|^{r−1}) sig(E2)^{2−p/q},
    τ  = Y(q, q̇, q̇, q̈_ref + u) π̂ + [m M₀(q) + (1 − m) I] K sw(s),

Y the generated ``base_passivity_regressor`` (Y(q, q̇, q̇, a) π = M a + C q̇ + G (+ τ_f)),
π̂ the base parameters, M₀ the controller's nominal mass matrix and m = 1 for mass-scaled
switching. The model terms take the estimate; the switching keeps the nominal model, so
that an estimate that is poor in a direction the reference does not excite (on the Panda,
M(π̂) came out indefinite in the first 0.1 s) cannot weaken or reverse it. With π̂ the
nominal model's base parameters this is the generated ``fntsm_torque`` (to rounding), so
a loop with ``gain = 0`` is the kernel's FNTSM.

Estimate. The sampled plant gives one linear equation per sample: with q̈_k the mean
acceleration over the last control period, (q̇_k − q̇_{k−1}) / dt, and τ_{k−1} the torque
held over it, τ_{k−1} ≈ Y(q_k, q̇_k, q̇_k, q̈_k) π. Both sides pass a first-order low-pass
of bandwidth λ_f (Euler, the same on both sides, so the filtered equation Y_f π = τ_f keeps
holding) and π̂ follows recursive least squares with weight dt per sample::

    P⁺ = P − P Y_fᵀ (I/dt + Y_f P Y_fᵀ)⁻¹ Y_f P,    π̂⁺ = π̂ + dt P⁺ Y_fᵀ (τ_f − Y_f π̂),

from P(0) = ``gain`` · I, from t = ``start`` on (the filter's transient first). This is
the continuous P' = −P Y_fᵀ Y_f P, π̂' = P Y_fᵀ (τ_f − Y_f π̂) in the form that keeps P
positive for any dt. Unlike the Slotine–Li update of :mod:`sim.adaptive` (driven by the
sliding variable, a velocity error FNTSM's surface is not), it is driven by what the
model mispredicts, so it does not depend on the surface; an external disturbance is
mispredicted torque too and biases π̂ (none in the payload studies).

Why a boundary layer. Under sgn(s) switching and a held torque the late tracking error
is at the switching's chattering level and is not monotone in the model's error: on
qianjiang3 with a 3 kg payload, the model error scaled by ε from the truth (ε = 0) to the
nominal model (ε = 1) gave late L2 2.6e-5° (ε = 0), 1.3e-3° (0.01), 1.8e-3° (0.1),
9.6e-4° (0.5) and 5.3e-4° (1): a better but inexact model tracks worse. With
sw = sat(s/φ) it is proportional to the model error (φ = 0.1: 2.5e-5°, 2.7e-4°,
1.5e-3°, 3.2e-3° for ε = 0.01, 0.1, 0.5, 1), which is where an estimate pays.

Integration as the kernel (:mod:`sim.simulate`): RK4 with τ held over each step (ZOH),
the disturbance sampled at t = j dt/2, τ clipped to the torque limit.

Engines. ``"c"`` (the default) runs each loop in the generated kernel's
``<robot>_simulate_adaptive_fntsm`` (``templates/c/simulate.c.j2``; the estimator in
``kg_rls.h``), the loops spread over threads; ``"numpy"`` runs the K loops in lockstep
here, the twin the C is tested against (the same equations in the same order, equal to
rounding).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from codegen.gains import Gains
from sim import batch, simulate

#: ``reference(t) -> (q_ref, qd_ref, qdd_ref)`` for an array of times, each (len(t), n).
Reference = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: The regressor of the model terms (π̂ the base parameters).
REGRESSOR = "base_passivity_regressor"
#: Where the loops run (module docstring).
ENGINES = ("c", "numpy")


@dataclass(frozen=True)
class Estimation:
    """The estimator of the module docstring: ``filter`` λ_f > 0 [1/s], ``gain`` P(0) = gain·I
    (≥ 0; 0 freezes π̂: plain FNTSM), ``start`` ≥ 0 [s]. The default gain, 1000, was chosen
    on the payload studies (docs/sweep.md): with P(0) = I the estimate converged 10-100 ×
    slower."""

    filter: float = 50.0
    gain: float = 1000.0
    start: float = 0.05

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad field."""
        for name, positive in (("filter", True), ("gain", False), ("start", False)):
            value = getattr(self, name)
            ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
                  and math.isfinite(value) and (value > 0 if positive else value >= 0))
            if not ok:
                bound = "> 0" if positive else ">= 0"
                raise ValueError(f"Estimation.{name}: must be a finite number {bound}, "
                                 f"got {value!r}")


@dataclass(frozen=True)
class AdaptiveFNTSMBatch:
    """K loops on the grid t_k = k dt, k = 0..N.

    Attributes
    ----------
    t : (N + 1,)
    q, tau : (K, N + 1, n)
        Joint positions [rad] and the held torque (after the limit) [N m]; NaN from a
        loop's divergence on (τ at the last sample: the law there, never applied).
    q_ref : (N + 1, n)
    pi_hat : (K, M, P)
        π̂ at the samples 0, m, 2m, ... (m = ``pi_every``) and the last one.
    pi_t : (M,)
    diverged : (K,) bool
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    pi_hat: np.ndarray
    pi_t: np.ndarray
    diverged: np.ndarray


def _sig(x: np.ndarray, power: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** power


def _shaped(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as float64 broadcast to ``shape`` (a copy), or a one-line ValueError naming
    ``name`` and the shape expected."""
    array = np.asarray(value, dtype=float)
    try:
        return np.broadcast_to(array, shape).copy()
    except ValueError:
        want = ", ".join(map(str, shape))
        raise ValueError(f"{name}: expected shape ({want}) or one that broadcasts to it, got "
                         f"{array.shape}") from None


def fntsm_terms(gains: Gains, e1: np.ndarray, e2: np.ndarray, qdd_ref: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(a = q̈_ref + u, K sw(s)) of the module docstring."""
    n = e1.shape[-1]
    c, beta, k, phi, rest = np.split(gains.vector(n), [n, 2 * n, 3 * n, 4 * n])
    p, q, r, _, kappa = rest    # the generated law's gains layout (Gains.vector)
    pq = p / q
    big1, big2 = kappa * e1, kappa * e2
    s = big1 + beta * _sig(big1, r) + c * _sig(big2, pq)
    u = (1.0 + r * beta * np.abs(big1) ** (r - 1)) * _sig(big2, 2 - pq) / (pq * c * kappa)
    sw = np.where(phi > 0, np.clip(s / np.where(phi > 0, phi, 1.0), -1.0, 1.0), np.sign(s))
    return qdd_ref + u, k * sw


def adaptive_fntsm_torque(package: ModuleType, gains: Gains, q, qd, q_ref, qd_ref, qdd_ref,
                          pi_hat, params) -> np.ndarray:
    """τ of the module docstring at states (K, n), estimates ``pi_hat`` (K, P) or (P,)."""
    a, k_sw = fntsm_terms(gains, q_ref - q, qd_ref - qd, qdd_ref)
    model = np.einsum("...ip,...p->...i", getattr(package, REGRESSOR)(q, qd, qd, a, p=params),
                      pi_hat)
    if gains.switching == "mass-scaled":
        return model + np.einsum("...ij,...j->...i", package.mass_matrix(q, p=params), k_sw)
    return model + k_sw


def least_squares_step(cov: np.ndarray, pi: np.ndarray, y: np.ndarray, tau: np.ndarray,
                       weight: float) -> tuple[np.ndarray, np.ndarray]:
    """One recursive least-squares step on the equations y π = τ, weight ``weight`` (dt):
    (P⁺, π̂⁺) of the module docstring, for K estimates at once (P (K, P, P), π̂ (K, P),
    y (K, n, P), τ (K, n)). With exact equations, π̃ᵀ P⁻¹ π̃ (π̃ = π − π̂) does not
    increase: P⁺⁻¹ = P⁻¹ + w yᵀ y and P⁺⁻¹ π̃⁺ = P⁻¹ π̃."""
    gain_y = np.einsum("kpq,kiq->kpi", cov, y)                                # P yᵀ
    inner = np.eye(y.shape[1]) / weight + np.einsum("kip,kpj->kij", y, gain_y)
    cov = cov - np.einsum("kpi,kiq->kpq", gain_y,
                          np.linalg.solve(inner, np.swapaxes(gain_y, 1, 2)))
    miss = tau - np.einsum("kip,kp->ki", y, pi)
    return cov, pi + weight * np.einsum("kpq,kiq,ki->kp", cov, y, miss)


def simulate_adaptive_fntsm(package: ModuleType, gains: Gains, estimation: Estimation,
                            reference: Reference, q0: np.ndarray, qd0: np.ndarray,
                            pi0: np.ndarray, *, duration: float, dt: float,
                            params: np.ndarray, plant_params: np.ndarray,
                            disturbance: np.ndarray | None = None,
                            torque_limit: np.ndarray | None = None,
                            bounds: tuple[np.ndarray, np.ndarray] | None = None,
                            pi_every: int = 0, engine: str = "c",
                            threads: int | None = None) -> AdaptiveFNTSMBatch:
    """Simulate K adaptive FNTSM loops (module docstring).

    Parameters
    ----------
    package : module
        The generated package (``forward_dynamics``, ``base_passivity_regressor``).
    gains : Gains
        The FNTSM gains, shared.
    estimation : Estimation
    reference : callable
        Sampled at t = k dt (shared).
    q0, qd0 : (K, n)
    pi0 : (P,) or (K, P)
        Initial estimates (base parameters of the controller's model).
    duration, dt : float
        N = round(duration / dt) steps.
    params : (Pp,)
        The controller's runtime parameters (the kinematics it knows).
    plant_params : (K, Pp)
    disturbance : (K, 2N + 1, n), optional
        F at t = j dt / 2 [N m].
    torque_limit : (n,), optional
    bounds : (lower, upper), each (P,), optional
        π̂ is projected onto the box after every update (clipped componentwise).
    pi_every : int
        Record π̂ every ``pi_every`` steps (0: the first and last sample only).
    engine : ``"c"`` or ``"numpy"``
        The generated kernel (a C compiler needed) or the numpy twin.
    threads : int, optional
        Threads for the C loops; default the CPUs available (results do not depend on it).
    """
    q0 = np.atleast_2d(np.asarray(q0, dtype=float))
    loops, n = q0.shape
    manifest = getattr(getattr(package, "PACKAGE", None), "manifest", None)
    if manifest is not None and n != manifest.dof:
        raise ValueError(f"q0: expected shape (K, {manifest.dof}) ({manifest.robot}'s joints), "
                         f"got {q0.shape}")
    qd0 = _shaped("qd0", qd0, (loops, n))
    gains.validate(n)
    estimation.validate()
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if not (dt > 0 and duration > 0 and math.isfinite(dt) and math.isfinite(duration)):
        raise ValueError(f"need finite dt > 0 and duration > 0, got dt={dt}, "
                         f"duration={duration}")
    if isinstance(pi_every, bool) or not isinstance(pi_every, int) or pi_every < 0:
        raise ValueError(f"pi_every: expected an int >= 0, got {pi_every!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                or threads < 1):
        raise ValueError(f"threads: expected an int >= 1 or None, got {threads!r}")
    width = (manifest.function(REGRESSOR).outputs[0].shape[-1] if manifest is not None
             else np.shape(pi0)[-1])
    pi = _shaped("pi0", pi0, (loops, width))
    count = len(manifest.param_names) if manifest is not None else np.size(params)
    params = _shaped("params", params, (count,))
    plant = _shaped("plant_params", plant_params, (loops, count))
    steps = round(duration / dt)
    if steps < 1:
        raise ValueError(f"duration {duration} s is shorter than one step dt = {dt} s")
    t = np.arange(steps + 1) * dt
    q_ref, qd_ref, qdd_ref = (_shaped(name, x, (steps + 1, n)) for name, x in
                              zip(("q_ref", "qd_ref", "qdd_ref"), reference(t), strict=True))
    if disturbance is not None:
        disturbance = _shaped("disturbance", disturbance, (loops, 2 * steps + 1, n))
    if torque_limit is not None:
        torque_limit = _shaped("torque_limit", torque_limit, (n,))
        if not np.all(torque_limit >= 0):
            raise ValueError(f"torque_limit: must be >= 0, got {torque_limit.tolist()}")
    if bounds is not None:
        if len(bounds) != 2:
            raise ValueError("bounds: expected (lower, upper)")
        bounds = tuple(_shaped(name, b, (width,)) for name, b in
                       zip(("bounds[0] (lower)", "bounds[1] (upper)"), bounds, strict=True))
        if np.any(bounds[0] > bounds[1]):
            raise ValueError("bounds: lower must be <= upper componentwise")
    every = pi_every if pi_every > 0 else steps
    pi_steps = sorted({*range(0, steps + 1, every), steps})
    if engine == "c":
        return _simulate_c(package, gains, estimation, (q_ref, qd_ref, qdd_ref), q0, qd0, pi,
                           t, pi_steps, dt=dt, params=params, plant_params=plant,
                           disturbance=disturbance, torque_limit=torque_limit, bounds=bounds,
                           pi_every=pi_every, threads=threads)
    y_of, forward = getattr(package, REGRESSOR), package.forward_dynamics
    cov = np.broadcast_to(estimation.gain * np.eye(width), (loops, width, width)).copy()

    def plant_rates(x: np.ndarray, force: np.ndarray) -> np.ndarray:
        return np.concatenate([x[:, n:], forward(x[:, :n], x[:, n:], force, p=plant)], axis=1)

    x = np.concatenate([q0, qd0], axis=1)
    q_out = np.full((loops, steps + 1, n), np.nan)
    tau_out = np.full((loops, steps + 1, n), np.nan)
    pi_out = np.full((loops, len(pi_steps), width), np.nan)
    alive = np.ones(loops, dtype=bool)
    y_f = tau_f = tau = qd_last = None
    slot = 0
    with np.errstate(all="ignore"):
        for k in range(steps + 1):
            q, qd = x[:, :n], x[:, n:]
            if k > 0 and estimation.gain > 0:   # the last period's equation, filtered
                y = y_of(q, qd, qd, (qd - qd_last) / dt, p=params)
                if y_f is None:
                    y_f, tau_f = y, tau
                else:
                    y_f = y_f + (dt * estimation.filter) * (y - y_f)
                    tau_f = tau_f + (dt * estimation.filter) * (tau - tau_f)
                if t[k] >= estimation.start:
                    cov, pi = least_squares_step(cov, pi, y_f, tau_f, dt)
                    if bounds is not None:
                        pi = np.clip(pi, bounds[0], bounds[1])
            tau = adaptive_fntsm_torque(package, gains, q, qd, q_ref[k], qd_ref[k], qdd_ref[k],
                                        pi, params)
            if torque_limit is not None:
                tau = np.clip(tau, -torque_limit, torque_limit)
            alive &= np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(pi), axis=1)
            q_out[alive, k] = q[alive]
            tau_out[alive, k] = tau[alive]
            if k == pi_steps[slot]:
                pi_out[alive, slot] = pi[alive]
                slot += 1
            if k == steps:
                break
            forces = [tau if disturbance is None else tau + disturbance[:, 2 * k + j]
                      for j in range(3)]
            k1 = plant_rates(x, forces[0])
            k2 = plant_rates(x + dt / 2 * k1, forces[1])
            k3 = plant_rates(x + dt / 2 * k2, forces[1])
            k4 = plant_rates(x + dt * k3, forces[2])
            qd_last = qd.copy()
            x = np.where(alive[:, None], x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), x)
    return AdaptiveFNTSMBatch(t, q_out, tau_out, q_ref, pi_out, t[pi_steps], ~alive)


_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_ARGTYPES = [ctypes.c_long, ctypes.c_double, *[_DOUBLE_P] * 15, ctypes.c_long,
             *[_DOUBLE_P] * 5, ctypes.POINTER(ctypes.c_long)]


def kernel_entry(sim: simulate.Simulator):
    """``<robot>_simulate_adaptive_fntsm`` of a simulator's kernel (ctypes, argtypes set)."""
    lib = simulate.load_library(sim.library)
    entry = getattr(lib, f"{sim.robot}_simulate_adaptive_fntsm", None)
    if entry is None:
        raise ValueError(f"{sim.robot}: the simulation kernel has no adaptive FNTSM (it needs "
                         "fntsm_torque, base_passivity_regressor and mass_matrix); regenerate "
                         f"it with `kanegen generate {sim.robot}`")
    entry.argtypes = _ARGTYPES
    entry.restype = ctypes.c_int
    return entry


def _simulate_c(package: ModuleType, gains: Gains, estimation: Estimation, reference,
                q0: np.ndarray, qd0: np.ndarray, pi: np.ndarray, t: np.ndarray,
                pi_steps: list[int], *, dt: float, params, plant_params: np.ndarray,
                disturbance, torque_limit, bounds, pi_every: int,
                threads: int | None) -> AdaptiveFNTSMBatch:
    """The loops of :func:`simulate_adaptive_fntsm` in the generated kernel, one call each."""
    sim = simulate.simulator_of(package.PACKAGE)
    entry = kernel_entry(sim)
    loops, n = q0.shape
    steps, width = t.size - 1, pi.shape[1]

    # every array arrives checked and C-contiguous at its full shape (_shaped's copies)
    q_ref, qd_ref, qdd_ref = reference
    gain_vector = np.ascontiguousarray(gains.vector(n))
    settings = np.array([estimation.filter, estimation.start])
    lower, upper = (None, None) if bounds is None else bounds
    q = np.full((loops, steps + 1, n), np.nan)
    tau = np.full((loops, steps + 1, n), np.nan)
    pi_out = np.full((loops, len(pi_steps), width), np.nan)
    diverged = np.zeros(loops, dtype=bool)
    ptr = simulate.pointer

    def run(k: int) -> None:
        qd = np.empty((steps + 1, n))
        estimate = np.ascontiguousarray(pi[k])
        cov = estimation.gain * np.eye(width) if estimation.gain > 0 else None
        recorded = np.full((len(pi_steps), width), np.nan)
        bad = ctypes.c_long(-1)
        status = entry(steps, dt, ptr(q0[k].copy()), ptr(qd0[k].copy()), ptr(q_ref),
                       ptr(qd_ref), ptr(qdd_ref),
                       None if disturbance is None else ptr(disturbance[k]),
                       ptr(gain_vector), ptr(settings), ptr(estimate), ptr(cov), ptr(lower),
                       ptr(upper), ptr(params), ptr(plant_params[k]), ptr(torque_limit),
                       pi_every,
                       ptr(t.copy()), ptr(q[k]), ptr(qd), ptr(tau[k]), ptr(recorded),
                       ctypes.byref(bad))
        if status != 0:   # the rows from the first bad sample on are not the run's
            diverged[k] = True
            q[k, bad.value:] = tau[k, bad.value:] = np.nan
            recorded[np.searchsorted(pi_steps, bad.value):] = np.nan
        pi_out[k] = recorded

    batch.parallel(loops, threads or batch.default_threads(), run)
    return AdaptiveFNTSMBatch(t, q, tau, q_ref, pi_out, t[pi_steps], diverged)
