"""Base (identifiable) parameters: π_b = π₁ + K π₂ with τ = Y₁(q, q̇, q̈) π_b.

Gautier's method (Gautier 1990): the regressor Y (:mod:`codegen.regressor`) is stacked
over random states and its numerical rank b decided, then b columns Y₁ are chosen.

The rank. Householder QR with column pivoting (Businger-Golub) of the stack scaled as a
whole (not per column: a column that is tiny but not zero is mostly roundoff relative to
its own norm) counts the |R_kk| above tol = max(N, P) · ε · |R_00|, the ε-rank convention
of LAPACK's and MATLAB's rank: Householder QR is backward stable, the computed R is the
exact one of the stack plus E with ‖E‖ ≲ max(N, P) · ε · ‖Y‖, so an |R_kk| below tol
cannot be told from the rounding of the stack (its entries are computed to a few ulps of
the largest). The gap |R_bb| / |R_{b−1,b−1}| is reported: below 1e-10 for every shipped
robot (a test), below 1e-9 for every arm of example-robot-data (so101's 5.6e-10 the
largest). Directions that rounded description data create count when they are above tol:
an axis rotated by rpy 1.5708 rather than π/2 (xarm7, hextilt_flying_arm_5: tilted by
3.7e-6 rad) makes columns of ~1e-6 of the largest, real to first order (leaving them out
would miss τ by that much); their second-order effects fall below tol, as below
Pinocchio's rank of its stacked regressor (column-normalized, 1e-9 of the largest
singular value), which b equals on all those robots.

The columns. Y₁ is preferably chosen in π's order (a column is kept when its residual
after projection on those kept before it exceeds √(|R_{b−1,b−1}| |R_bb|): a link's
parameters that only act through an earlier link fold into that link's, the classic
regrouping direction). That ordered (unpivoted) choice is not rank-revealing: its
residuals can all exceed the threshold while the kept set is numerically singular, when a
column is tiny but not zero (xarm7's tilted axes: link4.my, 1e-6 of the largest, then two
more columns whose residuals against such a basis are inflated). It is therefore taken
only when it is consistent with the rank decision: exactly b columns, and the relations
Y₂ = Y₁K it gives hold on fresh states (to :data:`RELATION_TOL` of max |Y|, i.e. Y₁ is
well conditioned). Otherwise Y₁ is the pivots' b columns (in π's order), whose R₁₁ is
well conditioned by construction (its diagonal is at least |R_{b−1,b−1}|, far above tol,
and the dropped columns' residual below tol), and their relations must hold on the fresh
states as well (else an error, never seen: the pivots' relation error is below 5e-15 on
every arm of example-robot-data). So Y₂ = Y₁ K and Y π = Y₁ (π₁ + K π₂).

K is exact where it can be: Y is evaluated in exact arithmetic (rational states with
sin and cos from Pythagorean triples, the description's decimals as rationals, the
runtime parameters Y depends on kept as symbols, a tanh switch by an independent
rational), stacked and reduced to row echelon form over ℚ(p); when that exact rank and
its pivots agree with the numerical ones, K is the exact (rational, or rational in the
runtime geometry) matrix; else (frames of general axes, whose rotations are rounded)
K = Y₁⁺ Y₂ by least squares at the default parameter values (``exact`` False), as for
more than :data:`EXACT_UP_TO` standard parameters.

Every number of K has the same bits on every machine: the stack is evaluated and the
least squares solved by :mod:`codegen.portable`'s arithmetic (no BLAS or LAPACK, no
CPU-dependent SIMD transcendental functions); numpy's QR only takes the decisions
(rank, columns), which rounding does not move.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from codegen import portable
from codegen.printers import NumpyPrinter
from codegen.regressor import RegressorModel, derive_regressor
from codegen.robot import Robot
from codegen.symbols import sincos

SEED = 20151212
#: A column of the stack whose norm is below this share of the largest is zero.
ZERO_COLUMN = 1e-10
#: Largest relative error of the relations Y₂ = Y₁K on fresh states for π's column order.
RELATION_TOL = 1e-11
#: The exact K is sought up to this many standard parameters (columns of Y): its row
#: reduction over ℚ costs about rows × P × rank operations on Python rationals whose size
#: grows, minutes for talos_reduced's fixed-base tree (32 joints, P = 320); beyond it K is
#: the least-squares one (every shipped robot has P ≤ 160).
EXACT_UP_TO = 200


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a regressor.

    Attributes
    ----------
    names
        Standard parameter names (π's order).
    independent, dependent
        Indices of π₁ (Y's kept columns, in order) and of π₂.
    K
        b × (P − b) matrix, π_b = π₁ + K π₂ (SymPy numbers or expressions of the
        runtime parameters).
    exact
        Whether K is exact; else least squares at the default parameter values.
    tolerance, gap
        The rank tolerance on |R_kk| (the stack scaled by its largest column norm) and
        the gap |R_bb| / |R_{b−1,b−1}|.
    states
        Random states stacked.
    """

    names: tuple[str, ...]
    independent: tuple[int, ...]
    dependent: tuple[int, ...]
    K: sp.ImmutableMatrix
    exact: bool
    tolerance: float
    gap: float
    states: int

    @property
    def rank(self) -> int:
        return len(self.independent)

    def expressions(self, pi) -> list[sp.Expr]:
        """π_b = π₁ + K π₂ for the standard parameters ``pi`` (symbols or numbers); each
        entry one sum of its terms (added one by one, a sum is rebuilt per term)."""
        return [sp.Add(pi[k], *(self.K[r, c] * pi[d] for c, d in enumerate(self.dependent)))
                for r, k in enumerate(self.independent)]

    def describe(self) -> list[str]:
        """One line per base parameter: ``name + k·name2 + ...``."""
        names = sp.symbols(self.names, real=True) if self.names else ()
        return [str(e) for e in self.expressions(names)]


#: Pivot ties: the remaining columns whose norm is within this of the largest are equal
#: candidates, the first one chosen, so that rounding (term order, BLAS) does not decide
#: between columns of equal norm (panda_calibrated has such ties).
PIVOT_TIES = 1e-9


def pivoted_qr(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(|R_kk|, column permutation) of Householder QR with column pivoting (Businger-Golub;
    of columns tied within :data:`PIVOT_TIES`, the first)."""
    a = np.array(a, dtype=float)
    rows, cols = a.shape
    perm = np.arange(cols)
    diag = []
    for k in range(min(rows, cols)):
        norms = np.linalg.norm(a[k:, k:], axis=0)
        p = k + int(np.flatnonzero(norms >= norms.max() * (1.0 - PIVOT_TIES))[0])
        a[:, [k, p]] = a[:, [p, k]]
        perm[[k, p]] = perm[[p, k]]
        x = a[k:, k]
        alpha = -math.copysign(np.linalg.norm(x), x[0] if x[0] != 0 else 1.0)
        v = x.copy()
        v[0] -= alpha
        vn = np.linalg.norm(v)
        if vn > 0:
            v /= vn
            a[k:, k:] -= 2.0 * np.outer(v, v @ a[k:, k:])
        diag.append(abs(a[k, k]))
    return np.array(diag), perm


def _elementwise(f):
    """``f`` of :mod:`codegen.portable` on each entry of an array."""
    return lambda x: np.array([f(v) for v in np.ravel(x)]).reshape(np.shape(x))


#: The evaluator's functions that numpy would compute with CPU-dependent SIMD kernels.
PORTABLE = {name: _elementwise(getattr(portable, name)) for name in ("sin", "cos", "tanh")}


def evaluator(reg: RegressorModel):
    """``f(q, qd, qdd) -> Y`` at the default runtime parameters, for one state (arrays
    (n,) in, (n, P) out) or ``count`` at once ((count, n) in, (count, n, P) out), with
    the same bits on every machine:
    elementwise numpy arithmetic (integer powers as products), sin, cos and tanh by
    :mod:`codegen.portable`. Its code prints sums and products in their arguments'
    order (``order="none"``: SymPy's sorting of every sum's terms was most of the time,
    general12 1.5 → 0.7 s)."""
    printer = NumpyPrinter({"fully_qualified_modules": False, "inline": True,
                            "allow_unknown_functions": True, "order": "none"})
    f = sp.lambdify([reg.q, reg.qd, reg.qdd, reg.params], list(reg.Y),
                    modules=[PORTABLE, "numpy"],
                    cse=lambda e: (list(reg.definitions), e), printer=printer)
    p = [x.value for x in reg.robot.runtime_parameters]
    n, size = reg.Y.shape

    def stack(q, qd, qdd):
        single = np.ndim(q) == 1
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        count = len(q)
        entries = f(list(q.T), list(qd.T), list(qdd.T), p)
        flat = np.array([np.broadcast_to(np.asarray(e, dtype=float), (count,))
                         for e in entries])
        out = flat.T.reshape(count, n, size)
        return out[0] if single else out
    return stack


def numeric_stack(f, n: int, count: int, seed: int = SEED, nq: int | None = None
                  ) -> np.ndarray:
    """Y stacked over ``count`` random states (q ∈ [−π, π], q̇, q̈ ∈ [−3, 3]) of the
    :func:`evaluator` ``f`` of a robot of ``n`` velocities and ``nq`` (default ``n``)
    coordinates: (count·n, P), state by state. A floating base's quaternion is drawn as
    the other coordinates (Y normalises it)."""
    rng = np.random.default_rng(seed)
    nq = n if nq is None else nq
    states = [(rng.uniform(-np.pi, np.pi, nq), *rng.uniform(-3, 3, (2, n)))
              for _ in range(count)]
    q, qd, qdd = (np.array(group) for group in zip(*states, strict=True))
    return f(q, qd, qdd).reshape(count * n, -1)


def _greedy(stack: np.ndarray, threshold: float) -> list[int]:
    """Columns kept in order: residual after projection on the kept ones > threshold."""
    basis = np.zeros((stack.shape[0], 0))
    kept = []
    for k in range(stack.shape[1]):
        col = stack[:, k]
        for _ in range(2):   # Gram-Schmidt, twice (reorthogonalization)
            col = col - basis @ (basis.T @ col)
        norm = np.linalg.norm(col)
        if norm > threshold:
            kept.append(k)
            basis = np.column_stack([basis, col / norm])
    return kept


# ----------------------------------------------------------------------------- exact
class NotExact(ValueError):
    """Y has a term with no exact value at rational states (e.g. sin(q + θ₀) of a general
    joint's angle offset): the relations are then numeric."""


def _rational(x: sp.Expr) -> sp.Expr:
    """A Float as the decimal it was written as (0.333 → 333/1000)."""
    return sp.Rational(Fraction(repr(float(x))))


def _converter(domain):
    """SymPy rational → element of ``domain`` (ℚ, ℚ(p) or a prime field)."""
    if domain.is_FiniteField:
        return lambda r: domain(int(r.p)) / domain(int(r.q))
    return domain.from_sympy


def _exact_values(reg: RegressorModel, rng: random.Random, domain, gens: dict) -> list:
    """Y's entries (row-major) at one rational state, as elements of ``domain``."""
    field = _converter(domain)
    values: dict = dict(gens)
    rational: dict = {}
    for i in range(len(reg.q)):   # a floating base's 7 coordinates, then the joints'
        t = Fraction(rng.choice((-3, -2, -1, 1, 2, 3)), rng.choice((1, 2, 3)))
        s, c = sincos(i)
        rational[s] = sp.Rational(2 * t / (1 + t * t))
        rational[c] = sp.Rational((1 - t * t) / (1 + t * t))
        rational[reg.q[i]] = sp.Rational(rng.randint(-9, 9), rng.randint(1, 5))
        for group in (reg.qd, reg.qdd):     # small integers keep the exact numbers short
            if i < len(group):
                rational[group[i]] = sp.Integer(rng.randint(-3, 3))
    values.update({k: field(v) for k, v in rational.items()})
    cache: dict = {}

    def ev(e):
        if e in values:
            return values[e]
        if e in cache:
            return cache[e]
        if e.is_Rational:
            out = field(e)
        elif e.is_Float:
            out = field(_rational(e))
        elif e.is_Add:
            out = sum((ev(a) for a in e.args), domain.zero)
        elif e.is_Mul:
            out = domain.one
            for a in e.args:
                out = out * ev(a)
        elif e.is_Pow and e.exp.is_Integer:
            out = ev(e.base) ** int(e.exp)
        elif isinstance(e, sp.sign) and e.args[0] in rational:
            out = field(sp.sign(rational[e.args[0]]))
        elif isinstance(e, sp.tanh):      # an independent switch column: any value
            out = field(sp.Rational(rng.randint(-99, 99), 100))
        else:
            raise NotExact(f"no exact value for {e}")
        cache[e] = out
        return out

    for symbol, expr in reg.definitions:
        if symbol not in values:
            values[symbol] = ev(expr)
    return [ev(e) for e in reg.Y]


#: The prime of the modular screen (2⁶¹ − 1).
PRIME = 2**61 - 1


def exact_reduction(reg: RegressorModel, count: int, seed: int = SEED, modular: bool = False):
    """(pivots, reduced row echelon form) of Y stacked at ``count`` rational states,
    over ℚ(runtime geometry Y depends on), or (``modular``) over the prime field 𝔽_p with
    the runtime geometry at random values: the fast screen of the exact rank."""
    robot = reg.robot
    used = set().union(*(e.free_symbols for _, e in reg.definitions),
                       *(e.free_symbols for e in reg.Y)) & set(reg.params)
    geometry = set().union(*(sp.sympify(x).free_symbols for j in robot.joints
                             for x in (j.axis, j.point) if x is not None))
    # A parameter of gravity alone scales the gravity columns only: the null space of the
    # stack (so K) is the same at any nonzero value; the default's (or 1) is taken.
    defaults = {p.symbol: p.value for p in robot.runtime_parameters}
    fixed = {s: sp.Rational(Fraction(repr(float(defaults[s] or 1.0))))
             for s in used - geometry}
    symbolic = sorted(used & geometry, key=str)
    rng = random.Random(seed)
    if modular:
        domain = sp.GF(PRIME)
        fixed |= {s: sp.Rational(rng.randint(1, 10**6), rng.randint(1, 10**6))
                  for s in symbolic}
        symbolic = []
    else:
        domain = sp.QQ.frac_field(*symbolic) if symbolic else sp.QQ
    field = _converter(domain)
    gens = {s: domain.from_sympy(s) for s in symbolic} | {s: field(v) for s, v in fixed.items()}
    n, size = reg.Y.shape
    rows = []
    for _ in range(count):
        flat = _exact_values(reg, rng, domain, gens)
        rows.extend(flat[r * size:(r + 1) * size] for r in range(n))
    matrix = DomainMatrix(rows, (len(rows), size), domain)
    rref, pivots = matrix.rref()
    return tuple(pivots), rref


def _relation_error(stack: np.ndarray, check: np.ndarray, kept: list[int]) -> float:
    """max |Y₁K − Y₂| / max |Y| on fresh states ``check`` of K fitted on ``stack``."""
    dependent = [k for k in range(stack.shape[1]) if k not in kept]
    if not dependent:
        return 0.0
    k_num = np.linalg.lstsq(stack[:, kept], stack[:, dependent], rcond=None)[0]
    return float(np.abs(check[:, kept] @ k_num - check[:, dependent]).max()
                 / np.abs(check).max())


def base_parameters(robot: Robot, reg: RegressorModel | None = None,
                    exact: bool = True) -> BaseParameters:
    """The base parameters of ``robot`` (see the module docstring)."""
    reg = reg if reg is not None else derive_regressor(robot)
    n, size = reg.Y.shape
    count = max(8, math.ceil(2 * size / n))
    f = evaluator(reg)
    stack = numeric_stack(f, n, count, nq=len(reg.q))
    norms = np.linalg.norm(stack, axis=0)
    live = norms > ZERO_COLUMN * norms.max()     # structurally zero columns carry roundoff
    scaled = stack[:, live] / norms.max()        # one scale: a tiny column stays tiny
    diag, perm = pivoted_qr(scaled)
    tol = max(scaled.shape) * np.finfo(float).eps * diag[0]
    rank = int(np.sum(diag > tol))
    gap = float(diag[rank] / diag[rank - 1]) if rank < len(diag) else 0.0
    threshold = math.sqrt(diag[rank - 1] * max(diag[rank] if rank < len(diag) else tol, tol))
    columns = np.flatnonzero(live)
    kept = [int(columns[k]) for k in _greedy(scaled, threshold)]
    # Kept in π's order when that choice agrees with the rank and gives a well-conditioned
    # Y₁; else (a column that is tiny but not zero, e.g. an axis tilted by rounding or a
    # calibration) the pivots' columns (see the module docstring).
    check = numeric_stack(f, n, max(4, count // 3), SEED + 1, len(reg.q))
    if len(kept) != rank or _relation_error(stack, check, kept) > RELATION_TOL:
        kept = sorted(int(columns[k]) for k in perm[:rank])
        error = _relation_error(stack, check, kept)
        if error > RELATION_TOL:
            raise ValueError(f"{robot.name}: the base parameters' relations Y2 = Y1 K miss "
                             f"by {error:.1e} of max |Y| on fresh states (rank {rank}, "
                             f"tolerance {tol:.2e}, gap {gap:.1e})")
    dependent = [k for k in range(size) if k not in kept]
    matrix = None
    if exact and size <= EXACT_UP_TO:
        fewer = max(4, math.ceil(1.5 * size / n))      # enough rows for the rank b
        try:
            screen, _ = exact_reduction(reg, fewer, modular=True)
            pivots, rref = exact_reduction(reg, fewer) if list(screen) == kept else ((), None)
        except NotExact:
            pivots, rref = (), None
        if list(pivots) == kept:
            dense = rref.to_Matrix()
            matrix = sp.ImmutableMatrix(
                [[sp.factor(dense[r, d]) for d in dependent] for r in range(rank)])
    is_exact = matrix is not None
    if matrix is None:
        k_num = portable.least_squares(stack[:, kept], stack[:, dependent])
        k_num[np.abs(k_num) < 1e-12 * max(1.0, np.abs(k_num).max(initial=0))] = 0.0
        matrix = sp.ImmutableMatrix(rank, len(dependent),
                                    [sp.Float(x, 17) for x in k_num.ravel()])
    return BaseParameters(reg.names, tuple(kept), tuple(dependent), matrix, is_exact,
                          float(tol), gap, count)
