"""The symbolic dynamics of a robot: a read-only straight-line program.

Both derivations, :func:`codegen.kane.derive` (the paper's, the reference) and
:func:`codegen.recursive.derive` (the generated code's), return a
:class:`DynamicsModel` with the same input symbols and outputs.
"""

from __future__ import annotations

import time
import weakref
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import sympy as sp

from codegen.robot import Robot

Matrix = sp.ImmutableMatrix
Pose = tuple[Matrix, Matrix]

#: Output names of :class:`DynamicsModel`, in the order they are documented.
OUTPUTS = ("M", "C", "G", "h", "tau", "F")


class Stopwatch:
    """Seconds per named stage: ``lap(name)`` closes the stage that just ran."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}
        self._clock = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.seconds[stage] = now - self._clock
        self._clock = now


@dataclass(frozen=True)
class DynamicsModel:
    """The dynamics M q̈ + C q̇ + G + τ_f = τ of one robot as named SymPy expressions
    (read-only). The derivations give the rigid arm (τ_f = 0, no armature);
    :func:`codegen.joint_terms.with_joint_terms` adds the joints' friction and armature.

    Attributes
    ----------
    q, qd, qdd
        Joint positions, velocities, accelerations: symbols ``q1..qn``, ``qd1..``, ``qdd1..``.
    params
        The runtime parameters' symbols, in the order of the robot description.
    definitions
        ``(symbol, expression)`` pairs in dependency order; each expression uses
        inputs and earlier symbols only. The first are ``s_qi = sin(qi)``, ``c_qi = cos(qi)``.
    M, C, G, h, tau
        n×n, n×n, n×1, n×1, n×1 matrices in the inputs and the intermediate symbols:
        mass matrix (with the armature on its diagonal), Christoffel matrix, gravity,
        h = C q̇ + G + τ_f, τ = M q̈ + h.
    timings
        Seconds spent in each derivation stage.
    F
        n×1 joint friction τ_f(q̇), or None for none (then ``output("F")`` is zeros).
    """

    robot: Robot
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    qdd: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    M: Matrix
    C: Matrix
    G: Matrix
    h: Matrix
    tau: Matrix
    timings: MappingProxyType = field(compare=False)
    F: Matrix | None = None

    def __post_init__(self) -> None:
        _LIVE[id(self)] = self

    @property
    def inputs(self) -> dict[str, tuple[sp.Symbol, ...]]:
        """Input symbol groups by argument name: q, qd, qdd, p (documented order)."""
        return {"q": self.q, "qd": self.qd, "qdd": self.qdd, "p": self.params}

    def output(self, name: str) -> Matrix:
        if name not in OUTPUTS:
            raise KeyError(f"no output {name!r}; outputs are {', '.join(OUTPUTS)}")
        if name == "F" and self.F is None:
            return Matrix.zeros(len(self.qd), 1)
        return getattr(self, name)

    def expanded(self, expr: sp.Expr | Matrix) -> sp.Expr | Matrix:
        """``expr`` with every intermediate substituted: a function of the inputs only.

        The result can be large; meant for small robots and tests.
        """
        for symbol, definition in reversed(self.definitions):
            expr = expr.xreplace({symbol: definition})
        return expr

    def lambdify(self, outputs: Sequence[str], args: Sequence[str]) -> Callable:
        """A numpy function ``f(*args) -> tuple of arrays`` evaluating ``outputs``.

        ``args`` are input group names (``"q"``, ``"qd"``, ``"qdd"``, ``"p"``), each passed
        as a 1-D array. Evaluation runs the straight-line program as printed by
        :func:`sympy.lambdify`; it is the symbolic model's own reference evaluator.
        """
        definitions = list(self.definitions)
        exprs = [self.output(name) for name in outputs]
        groups = [list(self.inputs[a]) for a in args]
        return sp.lambdify(groups, exprs, modules="numpy", cse=lambda e: (definitions, e))


#: The models alive in this process (weakly held), for :func:`live_definitions`.
_LIVE: weakref.WeakValueDictionary = weakref.WeakValueDictionary()


def live_definitions() -> list[tuple[tuple[sp.Symbol, sp.Expr], ...]]:
    """The ``definitions`` of every live :class:`DynamicsModel`: the blocks that
    :func:`codegen.emit.program.build_program` recognises inside a definitions list."""
    return [model.definitions for model in list(_LIVE.values())]


def prune(
    definitions: Sequence[tuple[sp.Symbol, sp.Expr]], outputs: Iterable[sp.Expr]
) -> list[tuple[sp.Symbol, sp.Expr]]:
    """The definitions the outputs depend on, in their original order."""
    index = {symbol: k for k, (symbol, _) in enumerate(definitions)}
    needed: set[int] = set()
    stack = [s for e in outputs for s in e.free_symbols if s in index]
    while stack:
        k = index[stack.pop()]
        if k in needed:
            continue
        needed.add(k)
        stack.extend(s for s in definitions[k][1].free_symbols if s in index)
    return [definitions[k] for k in sorted(needed)]


def count_operations(expr: sp.Expr) -> int:
    """Operations as the C printer writes them.

    An n-ary sum or product costs n − 1; a negation or a division 1; an integer
    power xᵏ costs k − 1 multiplications (plus one division if k < 0); sqrt, sin,
    cos and other calls 1 each.
    """
    if expr.is_Atom:
        return 0
    own = 0
    if expr.is_Add or expr.is_Mul:
        own = len(expr.args) - 1
    elif expr.is_Pow:
        exponent = expr.exp
        if exponent.is_Integer:
            k = abs(int(exponent))
            own = max(k - 1, 0) + (1 if exponent < 0 else 0)
        else:
            own = 1
    elif isinstance(expr, sp.Function) or expr.is_Function:
        own = 1
    return own + sum(count_operations(arg) for arg in expr.args)


def split_dependent(definitions: Sequence[tuple[sp.Symbol, sp.Expr]], symbols
                    ) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[tuple[sp.Symbol, sp.Expr]]]:
    """The definitions independent of ``symbols`` and those depending on them, each in
    order (e.g. a model's before and after its q̈ symbols, to define q̈ in between)."""
    dependent = set(symbols)
    before, after = [], []
    for symbol, expr in definitions:
        if expr.free_symbols & dependent:
            dependent.add(symbol)
            after.append((symbol, expr))
        else:
            before.append((symbol, expr))
    return before, after


class Definitions:
    """Collects intermediate definitions ``_prefix0, _prefix1, ...``; identical
    expressions share one symbol, atoms and negated atoms get none.

    The leading underscore keeps intermediates apart from parameter names, which
    cannot start with one. With ``expand`` (default) each expression is expanded
    first, so exact zeros cancel.
    """

    def __init__(self, prefix: str = "x", expand: bool = True) -> None:
        self.prefix = prefix
        self.expand = expand
        self.definitions: list[tuple[sp.Symbol, sp.Expr]] = []
        self._known: dict[sp.Expr, sp.Symbol] = {}

    def let(self, expr: sp.Expr) -> sp.Expr:
        expr = sp.sympify(expr)
        if self.expand and not _expanded(expr):   # products and integer powers of sums
            expr = expr.expand(power_exp=False, log=False)
        if expr.is_Atom or (expr.is_Mul and len(expr.args) == 2 and expr.args[0] == -1
                            and expr.args[1].is_Atom):
            return expr
        key, negated = _signed_keys(expr)
        if key in self._known:
            return self._known[key]
        if negated in self._known:
            return -self._known[negated]
        symbol = sp.Symbol(f"_{self.prefix}{len(self.definitions)}", real=True)
        self.definitions.append((symbol, expr))
        self._known[key] = symbol
        return symbol

    def know(self, definitions) -> None:
        """Let :meth:`let` answer these ``(symbol, expression)`` definitions (expanded, as
        :meth:`let` makes them) with their symbols, so that building a quantity again the
        same way resolves to the symbol already defined (nothing new is defined)."""
        for symbol, expr in definitions:
            self._known.setdefault(_signed_keys(expr)[0], symbol)

    def vector(self, m: Matrix) -> Matrix:
        return Matrix(m.shape[0], m.shape[1], [self.let(e) for e in m])

    def pose(self, pose: Pose) -> Pose:
        return self.vector(pose[0]), self.vector(pose[1])


def _monomial(expr: sp.Expr) -> bool:
    """An atom, an atom's integer power, or a product of these."""
    if expr.is_Mul:
        return all(a.is_Atom or (a.is_Pow and a.base.is_Atom and a.exp.is_Integer)
                   for a in expr.args)
    return expr.is_Atom or (expr.is_Pow and expr.base.is_Atom and expr.exp.is_Integer)


def _expanded(expr: sp.Expr) -> bool:
    """Whether ``expr`` is a monomial or a sum of monomials, which ``expand`` returns as it
    is (97 % of solo12's definitions, a third of its generation's SymPy time)."""
    return all(_monomial(a) for a in expr.args) if expr.is_Add else _monomial(expr)


def _signed_keys(expr: sp.Expr) -> tuple:
    """Keys of ``expr`` and of ``-expr`` (equal keys, equal expressions), without building
    ``-expr``: a sum as the set of its (coefficient, term) pairs."""
    terms = expr.args if expr.is_Add else (expr,)
    pairs = [t.as_coeff_Mul() for t in terms]
    return frozenset(pairs), frozenset((-c, t) for c, t in pairs)
