"""The free-flyer root joint of a floating base: its coordinates and the map to twists.

A floating robot (:attr:`codegen.robot.Robot.base`) has Pinocchio's free-flyer layout
in front of its joints' coordinates:

- configuration ``q[0:7]`` = [p; x, y, z, w]: the base frame's origin in the world and
  the unit quaternion of its orientation R (world ← base), scalar last;
- velocity ``v[0:6]`` = [v_b; ω_b]: the linear velocity of the base origin and the
  angular velocity, both in the base frame (the body twist, linear part first); q̈, τ
  and M's first six rows and columns use the same order, τ[0:6] = [f; n] the wrench on
  the base in its frame.

Inside the derivation twists stay [ω; v] (:mod:`codegen.robot`): the body twist of the
base is ξ_b = [ω_b; v_b] = :func:`twist` (v[0:6]); this module is the one place that
swaps the halves. Gravity enters the base's dynamics only through its direction in the
base frame, g_b = Rᵀ g (:func:`gravity_in_base`); M does not depend on the base's pose.

A non-unit quaternion is normalised: :func:`rotation` is the rotation of q/|q| (one
division), so every generated dynamics function sees the orientation it names.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

#: Sizes of the free-flyer's configuration and velocity.
NQ, NV = 7, 6
#: Where the base position and quaternion (x, y, z, w) sit in q.
POSITION, QUATERNION = slice(0, 3), slice(3, 7)
#: Where the base's linear and angular velocity (base frame) sit in v.
LINEAR, ANGULAR = slice(0, 3), slice(3, 6)
#: The neutral configuration of the base: at the origin, not turned.
NEUTRAL = (0, 0, 0, 0, 0, 0, 1)


def twist(v: Sequence[sp.Expr]) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """(ω, v) of the base's body twist [ω; v] from the free-flyer velocity [v_b; ω_b]."""
    return list(v[ANGULAR]), list(v[LINEAR])


def generalized_force(moment: Sequence[sp.Expr], force: Sequence[sp.Expr]) -> list[sp.Expr]:
    """The free-flyer's τ = [f; n] from a wrench (n, f) on the base in its frame."""
    return [*force, *moment]


def rotation(quaternion: Sequence[sp.Expr]) -> list[list[sp.Expr]]:
    """R (world ← base) of the quaternion (x, y, z, w) normalised: with s = 2 / |q|²,
    R = 1 + s (w û + û²) for u = (x, y, z), the rotation of q / |q|."""
    x, y, z, w = quaternion
    s = 2 / (x * x + y * y + z * z + w * w)
    return [[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]]


def gravity_in_base(rot: Sequence[Sequence[sp.Expr]], gravity: Sequence[sp.Expr]
                    ) -> list[sp.Expr]:
    """g_b = Rᵀ g: the world's gravity in the base frame."""
    return [sum((rot[k][a] * gravity[k] for k in range(3)), sp.S.Zero) for a in range(3)]


# --- The configuration manifold SE(3) of the base: exp6, log6 and the Jacobians of
# integrate, branch-free (no Piecewise: the same straight line in every backend).
#
# Notation: v = [ρ; φ] is a free-flyer velocity (linear first, base frame), θ = |φ|,
# x = θ/2, φ̂ the skew matrix of φ (φ̂ a = φ × a). The ratios that are exact at φ = 0
# once θ is regularised (sin x / θ, sin² x / θ², ...) use θ_s = sqrt(φ·φ + TINY)
# (:func:`angle`). Each is an even function of θ, so θ_s² − θ² = TINY moves it by about
# TINY (nothing in a double) at every φ, and at φ = 0 every one is exact. TINY = 1e-60
# keeps θ_s ≥ 1e-30, so an AD tool's derivatives of these ratios (θ_s⁻⁴ and beyond:
# CasADi's jacobian of integrate) stay finite at φ = 0; with 1e-200 they overflowed to
# inf · 0 = NaN below |φ| ~ 1e-90.
# 1 − cos θ is written 2 sin² x (no cancellation). The coefficients whose closed form
# cancels at small θ ((θ − sin θ)/θ³ and the like: relative error ~ε/θ² or worse) are a
# Taylor polynomial below a threshold and the closed form above it, selected
# arithmetically by :func:`_step` (sign(), branch-free in every backend); each is then
# accurate to a few ulps at every θ (:func:`coefficients`).

#: The regularisation of θ² (θ_s² = φ·φ + TINY).
TINY = sp.Float("1e-60")
#: Terms of each coefficient's Taylor polynomial (in θ²).
_TERMS = 12


def _dot(a, b):
    return sum((a[k] * b[k] for k in range(3)), sp.S.Zero)


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _hat(w):
    return [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]


def _mv(m, a):
    return [sum((m[i][k] * a[k] for k in range(3)), sp.S.Zero) for i in range(3)]


def _mm(a, b):
    return [[sum((a[i][k] * b[k][j] for k in range(3)), sp.S.Zero) for j in range(3)]
            for i in range(3)]


def _t(m):
    return [[m[j][i] for j in range(3)] for i in range(3)]


def _lin(*terms):
    """Σ c·M over (c, M) pairs of 3×3 matrices (an int 1 stands for the identity)."""
    out = [[sp.S.Zero] * 3 for _ in range(3)]
    for c, m in terms:
        for i in range(3):
            for j in range(3):
                entry = (1 if i == j else 0) if m == 1 else m[i][j]
                out[i][j] += c * entry
    return out


def _outer(a, b):
    return [[a[i] * b[j] for j in range(3)] for i in range(3)]


def angle(omega: Sequence[sp.Expr]) -> sp.Expr:
    """θ_s = sqrt(ω·ω + TINY): |ω| regularised so that every ratio sin(θ/2)/θ, ... is
    finite (and exact) at ω = 0."""
    return sp.sqrt(_dot(omega, omega) + TINY)


def _step(value: sp.Expr) -> sp.Expr:
    """1 where ``value`` ≥ 0, else 0, branch-free: (1 + sign(sign(value) + ½)) / 2."""
    return (1 + sp.sign(sp.sign(value) + sp.Rational(1, 2))) / 2


def _blend(theta: sp.Expr, threshold: float, closed, series: Sequence[sp.Rational]
           ) -> sp.Expr:
    """closed(θ) for θ ≥ ``threshold``, else Σ series[k] θ^(2k) (Horner in θ²).

    Both are evaluated on every call, at arguments that keep them finite: the closed
    form at θ + 1 − step (≥ 1 where the polynomial is taken), the polynomial at
    θ²·(1 − step) (0 where the closed form is taken, so no overflow at large θ)."""
    step = _step(theta - threshold)
    t2 = theta**2 * (1 - step)
    poly = sp.S.Zero
    for c in reversed(series):
        poly = poly * t2 + c
    return step * closed(theta + 1 - step) + (1 - step) * poly


def _series_b() -> list[sp.Rational]:
    """(θ − sin θ)/θ³ = Σ (−1)^k θ^(2k) / (2k + 3)!."""
    return [sp.Rational((-1)**k, sp.factorial(2 * k + 3)) for k in range(_TERMS)]


def _series_da() -> list[sp.Rational]:
    """A'(θ)/θ for A = (1 − cos θ)/θ² = Σ (−1)^k θ^(2k)/(2k + 2)!."""
    return [sp.Rational((-1)**k * 2 * k, sp.factorial(2 * k + 2)) for k in range(1, _TERMS + 1)]


def _series_db() -> list[sp.Rational]:
    """B'(θ)/θ for B = (θ − sin θ)/θ³."""
    return [sp.Rational((-1)**k * 2 * k, sp.factorial(2 * k + 3)) for k in range(1, _TERMS + 1)]


def _series_d() -> list[sp.Rational]:
    """(1 − (θ/2) cot(θ/2))/θ² = −Σ_{k≥1} (−1)^k B_2k θ^(2k−2)/(2k)! (Bernoulli B_2k)."""
    return [-sp.Integer(-1)**k * sp.bernoulli(2 * k) / sp.factorial(2 * k)
            for k in range(1, _TERMS + 1)]


def coefficients(theta: sp.Expr) -> dict[str, sp.Expr]:
    """The scalar coefficients of exp6, log6 and their Jacobians at θ (a θ_s).

    =======  ====================================  ==========  ==============  =======
    name     value                                 θ → 0       form            where
    =======  ====================================  ==========  ==============  =======
    sinc     sin θ / θ = 2 sin x cos x / θ          1           closed          R
    a        (1 − cos θ)/θ² = 2 sin² x / θ²         1/2         closed          R, V, J
    b        (θ − sin θ)/θ³                        1/6         blend, θ₀ = 2   V, J
    da       a'(θ)/θ = 4 sin x (x cos x − sin x)/θ⁴ −1/12       blend, θ₀ = 2   J's Q
    db       b'(θ)/θ = (θ(1 − cos θ) − 3(θ − sin θ))/θ⁵  −1/60  blend, θ₀ = 2   J's Q
    d        (1 − x cot x)/θ²                      1/12        blend, θ₀ = 1   V⁻¹
    =======  ====================================  ==========  ==============  =======

    The closed forms of b, da, db and d cancel at small θ (relative error ~ε/θ², ε/θ²,
    ε/θ⁴, ε/θ²); below θ₀ their Taylor polynomials (12 terms in θ², truncation below
    1e-17 there) are taken instead. d's series converges for θ < 2π (its pole); d is
    only used by :func:`log6`, where θ ≤ π.
    """
    x = theta / 2
    s, c = sp.sin(x), sp.cos(x)

    def b(t):
        return (t - sp.sin(t)) / t**3

    def da(t):
        y = t / 2
        return 4 * sp.sin(y) * (y * sp.cos(y) - sp.sin(y)) / t**4

    def db(t):
        y = t / 2
        return (2 * t * sp.sin(y)**2 - 3 * t + 3 * sp.sin(t)) / t**5

    def d(t):
        y = t / 2
        return (1 - y * sp.cos(y) / sp.sin(y)) / t**2

    return {"sinc": 2 * s * c / theta, "a": 2 * s**2 / theta**2,
            "b": _blend(theta, 2, b, _series_b()), "da": _blend(theta, 2, da, _series_da()),
            "db": _blend(theta, 2, db, _series_db()), "d": _blend(theta, 1, d, _series_d())}


def exp3(omega: Sequence[sp.Expr], k: dict | None = None) -> list[list[sp.Expr]]:
    """R = exp(ω̂) = 1 + (sin θ/θ) ω̂ + ((1 − cos θ)/θ²) ω̂² (Rodrigues)."""
    k = coefficients(angle(omega)) if k is None else k
    w = _hat(omega)
    return _lin((1, 1), (k["sinc"], w), (k["a"], _mm(w, w)))


def exp6(v: Sequence[sp.Expr]) -> tuple[list[list[sp.Expr]], list[sp.Expr]]:
    """(R, t) = exp6([ρ; φ]) (Pinocchio's ``exp6`` of the motion [linear; angular]):
    R = exp3(φ), t = V(φ) ρ with V = 1 + a φ̂ + b φ̂²."""
    rho, phi = list(v[LINEAR]), list(v[ANGULAR])
    k = coefficients(angle(phi))
    c1 = _cross(phi, rho)
    c2 = _cross(phi, c1)
    t = [rho[i] + k["a"] * c1[i] + k["b"] * c2[i] for i in range(3)]
    return exp3(phi, k), t


def quaternion_product(a: Sequence[sp.Expr], b: Sequence[sp.Expr]) -> list[sp.Expr]:
    """a ⊗ b of quaternions (x, y, z, w) (Hamilton's, Eigen's and Pinocchio's product)."""
    ua, wa, ub, wb = list(a[:3]), a[3], list(b[:3]), b[3]
    u = _cross(ua, ub)
    return [wa * ub[i] + wb * ua[i] + u[i] for i in range(3)] + [wa * wb - _dot(ua, ub)]


def integrate(q: Sequence[sp.Expr], v: Sequence[sp.Expr]) -> list[sp.Expr]:
    """q ⊕ v of the free flyer (7 from 7 and 6): M₁ = M₀ exp6(v), Pinocchio's
    ``JointModelFreeFlyer`` / ``SpecialEuclideanOperationTpl<3>::integrate``.

    p₁ = p₀ + R₀ V(φ) ρ and quat₁ = (quat₀/|quat₀|) ⊗ [sin(θ/2) φ/θ; cos(θ/2)]. A non-unit
    quat₀ is taken as the orientation it names: R₀ = :func:`rotation` (normalised) and
    quat₀/|quat₀|, so the output quaternion is unit (to rounding) whatever |quat₀|.
    quat₁ is continuous in v: for θ > π it is the antipode of Pinocchio's, which takes
    the sign with quat₀·quat₁ ≥ 0 (the same rotation).
    """
    p0, quat0 = list(q[POSITION]), list(q[QUATERNION])
    phi = list(v[ANGULAR])
    theta = angle(phi)
    _, t = exp6(v)
    r0 = rotation(quat0)
    p1 = [p0[i] + _mv(r0, t)[i] for i in range(3)]
    inv = 1 / sp.sqrt(sum((e * e for e in quat0), sp.S.Zero))
    half = sp.sin(theta / 2) / theta
    delta = [half * e for e in phi] + [sp.cos(theta / 2)]
    return p1 + quaternion_product([e * inv for e in quat0], delta)


def difference(q0: Sequence[sp.Expr], q1: Sequence[sp.Expr]) -> list[sp.Expr]:
    """q₁ ⊖ q₀ = log6(M₀⁻¹ M₁) (6: [ρ; φ]), Pinocchio's ``difference`` of the free flyer.

    The relative rotation's quaternion r = conj(quat₀) ⊗ quat₁ = (u, w) is taken in the
    hemisphere w ≥ 0 (multiplied by σ = sign(sign(w) + ½), +1 at w = 0), so θ =
    2 atan2(|u|, |w|) ∈ [0, π] and φ = θ u σ/|u| (|u| regularised by TINY, exact at u = 0).
    atan2 and u/|u| do not depend on the quaternions' norms: non-unit inputs are taken
    as the rotations they name. Then ρ = V⁻¹(φ) R₀ᵀ (p₁ − p₀) with
    V⁻¹ = 1 − ½ φ̂ + d φ̂², d = (1 − (θ/2) cot(θ/2))/θ² (:func:`coefficients`).
    Near θ = π (w → 0) atan2 keeps full accuracy, and at θ = π either sign is a log.
    """
    p0, quat0 = list(q0[POSITION]), list(q0[QUATERNION])
    p1, quat1 = list(q1[POSITION]), list(q1[QUATERNION])
    rel = quaternion_product([-quat0[0], -quat0[1], -quat0[2], quat0[3]], quat1)
    sigma = sp.sign(sp.sign(rel[3]) + sp.Rational(1, 2))
    norm_u = sp.sqrt(_dot(rel[:3], rel[:3]) + TINY)
    theta = 2 * sp.atan2(norm_u, sigma * rel[3])
    phi = [theta * sigma / norm_u * e for e in rel[:3]]
    r0 = rotation(quat0)
    t = _mv(_t(r0), [p1[i] - p0[i] for i in range(3)])
    d = coefficients(theta)["d"]
    c1 = _cross(phi, t)
    c2 = _cross(phi, c1)
    rho = [t[i] - c1[i] / 2 + d * c2[i] for i in range(3)]
    return rho + phi


def normalize(q: Sequence[sp.Expr]) -> list[sp.Expr]:
    """[p; quat/|quat|]: Pinocchio's ``normalize`` of the free flyer."""
    quat = list(q[QUATERNION])
    inv = 1 / sp.sqrt(sum((e * e for e in quat), sp.S.Zero))
    return list(q[POSITION]) + [e * inv for e in quat]


def _blocks(a, b, c, d) -> list[list[sp.Expr]]:
    """The 6×6 [[a, b], [c, d]] of 3×3 blocks."""
    return [a[i] + b[i] for i in range(3)] + [c[i] + d[i] for i in range(3)]


def dintegrate_dq(v: Sequence[sp.Expr]) -> list[list[sp.Expr]]:
    """d(q ⊕ v)/dq on the tangent space (6×6, [v; ω] rows and columns): Ad(exp6(v))⁻¹ =
    [[Rᵀ, −Rᵀ t̂], [0, Rᵀ]] with (R, t) = :func:`exp6` (v), Pinocchio's ``dIntegrate``
    ARG0 of the free flyer. It does not depend on q."""
    r, t = exp6(v)
    rt = _t(r)
    zero = [[sp.S.Zero] * 3 for _ in range(3)]
    return _blocks(rt, _lin((-1, _mm(rt, _hat(t)))), zero, rt)


def dintegrate_dv(v: Sequence[sp.Expr]) -> list[list[sp.Expr]]:
    """d(q ⊕ v)/dv (6×6): the right Jacobian Jexp6(v) = [[J, Q], [0, J]] of SE(3),
    Pinocchio's ``dIntegrate`` ARG1 of the free flyer (``Jexp6``).

    J = 1 − a φ̂ + b φ̂² (SO(3)'s right Jacobian) and Q = Rᵀ ∂(V(φ)ρ)/∂φ, with
    ∂(Vρ)/∂φ = −a ρ̂ + da (φ × ρ) φᵀ + b ((φ·ρ) 1 + φ ρᵀ − 2 ρ φᵀ) + db (φ × (φ × ρ)) φᵀ
    (:func:`coefficients`): exp6(v + δ) = exp6(v) exp6(Jexp6 δ) to first order.
    """
    rho, phi = list(v[LINEAR]), list(v[ANGULAR])
    k = coefficients(angle(phi))
    w = _hat(phi)
    w2 = _mm(w, w)
    jr = _lin((1, 1), (-k["a"], w), (k["b"], w2))
    r = exp3(phi, k)
    c1 = _cross(phi, rho)
    c2 = _cross(phi, c1)
    dv = _lin((-k["a"], _hat(rho)), (k["da"], _outer(c1, phi)),
              (k["b"] * _dot(phi, rho), 1), (k["b"], _outer(phi, rho)),
              (-2 * k["b"], _outer(rho, phi)), (k["db"], _outer(c2, phi)))
    zero = [[sp.S.Zero] * 3 for _ in range(3)]
    return _blocks(jr, _mm(_t(r), dv), zero, jr)
