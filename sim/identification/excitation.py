"""Optimized excitation trajectories: a finite Fourier series per joint (Swevers et al. 1997).

Joint j, H harmonics of the base pulsation ω_f = 2π / T:

    q_j(t)  = q_j⁰ + Σ_l (a_jl / (ω_f l)) sin(ω_f l t) − (b_jl / (ω_f l)) cos(ω_f l t)
    q̇_j(t)  = Σ_l a_jl cos(ω_f l t) + b_jl sin(ω_f l t)
    q̈_j(t)  = Σ_l −a_jl ω_f l sin(ω_f l t) + b_jl ω_f l cos(ω_f l t)

periodic with period T (so the data can be averaged over periods). q⁰ is the middle of
the position limits. The coefficients minimize cond(W_b), the condition number of the
base regressor stacked over one period, subject to the limits: every candidate is
scaled by the largest factor s ≤ 1 keeping q within [lower, upper], |q̇| ≤ q̇_max and
|q̈| ≤ q̈_max on the evaluation grid (the three are linear in the coefficients about q⁰),
so the search (L-BFGS-B, several random starts) is unconstrained and every iterate is
feasible. Positions are in [lower + margin, upper − margin], margin 2 % of the range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
from threadpoolctl import threadpool_limits

from sim.identification import IdentificationError
from sim.identification.base import BaseParameters
from sim.identification.model import IdentificationModel

MARGIN = 0.02


@dataclass(frozen=True)
class Limits:
    """(n,) lower and upper positions, |q̇| and |q̈| bounds."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class Fourier:
    """A finite Fourier series per joint: ``a``, ``b`` (n, H), ``q0`` (n,), ``period``."""

    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    period: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ at times ``t`` (N,), each (N, n)."""
        h = self.a.shape[1]
        w = 2 * np.pi / self.period * np.arange(1, h + 1)      # (H,)
        s, c = np.sin(np.outer(t, w)), np.cos(np.outer(t, w))  # (N, H)
        q = self.q0 + s @ (self.a / w).T - c @ (self.b / w).T
        qd = c @ self.a.T + s @ self.b.T
        qdd = -s @ (self.a * w).T + c @ (self.b * w).T
        return q, qd, qdd


def limits_of(robot, source: str, velocity: float | None = None,
              acceleration: float | None = None) -> Limits:
    """The limits of a :class:`codegen.robot.Robot`; a missing one is an error naming
    the joint and the key, unless a default ``velocity``/``acceleration`` is given."""
    rows = []
    for k, joint in enumerate(robot.joints):
        if joint.limits is None:
            raise IdentificationError(f"{source}: joint {joint.name!r} (#{k + 1}): no position "
                                      "limits; add limits = [lower, upper] to the description")
        v = joint.velocity_limit or velocity
        a = joint.acceleration_limit or acceleration
        for value, key, option in ((v, "velocity_limit", "--velocity-limit"),
                                   (a, "acceleration_limit", "--acceleration-limit")):
            if value is None:
                raise IdentificationError(f"{source}: joint {joint.name!r} (#{k + 1}): no "
                                          f"{key}; add {key} = ... to its table, or pass "
                                          f"{option}")
        rows.append((*joint.limits, v, a))
    lower, upper, vel, acc = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    return Limits(lower, upper, vel, acc)


def _scaled(x: np.ndarray, n: int, harmonics: int, period: float, limits: Limits,
            grid: np.ndarray, margin: float = 0.0) -> Fourier:
    a, b = x.reshape(2, n, harmonics)
    q0 = 0.5 * (limits.lower + limits.upper)
    unit = Fourier(np.zeros(n), a, b, period)
    dq, qd, qdd = unit.evaluate(grid)
    half = (0.5 - MARGIN) * (limits.upper - limits.lower)
    ratios = np.concatenate([np.abs(dq).max(0) / half, np.abs(qd).max(0) / limits.velocity,
                             np.abs(qdd).max(0) / limits.acceleration])
    s = (1.0 - margin) / max(float(ratios.max()), 1e-300)
    return Fourier(q0, s * a, s * b, period)


def condition(model: IdentificationModel, base: BaseParameters, trajectory: Fourier,
              grid: np.ndarray) -> float:
    """cond(W_b) of ``trajectory`` sampled at ``grid``."""
    W = model.Yb(*trajectory.evaluate(grid)).reshape(-1, base.size)   # the generated Y₁
    sv = np.linalg.svd(W, compute_uv=False)
    return float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf


def optimize(model: IdentificationModel, base: BaseParameters, limits: Limits,
             harmonics: int, period: float, samples: int = 0, starts: int = 3,
             iterations: int = 60, seed: int = 0) -> tuple[Fourier, float]:
    """The Fourier trajectory of least cond(W_b) found, and that condition number."""
    n = model.dof
    count = samples or max(4 * harmonics * 2 + 1, -(-3 * base.size // n), 60)
    grid = np.linspace(0.0, period, count, endpoint=False)
    rng = np.random.default_rng(seed)

    def cost(x: np.ndarray) -> float:
        c = condition(model, base, _scaled(x, n, harmonics, period, limits, grid), grid)
        return float(np.log(c)) if np.isfinite(c) else 1e3

    best_x, best = None, np.inf
    with threadpool_limits(1):   # thousands of small SVDs: threads only contend
        for _ in range(starts):
            x0 = rng.standard_normal(2 * n * harmonics)
            result = scipy.optimize.minimize(cost, x0, method="L-BFGS-B",
                                             options={"maxiter": iterations})
            if result.fun < best:
                best_x, best = result.x, float(result.fun)
    if best_x is None or not np.isfinite(best) or best >= 1e3:
        raise IdentificationError("excitation: no trajectory excites every base parameter; "
                                  "raise --harmonics")
    # The limits between samples: a trigonometric polynomial f of degree H sampled at M
    # points per period peaks at most ½ (π H / M)² max|f| above its samples (Bernstein's
    # inequality bounds f''), 1.2e-6 for M = 2000 H; the 1e-5 margin covers it.
    fine = np.linspace(0.0, period, 2000 * harmonics + 1)
    trajectory = _scaled(best_x, n, harmonics, period, limits, fine, margin=1e-5)
    return trajectory, condition(model, base, trajectory, grid)


def within_limits(trajectory: Fourier, limits: Limits, t: np.ndarray,
                  slack: float = 1e-9) -> bool:
    """Whether q, q̇, q̈ at ``t`` respect ``limits``."""
    q, qd, qdd = trajectory.evaluate(t)
    return bool(np.all(q >= limits.lower - slack) and np.all(q <= limits.upper + slack)
                and np.all(np.abs(qd) <= limits.velocity * (1 + slack) + slack)
                and np.all(np.abs(qdd) <= limits.acceleration * (1 + slack) + slack))
