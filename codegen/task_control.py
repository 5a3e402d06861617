"""Task-space FNTSM on the tool position, as straight-line SymPy (no Programs).

Plant ``M(q) q̈ + C(q, q̇) q̇ + G(q) (+ τ_f(q̇)) = τ`` of a fixed-base serial arm with
n ≥ 3 joints; task x = p(q) ∈ ℝ³, the tool origin in the world (base) frame, with
``ẋ = J q̇`` and ``ẍ = J q̈ + J̇q̇``, where J (3 × n) is the linear rows of the tool frame's
``local_world_aligned`` Jacobian and J̇q̇ the linear rows of ``jacobian_dot_qd`` (the
origin's classical acceleration at q̈ = 0, :mod:`codegen.kinematics`). Per world axis,
elementwise: ``e1 = x_ref − x``, ``e2 = ẋ_ref − J q̇`` [m, m/s]; ``sig(x)^a = sign(x)|x|^a``;
c, β, K > 0, p, q positive odd with q < p < 2q, r > 1, as in :mod:`codegen.control`::

    s = e1 + β sig(e1)^r + c sig(e2)^{p/q}                      (FNTSM surface, per axis)

Derivation. With ė1 = e2 and ė2 = ẍ_ref − ẍ::

    ṡ = (1 + rβ|e1|^{r−1}) e2 + (p/q) c |e2|^{p/q−1} (ẍ_ref − ẍ).

Command the task acceleration ``a = ẍ_ref + u + K sw(s)`` with, as in the joint law,

    u = (q/p) c⁻¹ (1 + rβ|e1|^{r−1}) sig(e2)^{2−p/q};

if the arm realises ẍ = a, then ``ṡ = −(p/q) c |e2|^{p/q−1} K sw(s)``: s ṡ ≤ 0 per axis,
V = ½ sᵀs decreases wherever e2 ≠ 0, and e2 = 0 with s ≠ 0 is not invariant (there
ė2 = −K sw(s) ≠ 0), so s reaches 0 in finite time; on s = 0,
e1 + β sig(e1)^r = −c sig(e2)^{p/q} brings e1 to 0 in finite time (fast non-singular
terminal sliding mode). The switching is in the task acceleration, so K [m/s²] does not
depend on the arm's inertia (the joint law's "mass-scaled" variant).

Joint accelerations. ẍ = a asks for ``J q̈ = a − J̇q̇``. With the damped pseudo-inverse
``J⁺ = Jᵀ (J Jᵀ + λ² I₃)⁻¹`` (damped least squares) and null-space damping,

    q̈_cmd = J⁺ (a − J̇q̇) − (I − J⁺J) k_n q̇ = Jᵀ y − k_n q̇,
    y = (J Jᵀ + λ² I₃)⁻¹ (a − J̇q̇ + k_n J q̇),

using (I − J⁺J) q̇ = q̇ − J⁺ ẋ: one 3 × 3 solve (:func:`codegen.ldlt.ldlt_factors` of
the symmetric J Jᵀ + λ² I₃, positive definite when λ > 0 or J has rank 3), no n × n
matrix. Then ``τ = M q̈_cmd + C q̇ + G (+ τ_f)``, the model's inverse dynamics at
q̈ = q̈_cmd (one CSE with the kinematics and the law).

What λ costs and buys. J J⁺ = I − λ² W with W = (J Jᵀ + λ² I)⁻¹, and J (I − J⁺J) =
λ² W J, so the exact model gives ``ẍ = a − δ``, ``δ = λ² W (a − J̇q̇ + k_n ẋ)``, with
‖λ² W‖ = λ² / (σ_min² + λ²) (σ_min J's smallest singular value). Then
``ṡ = (p/q) c |e2|^{p/q−1} (−K sw(s) + δ)``: the sliding argument above holds while
Kᵢ > |δᵢ|, i.e. away from singularities (σ_min ≫ λ) with a small λ; at a singularity
tracking along the lost direction degrades, while ‖J⁺‖ = max σ/(σ² + λ²) ≤ 1/(2λ) keeps
q̈_cmd, and so τ, bounded: ``‖q̈_cmd‖ ≤ ‖a − J̇q̇ + k_n ẋ‖/(2λ) + k_n ‖q̇‖``. With λ = 0,
J⁺ is the exact right pseudo-inverse, J J⁺ = I, and τ is unbounded at a singularity.
For n > 3, I − J⁺J projects onto J's null space (exactly so at λ = 0), and −k_n q̇ there
damps the self-motion the task leaves free; for n = 3 it vanishes at λ = 0.

Gains (one runtime input, :data:`codegen.task_gains.TASK_GAINS_LAYOUT`, numeric
:class:`codegen.task_gains.TaskGains`): ``[c (3), beta (3), k (3), phi (3), p, q, r,
damping λ, null_damping k_n]``; sw(s) = sgn(s) for φ ≤ 0, sat(s/φ) for φ > 0.

Printing. As :mod:`codegen.control`: only +, ×, ÷, ``Abs``, ``sign`` and powers, so the C,
numpy and CasADi backends print it; every power of |e| is positive (r − 1, p/q − 1,
2 − p/q > 0), so the law is finite at e = 0 and across sign changes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.control import sliding_axis
from codegen.ldlt import ldlt_factors, ldlt_solve
from codegen.model import Definitions
from codegen.symbols import vector
from codegen.task_gains import TASK_ROWS


@dataclass(frozen=True)
class TaskGainSymbols:
    """The symbols of the ``gains`` input, in layout order (see :attr:`flat`)."""

    c: tuple[sp.Symbol, ...]
    beta: tuple[sp.Symbol, ...]
    k: tuple[sp.Symbol, ...]
    phi: tuple[sp.Symbol, ...]
    p: sp.Symbol
    q: sp.Symbol
    r: sp.Symbol
    damping: sp.Symbol
    null_damping: sp.Symbol

    @classmethod
    def make(cls) -> TaskGainSymbols:
        scalar = {name: sp.Symbol(f"tgain_{name}", real=True)
                  for name in ("p", "q", "r", "damping", "null_damping")}
        return cls(*(vector(f"tgain_{name}", TASK_ROWS) for name in ("c", "beta", "k", "phi")),
                   **scalar)

    @property
    def flat(self) -> tuple[sp.Symbol, ...]:
        return (*self.c, *self.beta, *self.k, *self.phi, self.p, self.q, self.r,
                self.damping, self.null_damping)


@dataclass(frozen=True)
class TaskLaw:
    """The task-space law as straight-line code over the kinematics' definitions.

    Attributes
    ----------
    definitions
        ``(symbol, expression)`` pairs in dependency order (after the kinematics').
    surface, switching
        s and sw(s) per world axis.
    task_acceleration
        a = ẍ_ref + u + K sw(s) per axis.
    acceleration
        q̈_cmd = Jᵀ y − k_n q̇ per joint (the model's inverse dynamics turns it into τ).
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    surface: tuple[sp.Expr, ...]
    switching: tuple[sp.Expr, ...]
    task_acceleration: tuple[sp.Expr, ...]
    acceleration: tuple[sp.Expr, ...]


def task_law(
    position: Sequence[sp.Expr],
    jacobian: Sequence[Sequence[sp.Expr]],
    bias: Sequence[sp.Expr],
    qd: Sequence[sp.Symbol],
    x_ref: Sequence[sp.Symbol],
    xd_ref: Sequence[sp.Symbol],
    xdd_ref: Sequence[sp.Symbol],
    gains: TaskGainSymbols,
    prefix: str = "tc",
) -> TaskLaw:
    """The task-space FNTSM law of the module docstring.

    Parameters
    ----------
    position
        x, the tool origin in the world frame (3).
    jacobian
        J, 3 rows of n: ẋ = J q̇ (the linear rows of ``jacobian_local_world_aligned``).
    bias
        J̇q̇ (3): the origin's classical acceleration at q̈ = 0.
    qd
        The joint velocities (n).
    x_ref, xd_ref, xdd_ref
        The reference position, velocity and acceleration (3 each).
    gains
        The symbols of the ``gains`` input.
    """
    n = len(qd)
    if len(position) != TASK_ROWS or len(jacobian) != TASK_ROWS or len(bias) != TASK_ROWS:
        raise ValueError(f"task_law: position, jacobian and bias need {TASK_ROWS} rows")
    if n < TASK_ROWS or any(len(row) != n for row in jacobian):
        raise ValueError(f"task_law: the Jacobian needs {n} >= {TASK_ROWS} columns per row")
    g = gains
    prog = Definitions(prefix, expand=False)
    let = prog.let
    ratio = let(g.p / g.q)                      # p/q
    inv_ratio = let(g.q / g.p)                  # q/p
    surface_exp = let(ratio - 1)                # p/q − 1 > 0
    fast_exp = let(g.r - 1)                     # r − 1 > 0
    kn = g.null_damping
    surface, switching, accel, rhs = [], [], [], []
    for i in range(TASK_ROWS):
        xd_i = let(sum((jacobian[i][j] * qd[j] for j in range(n)), sp.S.Zero))
        e1 = let(x_ref[i] - position[i])
        e2 = let(xd_ref[i] - xd_i)
        s_i, sw, u = sliding_axis(let, e1, e2, g.c[i], g.beta[i], g.r, g.phi[i], surface_exp,
                                  fast_exp, inv_ratio)
        a_i = let(xdd_ref[i] + u + g.k[i] * sw)
        rhs.append(let(a_i - bias[i] + kn * xd_i))
        surface.append(s_i)
        switching.append(sw)
        accel.append(a_i)
    damp2 = let(g.damping ** 2)
    gram = sp.Matrix(TASK_ROWS, TASK_ROWS, lambda a, b: let(
        sum((jacobian[a][j] * jacobian[b][j] for j in range(n)), sp.S.Zero)
        + (damp2 if a == b else 0)))
    y = ldlt_solve(ldlt_factors(gram, prog), rhs, prog)
    qdd = tuple(let(sum((jacobian[i][j] * y[i] for i in range(TASK_ROWS)), sp.S.Zero)
                    - kn * qd[j]) for j in range(n))
    return TaskLaw(tuple(prog.definitions), tuple(surface), tuple(switching), tuple(accel), qdd)
