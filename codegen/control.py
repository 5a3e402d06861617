"""Terminal sliding-mode control laws (Chen et al. 2015, section 3) as Programs.

Plant (eq. 30) ``M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + F(t)``; per joint, elementwise,
errors ``e1 = q_ref − q``, ``e2 = q̇_ref − q̇`` and scaled errors ``Ek = κ ek``
(κ = 1 for radians, 180/π when the gains are tuned for errors in degrees, as the
paper's section 4 values appear to be). ``sig(x)^a = sign(x)|x|^a``.

Sliding surfaces, with c, β diagonal and positive, p, q positive odd, q < p < 2q, r > 1::

    NTSM  (31)   s = E1 + c sig(E2)^{p/q}
    FNTSM (34)   s = E1 + β sig(E1)^r + c sig(E2)^{p/q}

Derivation. Since d/dx sig(x)^a = a|x|^{a−1}, ė1 = e2 and ė2 = q̈_ref − q̈::

    ṡ = κ (1 + rβ|E1|^{r−1}) e2 + (p/q) c |E2|^{p/q−1} κ (q̈_ref − q̈).

Take ``τ = M (q̈_ref + u) + C q̇ + G + K sw(s)``. With F = 0 the plant gives
``q̈_ref − q̈ = −u − M⁻¹ K sw(s)``, and the choice::

    u = (q/p) c⁻¹ (1 + rβ|E1|^{r−1}) e2 |E2|^{1−p/q}
      = (q/p) c⁻¹ κ⁻¹ (1 + rβ|E1|^{r−1}) sig(E2)^{2−p/q}

cancels the first term, leaving ``ṡ = −(p/q) c diag(|E2|^{p/q−1}) κ M⁻¹ K sw(s)``.
This is eq. (35) read with sig()/|·| powers. Every power of |E| is positive
(r − 1 > 0, p/q − 1 > 0, 2 − p/q > 0), so the law is finite everywhere, including
e1 = 0, e2 = 0 and sign changes; NTSM is the case β = 0.

Options (all runtime, in the ``gains`` input):

- ``sw(s)``: ``sgn(s)`` when φ ≤ 0, the boundary layer ``sat(s/φ)`` when φ > 0;
- mass-scaled switching: ``M K sw(s)`` instead of ``K sw(s)``, blended as
  ``(1 − m) K sw + m M K sw`` with m ∈ {0, 1}; then ``ṡ = −(p/q) c diag(|E2|^{p/q−1}) κ K sw(s)``;
- the error scale κ.

Generated functions ``ntsm_torque`` and ``fntsm_torque`` take
``q, qd, q_ref, qd_ref, qdd_ref`` (n each), ``gains`` (4n + 5, layout
``[c (n), beta (n), k (n), phi (n), p, q, r, mass_scaled, error_scale]``, see
:meth:`Gains.vector`) and ``p`` (runtime parameters, if any), and return ``tau`` (n).
Each is one CSE over the model's definitions, so M, C q̇ + G and the law share work.

Baselines (:func:`baseline_law`, gains :class:`codegen.gains.PDGains`, input ``gains`` of
2n: ``[kp (n), kd (n)]``), with e1, e2 as above (no κ):

- ``computed_torque``: τ = M (q̈_ref + K_d e2 + K_p e1) + C q̇ + G (+ τ_f, armature in M),
  the model's inverse dynamics at q̈ = a; with the exact model ë1 + K_d ė1 + K_p e1 = 0;
- ``pd_gravity``: τ = K_p e1 + K_d e2 + G(q), no friction compensation; a constant
  setpoint is asymptotically stable for K_p, K_d > 0 (Takegaki & Arimoto 1981).

Printing. Only +, ×, ÷, ``Abs``, ``sign`` and powers are used, so the C (``fabs``,
``pow``, a branch-free sign), numpy and CasADi backends all print them; max/min are
written with ``Abs``: ``sat(z) = z / max(1, |z|)``, ``max(1, a) = (1 + a + |1 − a|)/2``,
and the sgn/sat choice is the factor ``w = (sign φ + sign² φ)/2`` ∈ {0, 1}:
``sw = w sat(s/(w φ + 1 − w)) + (1 − w) sgn(s)``, exact in floating point.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.gains import BASELINES, PROGRAMS
from codegen.model import Definitions
from codegen.symbols import vector

# ---------------------------------------------------------------------------
# Symbolic law
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class GainSymbols:
    """The symbols of the ``gains`` input, in layout order (see :attr:`flat`)."""

    c: tuple[sp.Symbol, ...]
    beta: tuple[sp.Symbol, ...]
    k: tuple[sp.Symbol, ...]
    phi: tuple[sp.Symbol, ...]
    p: sp.Symbol
    q: sp.Symbol
    r: sp.Symbol
    mass_scaled: sp.Symbol
    error_scale: sp.Symbol

    @classmethod
    def make(cls, dof: int) -> GainSymbols:
        scalar = {name: sp.Symbol(f"gain_{name}", real=True)
                  for name in ("p", "q", "r", "mass_scaled", "error_scale")}
        return cls(*(vector(f"gain_{name}", dof) for name in ("c", "beta", "k", "phi")),
                   **scalar)

    @property
    def flat(self) -> tuple[sp.Symbol, ...]:
        return (*self.c, *self.beta, *self.k, *self.phi, self.p, self.q, self.r,
                self.mass_scaled, self.error_scale)


@dataclass(frozen=True)
class ControlLaw:
    """A control law as straight-line code: ``τ = M a + h + d``.

    Attributes
    ----------
    definitions
        ``(symbol, expression)`` pairs in dependency order (not expanded).
    surface, switching
        s and sw(s) per joint.
    acceleration
        The commanded acceleration ``a = q̈_ref + u + m K sw(s)`` per joint.
    direct
        The torque added outside the mass matrix, ``d = (1 − m) K sw(s)``.
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    surface: tuple[sp.Expr, ...]
    switching: tuple[sp.Expr, ...]
    acceleration: tuple[sp.Expr, ...]
    direct: tuple[sp.Expr, ...]

    def torque(self, mass: sp.Matrix, h: Sequence[sp.Expr]) -> tuple[sp.Expr, ...]:
        """τ = M a + h + d for a symbolic mass matrix and h = C q̇ + G."""
        n = len(self.acceleration)
        return tuple(
            sum((mass[i, j] * self.acceleration[j] for j in range(n)), sp.S.Zero) + h[i]
            + self.direct[i] for i in range(n))

    def expanded(self, expr: sp.Expr) -> sp.Expr:
        """``expr`` with every definition substituted."""
        for symbol, definition in reversed(self.definitions):
            expr = expr.xreplace({symbol: definition})
        return expr


def saturation(z: sp.Expr) -> sp.Expr:
    """sat(z) = z / max(1, |z|) = clip(z, −1, 1), written with Abs only."""
    a = sp.Abs(z)
    return 2 * z / (1 + a + sp.Abs(1 - a))


def sliding_axis(let, big1: sp.Expr, big2: sp.Expr, c: sp.Expr, beta: sp.Expr | None,
                 r: sp.Expr, phi: sp.Expr, surface_exp: sp.Expr, fast_exp: sp.Expr | None,
                 inv_ratio: sp.Expr, kappa: sp.Expr = sp.S.One
                 ) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """One axis of the (F)NTSM law of the module docstring, its definitions bound by
    ``let``: (s, sw(s), u) for the scaled errors E1 = ``big1``, E2 = ``big2`` (κ = ``kappa``),
    with the fast term β sig(E1)^r when ``beta`` is given (NTSM when None). Shared by the
    joint-space laws and :mod:`codegen.task_control`."""
    abs2 = let(sp.Abs(big2))
    surface_pow = let(abs2 ** surface_exp)                          # |E2|^{p/q−1}
    s_i = big1 + c * big2 * surface_pow                             # c sig(E2)^{p/q}
    gain_1 = sp.S.One
    if beta is not None:
        fast_pow = let(sp.Abs(big1) ** fast_exp)                    # |E1|^{r−1}
        s_i += beta * big1 * fast_pow                               # β sig(E1)^r
        gain_1 = 1 + r * beta * fast_pow
    s_i = let(s_i)
    sgn = let(sp.sign(s_i))
    sign_phi = sp.sign(phi)
    # Blends with exact 0/1 weights, so sat and sgn come out unrounded.
    use_sat = let((sign_phi + sign_phi**2) / 2)                     # 1 if φ > 0 else 0
    use_sgn = let(1 - use_sat)
    width = let(use_sat * phi + use_sgn)                            # φ, or 1 when unused
    sw = let(use_sat * saturation(s_i / width) + use_sgn * sgn)
    # |E2|^{2−p/q} = |E2| / |E2|^{p/q−1}: one pow per axis, not two; at E2 = 0 the
    # denominator is 1 and the power 0, as 2 − p/q > 0 makes it
    law_pow = abs2 / (surface_pow + 1 - sp.sign(abs2))
    u = inv_ratio / (c * kappa) * gain_1 * sp.sign(big2) * law_pow
    return s_i, sw, u


def control_law(
    law: str,
    q: Sequence[sp.Symbol],
    qd: Sequence[sp.Symbol],
    q_ref: Sequence[sp.Symbol],
    qd_ref: Sequence[sp.Symbol],
    qdd_ref: Sequence[sp.Symbol],
    gains: GainSymbols,
    prefix: str = "ctl",
) -> ControlLaw:
    """The NTSM (``law="ntsm"``) or FNTSM (``"fntsm"``) law, see the module docstring.

    ``τ = M (q̈_ref + u + m K sw) + C q̇ + G + (1 − m) K sw``: the result holds the
    commanded acceleration and the direct term, :meth:`ControlLaw.torque` applies any
    M and h. The gains are the symbols ``gains``.
    """
    if law not in PROGRAMS:
        raise ValueError(f"law must be one of {', '.join(PROGRAMS)}, got {law!r}")
    fast = law == "fntsm"
    n = len(q)
    g = gains
    prog = Definitions(prefix, expand=False)
    let = prog.let
    kappa, m = g.error_scale, g.mass_scaled
    ratio = let(g.p / g.q)                      # p/q
    inv_ratio = let(g.q / g.p)                  # q/p
    surface_exp = let(ratio - 1)                # p/q − 1 > 0
    fast_exp = let(g.r - 1) if fast else None   # r − 1 > 0
    surface, switching, accel, ksw = [], [], [], []
    for i in range(n):
        e1 = let(q_ref[i] - q[i])
        e2 = let(qd_ref[i] - qd[i])
        big1 = let(kappa * e1)
        big2 = let(kappa * e2)
        s_i, sw, u = sliding_axis(let, big1, big2, g.c[i], g.beta[i] if fast else None, g.r,
                                  g.phi[i], surface_exp, fast_exp, inv_ratio, kappa)
        ksw_i = let(g.k[i] * sw)
        accel.append(let(qdd_ref[i] + u + m * ksw_i))
        surface.append(s_i)
        switching.append(sw)
        ksw.append(ksw_i)
    return ControlLaw(tuple(prog.definitions), tuple(surface), tuple(switching), tuple(accel),
                      tuple((1 - m) * ksw_i for ksw_i in ksw))


@dataclass(frozen=True)
class PDSymbols:
    """The symbols of a baseline's ``gains`` input, ``[kp (n), kd (n)]``."""

    kp: tuple[sp.Symbol, ...]
    kd: tuple[sp.Symbol, ...]

    @classmethod
    def make(cls, dof: int) -> PDSymbols:
        return cls(vector("gain_kp", dof), vector("gain_kd", dof))

    @property
    def flat(self) -> tuple[sp.Symbol, ...]:
        return (*self.kp, *self.kd)


@dataclass(frozen=True)
class BaselineLaw:
    """A baseline as straight-line code.

    Attributes
    ----------
    definitions
        ``(symbol, expression)`` pairs in dependency order: the errors e1, e2.
    feedback
        K_p e1 + K_d e2 per joint.
    acceleration
        ``computed_torque``'s commanded acceleration q̈_ref + K_d e2 + K_p e1 (None for
        ``pd_gravity``, which uses no M).
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    feedback: tuple[sp.Expr, ...]
    acceleration: tuple[sp.Expr, ...] | None


def baseline_law(law: str, q: Sequence[sp.Symbol], qd: Sequence[sp.Symbol],
                 q_ref: Sequence[sp.Symbol], qd_ref: Sequence[sp.Symbol],
                 qdd_ref: Sequence[sp.Symbol], gains: PDSymbols,
                 prefix: str = "bl") -> BaselineLaw:
    """``computed_torque`` or ``pd_gravity`` (see the module docstring): the feedback
    K_p e1 + K_d e2 and, for computed torque, the acceleration the model's inverse
    dynamics turns into τ; PD + G adds G(q) to the feedback."""
    if law not in BASELINES:
        raise ValueError(f"law must be one of {', '.join(BASELINES)}, got {law!r}")
    prog = Definitions(prefix, expand=False)
    feedback = []
    for i in range(len(q)):
        e1 = prog.let(q_ref[i] - q[i])
        e2 = prog.let(qd_ref[i] - qd[i])
        feedback.append(prog.let(gains.kp[i] * e1 + gains.kd[i] * e2))
    accel = (tuple(prog.let(qdd_ref[i] + feedback[i]) for i in range(len(q)))
             if law == "computed_torque" else None)
    return BaselineLaw(tuple(prog.definitions), tuple(feedback), accel)
