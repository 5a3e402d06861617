"""The physically consistent estimate: a semidefinite program over the standard parameters.

Wensing, Kim & Slotine (2017): a link's ten parameters are those of a rigid body (a
non-negative mass distribution) iff its pseudo-inertia J(π) ⪰ 0 (:mod:`.model`). With
the per-joint weights w_j = 1/σ_j of the WLS fit, solve

    min_π  ‖diag(w) (τ − Y π)‖² + λ Σ_k ((π_k − π⁰_k)/s_k)²
    s.t.   J_i(π) ⪰ δ_i 1 (every link),  F_v, F_c ≥ 0,  a ≥ 0,

with π⁰ the description's nominal parameters and s_k their scales; the regularization
(λ small) fixes the directions the data cannot see (the non-base combinations) at the
nominal values. The data enter only through a (b+1)×(b+1) square root of the Gram
matrix of the weighted [W_b | τ] (:mod:`.estimation`) with π_b = π₁ + K π₂, so the
program's size does not grow with the samples. The solution is then projected, link by
link, onto J ⪰ δ/2 (its eigenvalues clipped) and friction and armature onto ≥ 0, so
that the solver's tolerance cannot leave a slightly indefinite pseudo-inertia.
Solved by cvxpy with Clarabel (interior point), SCS when Clarabel is missing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.identification import IdentificationError
from sim.identification.estimation import square_root
from sim.identification.model import IdentificationModel

#: Default weight λ of the pull toward the nominal parameters (in χ² units).
REGULARIZATION = 1e-2
#: Margin δ_i = MARGIN · m⁰_i · (1 cm)² keeps the recovered inertias strictly valid.
MARGIN = 1e-4


@dataclass(frozen=True)
class ConsistentEstimate:
    """The full standard parameter set of the SDP and its solver's status."""

    values: np.ndarray
    status: str
    solver: str
    seconds: float


def parameter_scales(model: IdentificationModel, nominal: np.ndarray) -> np.ndarray:
    """s_k: per link m⁰, m⁰ ρ and m⁰ ρ² (ρ = max(|c⁰|, 0.1 m)); friction and armature
    max(|π⁰|, 0.1 · the largest of their kind, 1e-3)."""
    scales = np.ones_like(nominal)
    for row in model.layout.links:
        m = max(abs(nominal[row[0]]), 1e-3)
        rho = max(float(np.linalg.norm(nominal[row[1:4]])) / m, 0.1)
        scales[row[0]] = m
        scales[row[1:4]] = m * rho
        scales[row[4:]] = m * rho**2
    for column in model.layout.joints.T:
        idx = column[column >= 0]
        if len(idx):
            floor = max(0.1 * float(np.abs(nominal[idx]).max()), 1e-3)
            scales[idx] = np.maximum(np.abs(nominal[idx]), floor)
    return scales


def consistent_estimate(model: IdentificationModel, base, data, weights: np.ndarray,
                        nominal: np.ndarray | None = None,
                        regularization: float = REGULARIZATION) -> ConsistentEstimate:
    """Solve the SDP above from the compressed data ``data``
    (:class:`~sim.identification.estimation.Compressed`, columns [W_b | τ] of
    ``base``) with the joints' ``weights`` (n,)."""
    import time

    import cvxpy as cp

    nominal = model.standard() if nominal is None else nominal
    p = model.layout.size
    r = square_root(np.einsum("j,jab->ab", weights**2, data.G))
    scales = parameter_scales(model, nominal)
    x = cp.Variable(p)                  # π / s, well scaled for the solver
    pi = cp.multiply(scales, x)
    pi_b = pi[base.independent] + (base.K @ pi[base.dependent] if base.K.size else 0)
    columns = cp.hstack([pi_b, np.array([-1.0])])
    objective = cp.sum_squares(r @ columns) + regularization * cp.sum_squares(
        x - nominal / scales)
    constraints = []
    for row in model.layout.links:
        m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz = (pi[k] for k in row)
        half = 0.5 * (ixx + iyy + izz)
        J = cp.Variable((4, 4), symmetric=True)
        constraints += [
            J[0, 0] == half - ixx, J[1, 1] == half - iyy, J[2, 2] == half - izz,
            J[0, 1] == -ixy, J[0, 2] == -ixz, J[1, 2] == -iyz,
            J[0, 3] == hx, J[1, 3] == hy, J[2, 3] == hz, J[3, 3] == m,
            J >> margin_of(nominal[row[0]]) * np.eye(4)]
    for field in (0, 1, 3):              # viscous, Coulomb, armature ≥ 0; offset free
        idx = model.layout.joints[:, field]
        idx = idx[idx >= 0]
        if len(idx):
            constraints.append(x[idx] >= 0)
    problem = cp.Problem(cp.Minimize(objective), constraints)
    installed = cp.installed_solvers()
    solver = "CLARABEL" if "CLARABEL" in installed else "SCS"
    start = time.perf_counter()
    try:
        problem.solve(solver=solver)
    except (KeyboardInterrupt, SystemExit):
        raise
    except BaseException as exc:   # SolverError, or a panic of the Rust solver (pyo3's)
        first = (str(exc).splitlines() or [""])[0]
        raise IdentificationError(f"physically consistent estimate: {solver} failed "
                                  f"({type(exc).__name__}: {first}); check the data's "
                                  "scale and --regularization") from None
    seconds = time.perf_counter() - start
    if problem.status not in ("optimal", "optimal_inaccurate") or x.value is None:
        raise IdentificationError(f"physically consistent estimate: {solver} returned "
                                  f"{problem.status}; check the data")
    values = project(model, np.asarray(pi.value, dtype=float), nominal)
    return ConsistentEstimate(values, problem.status, solver, seconds)


def margin_of(nominal_mass: float) -> float:
    """δ of a link of nominal mass m⁰: MARGIN · m⁰ · (1 cm)²."""
    return MARGIN * max(abs(nominal_mass), 1e-3) * 1e-4


def project(model: IdentificationModel, pi: np.ndarray, nominal: np.ndarray) -> np.ndarray:
    """``pi`` with each pseudo-inertia's eigenvalues clipped at δ/2 and the friction
    coefficients and armatures at 0 (a no-op up to the solver's tolerance)."""
    out = pi.copy()
    for row, J in zip(model.layout.links, model.pseudo_inertias(pi), strict=True):
        w, v = np.linalg.eigh(J)
        floor = 0.5 * margin_of(nominal[row[0]])
        if w[0] >= floor:
            continue
        J = (v * np.maximum(w, floor)) @ v.T
        sigma = J[:3, :3]
        inertia = np.trace(sigma) * np.eye(3) - sigma
        out[row] = (J[3, 3], *J[:3, 3], inertia[0, 0], inertia[0, 1], inertia[0, 2],
                    inertia[1, 1], inertia[1, 2], inertia[2, 2])
    for field in (0, 1, 3):
        idx = model.layout.joints[:, field]
        idx = idx[idx >= 0]
        out[idx] = np.maximum(out[idx], 0.0)
    return out


def completion_exists(model: IdentificationModel, base, pi_b: np.ndarray,
                      nominal: np.ndarray | None = None) -> bool:
    """Whether some physically consistent standard set has the base parameters ``pi_b``
    (:class:`~sim.identification.base.BaseParameters` ``base``): the SDP's feasibility
    with π_b(π) = ``pi_b`` as a constraint (J_i ⪰ 0, friction and armature ≥ 0)."""
    import cvxpy as cp

    nominal = model.standard() if nominal is None else nominal
    scales = parameter_scales(model, nominal)
    x = cp.Variable(model.layout.size)
    pi = cp.multiply(scales, x)
    constraints = [pi[base.independent] + base.K @ pi[base.dependent] == pi_b]
    constraints += [_pseudo(pi, row) >> 0 for row in model.layout.links]
    for field in (0, 1, 3):
        idx = model.layout.joints[:, field]
        idx = idx[idx >= 0]
        if len(idx):
            constraints.append(x[idx] >= 0)
    problem = cp.Problem(cp.Minimize(cp.sum_squares(x - nominal / scales)), constraints)
    solver = "CLARABEL" if "CLARABEL" in cp.installed_solvers() else "SCS"
    try:
        problem.solve(solver=solver)
    except cp.error.SolverError:
        return False
    return problem.status in ("optimal", "optimal_inaccurate")


def _pseudo(pi, row):
    """The pseudo-inertia of one link as a cvxpy expression (symmetric by construction)."""
    import cvxpy as cp

    m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz = (pi[k] for k in row)
    half = 0.5 * (ixx + iyy + izz)
    return cp.bmat([[half - ixx, -ixy, -ixz, hx], [-ixy, half - iyy, -iyz, hy],
                    [-ixz, -iyz, half - izz, hz], [hx, hy, hz, m]])
