"""The linearization and the RKMK4 step's Jacobian on a floating base's configuration
manifold, composed in numpy of the package's generated ``forward_dynamics_derivatives``
and ``integrate_jacobians`` (no generated code of their own).

Tangent coordinates: a configuration near q is q ⊕ δq = ``integrate(q, δq)``, δq ∈ R^nv
in q's tangent ([v; ω] of the base in its frame, then the joints: Pinocchio's free flyer),
and a configuration q' near a nominal q̄ is measured by δq = ``difference(q̄, q')``. The
velocity v is body-trivialized (the same coordinates at every q), so it needs no
transport. Everything takes any leading batch shape; ``dt`` is a float.

:func:`linearize_manifold`: for ẋ = f(q, v, τ) = (v, q̈(q, v, τ)),

    A = ∂(v, q̈)/∂(δq, v) = [[0, I], [∂q̈/∂δq, ∂q̈/∂v]],   B = ∂(v, q̈)/∂τ = [[0], [M⁻¹]],

∂q̈/∂δq = ∂q̈(q ⊕ δq, v, τ)/∂δq at δq = 0 (Pinocchio's ``computeABADerivatives``). The top
row is that of the trivialized v, not of a chart: in the fixed chart θ ↦ q ⊕ θ the rate
θ̇ = J(θ)⁻¹ v has ∂θ̇/∂θ = −½ ad_v on the base at θ = 0, which A leaves out (as
Crocoddyl's free-forward-dynamics action model).

:func:`rk4_step_manifold_jacobian`: the step of :func:`sim.rk4.rk4_step_manifold` (RKMK4:
q⁺ = q ⊕ Θ, classical RK4 on (θ, v) from (0, v) with θ̇ = J(θ)⁻¹ v, v̇ = q̈(q ⊕ θ, v, τ),
J = ∂(q ⊕ θ)/∂θ) and

    ∂(δq⁺, v⁺)/∂(δq, v, τ),   δq⁺ = difference(q⁺, q⁺(q ⊕ δq, v + δv, τ + δτ)).

With D₀ᵢ, D₁ᵢ = ``integrate_jacobians(q, θᵢ)`` (∂(q ⊕ θ)/∂q, ∂(q ⊕ θ)/∂θ), the stages'
perturbations are, for the tuple δ = (δq, δv, δτ),

    δaᵢ = D₀ᵢ δq + D₁ᵢ δθᵢ                          (stage i's configuration, its tangent)
    δkvᵢ = ∂q̈/∂δq δaᵢ + ∂q̈/∂v δvelᵢ + M⁻¹ δτ
    δktᵢ = J(θᵢ)⁻¹ δvelᵢ + Hᵢ δθᵢ,   Hᵢ = ∂(J(θ)⁻¹ w)/∂θ at θᵢ, w = velᵢ
    δθᵢ₊₁ = cᵢ dt δktᵢ,   δvelᵢ₊₁ = δv + cᵢ dt δkvᵢ   (θ₁ = 0, vel₁ = v; c = ½, ½, 1)
    δq⁺ = D₀(q, Θ) δq + D₁(q, Θ) dt/6 Σ wᵢ δktᵢ,   δv⁺ = δv + dt/6 Σ wᵢ δkvᵢ.

J is the right Jacobian of exp on SE(3) for the base ([v; ω] rows and columns) and 1 on
the joints, so J⁻¹ = x/(1 − e⁻ˣ) at x = ad_θ, = Σₖ cₖ ad_θᵏ (c₀ = 1, c₁ = ½, c₂ₘ = B₂ₘ/(2m)!,
Bernoulli numbers) and Hᵢ comes from that series: pₖ = ad_θ pₖ₋₁, p₀ = w, ∂pₖ/∂θ =
ad_θ ∂pₖ₋₁/∂θ − ad_{pₖ₋₁}. The series converges for |θ_ω| < 2π. It stops once the next
term's bound |cₖ| k ‖ad_θ‖_F^{k−1} falls below 1e-17 (relative to |w|: four to eight
terms at a step's stages, θ = c dt ẋ small) and after :data:`SERIES_TERMS` terms at most,
whose remainder is of order (|θ_ω|/2π)^SERIES_TERMS; a stage that turns the base by more
than 1 rad raises ValueError.
"""

from __future__ import annotations

from fractions import Fraction
from types import ModuleType

import numpy as np

__all__ = ["SERIES_TERMS", "linearize_manifold", "rk4_step_manifold_jacobian"]

_C = (0.5, 0.5, 1.0)
_W = (1.0, 2.0, 2.0, 1.0)
#: Most terms of the dexp⁻¹ series summed for ∂(J⁻¹ w)/∂θ.
SERIES_TERMS = 24
#: The series stops once the next term's bound |cₖ| k ‖ad_θ‖ᵏ⁻¹ (relative to |w|) is below.
_STOP = 1e-17
_BERNOULLI_EVEN = (Fraction(1, 6), Fraction(-1, 30), Fraction(1, 42), Fraction(-1, 30),
                   Fraction(5, 66), Fraction(-691, 2730), Fraction(7, 6), Fraction(-3617, 510),
                   Fraction(43867, 798), Fraction(-174611, 330), Fraction(854513, 138),
                   Fraction(-236364091, 2730))   # B₂ … B₂₄


def _series() -> tuple[float, ...]:
    """c₀ … c_{SERIES_TERMS} of J⁻¹ = Σ cₖ ad_θᵏ."""
    out, factorial = [1.0, 0.5], 1
    for k in range(2, SERIES_TERMS + 1):
        factorial *= k
        out.append(float(_BERNOULLI_EVEN[k // 2 - 1] / factorial) if k % 2 == 0 else 0.0)
    return tuple(out)


_COEFFICIENTS = _series()


def _check_floating(package: ModuleType) -> None:
    """ValueError unless ``package`` is a floating base's (nq = nv + 1, integrate_jacobians)."""
    manifest = getattr(getattr(package, "PACKAGE", None), "manifest", None)
    floating = manifest.floating if manifest is not None else hasattr(package, "integrate")
    if not floating or not hasattr(package, "integrate_jacobians"):
        raise ValueError(f"{getattr(manifest, 'robot', package.__name__)}: the manifold "
                         "linearization needs a floating base's package (with integrate_jacobians "
                         "and forward_dynamics_derivatives); use sim.rk4.linearize on a fixed base")


def linearize_manifold(package: ModuleType, q, v, tau, **params):
    """(A, B) of ẋ = (v, q̈(q, v, τ)) in q's tangent (module docstring): A (nv·2 × nv·2) =
    [[0, I], [∂q̈/∂δq, ∂q̈/∂v]], B (2 nv × nv) = [[0], [M⁻¹]], any batch shape."""
    _check_floating(package)
    dq, dv, dtau = package.forward_dynamics_derivatives(q, v, tau, **params)
    n = dq.shape[-1]
    batch = dq.shape[:-2]
    a, b = np.zeros((*batch, 2 * n, 2 * n)), np.zeros((*batch, 2 * n, n))
    a[..., :n, n:] = np.eye(n)
    a[..., n:, :n], a[..., n:, n:] = dq, dv
    b[..., n:, :] = dtau
    return a, b


def _ad(xi: np.ndarray) -> np.ndarray:
    """ad_ξ (6 × 6) of ξ = [v; ω] (batch + (6,)): ad_ξ η = [ω × η_v + v × η_ω; ω × η_ω]."""
    out = np.zeros((*xi.shape[:-1], 6, 6))
    for block, part in (((slice(0, 3), slice(0, 3)), xi[..., 3:]),
                        ((slice(0, 3), slice(3, 6)), xi[..., :3]),
                        ((slice(3, 6), slice(3, 6)), xi[..., 3:])):
        x, y, z = part[..., 0], part[..., 1], part[..., 2]
        sub = out[(..., *block)]
        sub[..., 0, 1], sub[..., 0, 2], sub[..., 1, 2] = -z, y, -x
        sub[..., 1, 0], sub[..., 2, 0], sub[..., 2, 1] = z, -y, x
    return out


_GENERATORS = _ad(np.eye(6)).reshape(6, 36)   # ad_ξ = Σⱼ ξⱼ ad_{eⱼ}


def _ad_linear(xi: np.ndarray) -> np.ndarray:
    """:func:`_ad` by its linearity in ξ (one product: the series' inner loop)."""
    return (xi @ _GENERATORS).reshape(*xi.shape[:-1], 6, 6)


def _inverse_jacobian_derivative(theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The base's 6 × 6 block (batch + (6, 6)) of H = ∂(J(θ)⁻¹ w)/∂θ by the dexp⁻¹ series
    (module docstring); H is zero elsewhere (J = 1 on the joints)."""
    base, wb = theta[..., :6], w[..., :6]
    if np.any(np.linalg.norm(base[..., 3:], axis=-1) > 1.0):
        raise ValueError("rk4_step_manifold_jacobian: a stage rotates the base by more than "
                         "1 rad (|dt ω| too large); take a smaller dt")
    ad = _ad_linear(base)
    p, dp = wb, np.zeros((*wb.shape, 6))
    h = np.zeros_like(dp)
    size = float(np.sqrt((ad ** 2).sum(axis=(-2, -1))).max(initial=0.0))   # ≥ ‖ad_θ‖₂
    for k, c in enumerate(_COEFFICIENTS[1:], start=1):
        dp = ad @ dp - _ad_linear(p)
        p = (ad @ p[..., None])[..., 0]
        if c:
            h = h + c * dp
        if k % 2 == 0 and k + 2 < len(_COEFFICIENTS) and (
                abs(_COEFFICIENTS[k + 2]) * (k + 2) * size ** (k + 1) < _STOP):
            break   # the next term's bound, relative to |w|, is below rounding
    return h


def _base_solve(jac: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """J⁻¹ rhs (rhs a vector or a matrix) for J = ``integrate_jacobians``' second output:
    the base's 6 × 6 block solved, the joints' rows (J = 1 there) copied."""
    vector = rhs.ndim == jac.ndim - 1
    out = np.array(rhs[..., None] if vector else rhs, dtype=float)
    out[..., :6, :] = np.linalg.solve(jac[..., :6, :6], out[..., :6, :])
    return out[..., 0] if vector else out


def rk4_step_manifold_jacobian(package: ModuleType, q, v, u, dt: float, **params):
    """(q⁺, v⁺, ∂(δq⁺, v⁺)/∂(δq, v) (2 nv × 2 nv), ∂(δq⁺, v⁺)/∂τ (2 nv × nv)) of one
    :func:`sim.rk4.rk4_step_manifold` step (the module docstring's chain rule), any batch
    shape; δq⁺ in the tangent at q⁺ (``difference(q⁺, ·)``)."""
    _check_floating(package)
    q, v, u = (np.asarray(x, float) for x in (q, v, u))
    n = v.shape[-1]
    batch = np.broadcast_shapes(q.shape[:-1], v.shape[:-1], u.shape[:-1])
    q, v, u = (np.broadcast_to(x, (*batch, x.shape[-1])) for x in (q, v, u))
    width = 3 * n
    select_q, select_v = np.zeros((n, width)), np.zeros((n, width))
    select_q[:, :n], select_v[:, n:2 * n] = np.eye(n), np.eye(n)

    theta, vel = np.zeros_like(v), v
    d_theta = np.zeros((*batch, n, width))
    d_vel = np.broadcast_to(select_v, (*batch, n, width))
    total_t, total_v = np.zeros_like(v), np.zeros_like(v)
    d_total_t, d_total_v = np.zeros((*batch, n, width)), np.zeros((*batch, n, width))
    for i in range(4):
        if i == 0:
            at, kt, d_kt, d_at = q, vel, d_vel, select_q
        else:
            d0, d1 = package.integrate_jacobians(q, theta)
            at = package.integrate(q, theta)
            kt, d_kt = _base_solve(d1, vel), _base_solve(d1, d_vel)
            d_kt[..., :6, :] += _inverse_jacobian_derivative(theta, vel) @ d_theta[..., :6, :]
            d_at = d1 @ d_theta
            d_at[..., :n] += d0
        kv = package.forward_dynamics(at, vel, u, **params)
        aq, av, minv = package.forward_dynamics_derivatives(at, vel, u, **params)
        d_kv = aq @ d_at + av @ d_vel
        d_kv[..., 2 * n:] += minv
        total_t, total_v = total_t + _W[i] * kt, total_v + _W[i] * kv
        d_total_t, d_total_v = d_total_t + _W[i] * d_kt, d_total_v + _W[i] * d_kv
        if i < 3:
            theta, vel = _C[i] * dt * kt, v + _C[i] * dt * kv
            d_theta, d_vel = _C[i] * dt * d_kt, select_v + _C[i] * dt * d_kv
    step = dt / 6 * total_t
    d0, d1 = package.integrate_jacobians(q, step)
    d_q = d1 @ (dt / 6 * d_total_t)
    d_q[..., :n] += d0
    d_v = select_v + dt / 6 * d_total_v
    jac = np.concatenate([d_q, d_v], axis=-2)
    return (package.integrate(q, step), v + dt / 6 * total_v, jac[..., :2 * n],
            jac[..., 2 * n:])
