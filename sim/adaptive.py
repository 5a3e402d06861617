"""Adaptive sliding-mode control on the generated passivity regressor: a numpy closed loop
(issue 32, item 2, a first step toward adaptive FNTSM; not yet generated C, not in the
simulation kernel).

Slotine–Li with a fast-terminal reference velocity. With e1 = q_ref − q, e2 = q̇_ref − q̇
(radians, elementwise), Λ, B diagonal (Λ > 0, B ≥ 0), r > 1 and sig(x)^r = sign(x)|x|^r::

    q̇_r = q̇_ref + Λ e1 + B sig(e1)^r,        q̈_r = q̈_ref + Λ e2 + r B |e1|^{r−1} e2,
    s   = q̇ − q̇_r = −(e2 + Λ e1 + B sig(e1)^r),
    τ   = Y_r(q, q̇, q̇_r, q̈_r) π̂ − K_D s − K sat(s/φ),
    π̂̇  = −Γ Y_rᵀ s   (held at the bounds: a component at a bound stops there),

Y_r the generated ``passivity_regressor`` (Y_r π = M q̈_r + C q̇_r + G + τ_f(q̇), C the
Christoffel matrix) and π̂ the estimate of the standard parameters (its columns). s = 0 is
the surface e2 + Λ e1 + B sig(e1)^r = 0: linear near the target, faster far from it, with
no singular power (r − 1 > 0). The plant M q̈ + C q̇ + G + τ_f = τ gives
M ṡ + C s = −Y_r π̃ − K_D s − K sat(s/φ), π̃ = π − π̂, so along the loop (no disturbance,
the bounds inactive)

    V = ½ sᵀ M s + ½ π̃ᵀ Γ⁻¹ π̃,    V̇ = −sᵀ K_D s − sᵀ K sat(s/φ) ≤ 0

(Ṁ − 2C skew). With Γ = 0 and π̂ = π it is the non-adaptive law. It is not the paper's
FNTSM: that law's surface E1 + β sig(E1)^r + c sig(E2)^{p/q} is not a velocity error
q̇ − q̇_r, which V needs, and solving it for q̇ gives the power q/p < 1 of e1 whose
derivative (q̈_r) is singular at e1 = 0, the singularity NTSM removes.

The loop is integrated by classical RK4 on x = (q, q̇, π̂) with the law evaluated at every
stage (continuous control, no hold), so that V's decrease holds to integration error.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

#: ``reference(t) -> (q_ref, qd_ref, qdd_ref)`` at one time t (each (n,)), radians.
Reference = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class AdaptiveGains:
    """Gains of the adaptive law (module docstring): n values or one scalar each for
    ``lam`` (Λ > 0), ``beta`` (B ≥ 0), ``kd`` (K_D > 0), ``k`` (K ≥ 0), ``phi`` (φ > 0); the
    exponent ``r`` > 1; ``gamma`` (Γ's diagonal ≥ 0, P values, one per column of the
    regressor, or one scalar)."""

    lam: float | Sequence[float]
    kd: float | Sequence[float]
    gamma: float | Sequence[float]
    beta: float | Sequence[float] = 0.0
    r: float = 2.0
    k: float | Sequence[float] = 0.0
    phi: float | Sequence[float] = 0.05

    def diagonal(self, name: str, size: int) -> np.ndarray:
        """Field ``name`` as ``size`` floats, checked (one-line ValueError naming the fix)."""
        value = getattr(self, name)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"AdaptiveGains.{name}: expected a number or {size} numbers, "
                             f"got {value!r}") from None
        if array.ndim == 0:
            array = np.full(size, float(array))
        if array.shape != (size,):
            raise ValueError(f"AdaptiveGains.{name}: expected {size} values or a scalar, got "
                             f"shape {array.shape}")
        positive = name in ("lam", "kd", "phi")
        if not np.all(np.isfinite(array)) or np.any(array <= 0 if positive else array < 0):
            bound = "> 0" if positive else ">= 0"
            raise ValueError(f"AdaptiveGains.{name}: every value must be finite and {bound}, "
                             f"got {array.tolist()}")
        return array

    def validate(self, dof: int, columns: int) -> None:
        """Raise ``ValueError`` naming the first bad field."""
        for name in ("lam", "beta", "kd", "k", "phi"):
            self.diagonal(name, dof)
        self.diagonal("gamma", columns)
        if not (isinstance(self.r, (int, float)) and np.isfinite(self.r) and self.r > 1):
            raise ValueError(f"AdaptiveGains.r: must be a finite number > 1, got {self.r!r}")


@dataclass(frozen=True)
class AdaptiveRun:
    """A closed-loop run: samples k = 0..N at t_k = k dt.

    Attributes
    ----------
    t : (N + 1,)
    q, qd, q_ref, s, tau : (N + 1, n)
        State, reference, sliding variable and the torque at the samples.
    pi_hat : (N + 1, P)
        The estimate, part of the state.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    q_ref: np.ndarray
    s: np.ndarray
    tau: np.ndarray
    pi_hat: np.ndarray


def reference_rates(gains: AdaptiveGains, e1, e2, qd_ref, qdd_ref):
    """(q̇_r, q̈_r) of the module docstring for errors e1, e2 (n each)."""
    n = len(e1)
    lam, beta, r = gains.diagonal("lam", n), gains.diagonal("beta", n), float(gains.r)
    qd_r = qd_ref + lam * e1 + beta * np.sign(e1) * np.abs(e1) ** r
    qdd_r = qdd_ref + lam * e2 + r * beta * np.abs(e1) ** (r - 1) * e2
    return qd_r, qdd_r


def adaptive_torque(package: ModuleType, gains: AdaptiveGains, q, qd, q_ref, qd_ref, qdd_ref,
                    pi_hat, p=None, regressor: str = "passivity_regressor"):
    """(τ, s, Y_r) of the law at one state; ``p`` the controller's runtime parameters;
    ``regressor`` the generated function giving Y_r: ``"passivity_regressor"`` (π̂ the
    standard parameters) or ``"base_passivity_regressor"`` (π̂ the base parameters)."""
    n = len(q)
    qd_r, qdd_r = reference_rates(gains, q_ref - q, qd_ref - qd, qd_ref, qdd_ref)
    s = qd - qd_r
    kw = {} if p is None else {"p": p}
    y = getattr(package, regressor)(q, qd, qd_r, qdd_r, **kw)
    sat = np.clip(s / gains.diagonal("phi", n), -1.0, 1.0)
    tau = y @ pi_hat - gains.diagonal("kd", n) * s - gains.diagonal("k", n) * sat
    return tau, s, y


def simulate_adaptive(package: ModuleType, gains: AdaptiveGains, reference: Reference, q0, qd0,
                      pi0, *, duration: float, dt: float, params=None, plant_params=None,
                      bounds: tuple[np.ndarray, np.ndarray] | None = None,
                      regressor: str = "passivity_regressor") -> AdaptiveRun:
    """RK4 (the law at every stage) of the adaptive loop on ``package``'s plant
    (``forward_dynamics`` at ``plant_params``, default ``params``, default the package's);
    ``pi0`` the initial estimate (P,), ``bounds`` optional (lower, upper) of π̂,
    ``regressor`` as for :func:`adaptive_torque`."""
    n = package.DOF
    pi0 = np.asarray(pi0, dtype=float)
    gains.validate(n, len(pi0))
    if not (dt > 0 and duration > 0):
        raise ValueError(f"need dt > 0 and duration > 0, got dt={dt}, duration={duration}")
    steps = round(duration / dt)
    gamma = gains.diagonal("gamma", len(pi0))
    p_plant = plant_params if plant_params is not None else params
    kw_plant = {} if p_plant is None else {"p": np.asarray(p_plant, dtype=float)}
    lower, upper = bounds if bounds is not None else (None, None)

    def rates(t, x):
        q, qd, pi_hat = x[:n], x[n:2 * n], x[2 * n:]
        q_ref, qd_ref, qdd_ref = reference(t)
        tau, s, y = adaptive_torque(package, gains, q, qd, q_ref, qd_ref, qdd_ref, pi_hat,
                                    params, regressor)
        dpi = -gamma * (y.T @ s)
        if lower is not None:   # a component at a bound stops there
            dpi = np.where((pi_hat <= lower) & (dpi < 0) | (pi_hat >= upper) & (dpi > 0),
                           0.0, dpi)
        qdd = package.forward_dynamics(q, qd, tau, **kw_plant)
        return np.concatenate([qd, qdd, dpi]), tau, s, q_ref

    x = np.concatenate([np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float), pi0])
    out = {name: [] for name in ("x", "tau", "s", "q_ref")}
    for k in range(steps + 1):
        t = k * dt
        k1, tau, s, q_ref = rates(t, x)
        for name, value in zip(("x", "tau", "s", "q_ref"), (x, tau, s, q_ref), strict=True):
            out[name].append(value)
        if k == steps:
            break
        k2 = rates(t + dt / 2, x + dt / 2 * k1)[0]
        k3 = rates(t + dt / 2, x + dt / 2 * k2)[0]
        k4 = rates(t + dt, x + dt * k3)[0]
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if lower is not None:
            x[2 * n:] = np.clip(x[2 * n:], lower, upper)
    states = np.array(out["x"])
    return AdaptiveRun(np.arange(steps + 1) * dt, states[:, :n], states[:, n:2 * n],
                       np.array(out["q_ref"]), np.array(out["s"]), np.array(out["tau"]),
                       states[:, 2 * n:])
