"""Straight-line programs: what every backend prints.

A :class:`Program` is one generated function: named input groups, a list of
assignments in dependency order, and flat output expressions (row-major). It is
built from the definitions of a :class:`codegen.model.DynamicsModel` by pruning what
the outputs do not need, then one common-subexpression pass (SymEngine's, see
:data:`CSE_ENGINE`)
over the definitions and outputs together, so work shared between outputs is
done once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import sympy as sp

from codegen.emit import cse_engine
from codegen.ldlt import ancestors, sweep_steps
from codegen.manifest import Argument
from codegen.model import count_operations, live_definitions, prune

#: The CSE: ``"symengine"`` (:func:`codegen.emit.cse_engine.cse`, SymEngine's C++ search;
#: on every shipped robot no function has more operations than with SymPy's) or
#: ``"sympy"`` (:func:`sympy.cse`, about 2-10x slower; kept for comparisons).
CSE_ENGINE = "symengine"
#: Inputs of at most about this many operations (before the CSE) get both CSEs, the
#: better kept (SymPy's is fast on them; on larger ones SymEngine's has been better).
#: 2026-12-15, every shipped robot: SymPy's had fewer operations only on inputs of at
#: most 800 (e.g. ur5 95 vs 105, puma560 270 vs 271, general7 394 vs 395), never on larger
#: ones (its CSE of general7's inputs of 800-2000 cost 0.9 of its 1.4 CPU s).
BOTH_BELOW = 800

__all__ = ["Argument", "Program", "RowSolve", "Solve", "build_outputs", "build_program",
           "count_operations", "prune", "select_outputs"]


@dataclass(frozen=True)
class Solve:
    """Outputs solved after the straight line (an epilogue): X = scale · M⁻¹ B.

    B (n × m) is the ``targets``' own expressions side by side (each target n × mₜ,
    row-major), given with M's factors: ``lower`` (L's entries below the diagonal, row by
    row: L₁₀, L₂₀, L₂₁, …; n(n − 1)/2) and ``inv_d`` (D⁻¹, n), L unit lower triangular.
    Without ``parents`` (a chain) M = L D Lᵀ: L y = B, z = D⁻¹ y, Lᵀ x = z. With the
    parent array λ of a branching tree (:class:`codegen.ldlt.TreeFactors`) M = Lᵀ D L,
    L_ij ≠ 0 only for j an ancestor of i: Lᵀ y = B from the leaves, then L x = D⁻¹ y from
    the base, Σ depth multiply-adds a column and sweep instead of n(n − 1)/2.
    :meth:`steps` is that sweep as row operations; every backend honours it: numpy,
    CasADi, JAX and PyTorch by the same row operations, C by the vector kernels
    ``kg_ldlt_solve`` and ``kg_ltdl_solve`` of ``templates/runtime/kg_solve.h``, where one
    row of B is a few SIMD vectors and each step one broadcast multiply-add per vector.
    """

    targets: tuple[int, ...]
    lower: tuple[sp.Expr, ...]
    inv_d: tuple[sp.Expr, ...]
    scale: int = 1
    parents: tuple[int, ...] | None = None

    #: Outputs stacked under the targets (a :class:`RowSolve`'s); none here.
    below: tuple[int, ...] = ()

    @property
    def rows(self) -> int:
        """Rows of B (n)."""
        return len(self.inv_d)

    @property
    def split(self) -> int:
        """Rows of B that are the targets' (the rest are the outputs ``below``)."""
        return self.rows

    @property
    def exprs(self) -> tuple[sp.Expr, ...]:
        return (*self.lower, *self.inv_d)

    def with_exprs(self, exprs: Sequence[sp.Expr]) -> Solve:
        """This solve with :attr:`exprs` replaced, in order (after the CSE)."""
        k = len(self.lower)
        return replace(self, lower=tuple(exprs[:k]), inv_d=tuple(exprs[k:]))

    def ancestors(self, i: int) -> list[int]:
        """Row i's ancestors on the tree, nearest first (a chain: every k < i)."""
        if self.parents is None:
            return list(reversed(range(i)))
        return ancestors(self.parents, i)

    def steps(self) -> list[tuple[int, int | None, sp.Expr]]:
        """The sweeps as row operations in order (:func:`codegen.ldlt.sweep_steps`):
        (i, k, f) is rowᵢ −= f · rowₖ, (i, None, f) is rowᵢ *= f, on the rows of B, which
        end as M⁻¹ B (before the scale)."""
        return sweep_steps(self.lower, self.inv_d, self.parents)

    def operations(self, m: int) -> int:
        """Two sweeps of Σᵢ |ancestors(i)| multiply-adds and n scalings per column (a
        chain: n(n − 1)/2), and the final scaling unless ``scale`` is 1 (n =
        len(inv_d), m columns)."""
        n = len(self.inv_d)
        below = sum(len(self.ancestors(i)) for i in range(n))
        return m * (4 * below + n + n * (self.scale != 1))


@dataclass(frozen=True)
class RowSolve:
    """A general epilogue: X = scale · B after row operations (:meth:`steps`), for a
    solve whose right-hand sides are not all the same rows of one factorisation (a KKT
    system's: [M Jᵀ; J 0] by M's tree factors and the Schur complement's LDLᵀ).

    B has ``rows`` rows: its first ``split`` are the ``targets`` (side by side, each
    split × m), the others the outputs ``below`` them (one per target, each
    (rows − split) × m). ``program`` is the row program: (i, k, f) is rowᵢ −= f · rowₖ,
    (i, None, f) is rowᵢ *= f, f an index into ``factors``. Every backend runs it as
    :class:`Solve`'s steps; C by ``kg_rows_solve`` of ``templates/runtime/kg_solve.h``,
    which keeps a row in registers across the consecutive operations on it.
    """

    targets: tuple[int, ...]
    below: tuple[int, ...]
    rows: int
    split: int
    factors: tuple[sp.Expr, ...]
    program: tuple[tuple[int, int | None, int], ...]
    scale: int = 1

    @property
    def exprs(self) -> tuple[sp.Expr, ...]:
        return self.factors

    def with_exprs(self, exprs: Sequence[sp.Expr]) -> RowSolve:
        """This solve with :attr:`exprs` replaced, in order (after the CSE)."""
        return replace(self, factors=tuple(exprs))

    @classmethod
    def of_steps(cls, targets: tuple[int, ...], below: tuple[int, ...], rows: int,
                 split: int, steps: Sequence[tuple[int, int | None, sp.Expr]]) -> RowSolve:
        """The row program of ``steps`` ((i, k, expression) as :meth:`steps` gives them),
        each distinct factor once, the operations by a zero factor left out."""
        index: dict[sp.Expr, int] = {}
        program = tuple((i, k, index.setdefault(f, len(index))) for i, k, f in steps
                        if f != 0)
        return cls(targets, below, rows, split, tuple(index), program)

    def steps(self) -> list[tuple[int, int | None, sp.Expr]]:
        """The row operations with their factors' expressions (:meth:`Solve.steps`)."""
        return [(i, k, self.factors[f]) for i, k, f in self.program]

    def operations(self, m: int) -> int:
        """A multiply-add per subtraction and column, a product per scaling and column,
        and the final scaling unless ``scale`` is 1 (m columns)."""
        per_column = sum(1 if k is None else 2 for _, k, _ in self.program)
        return m * (per_column + self.rows * (self.scale != 1))


@dataclass(frozen=True)
class Program:
    """One generated function as straight-line code.

    Attributes
    ----------
    inputs
        (Argument, symbols) pairs (:class:`codegen.manifest.Argument`, the manifest's
        type); ``symbols[k]`` is element k of the flat input.
    assignments
        (symbol, expression) pairs in dependency order.
    output
        The output Argument and its flat, row-major expressions.
    more_outputs
        Further (Argument, expressions) outputs of a function with several
        (:func:`build_outputs`); empty for one.
    solves
        :class:`Solve` epilogues: their targets' expressions are the right-hand sides
        B, the outputs ``scale · M⁻¹ B`` (counted in :attr:`operations`).
    """

    name: str
    doc: str
    inputs: tuple[tuple[Argument, tuple[sp.Symbol, ...]], ...]
    assignments: tuple[tuple[sp.Symbol, sp.Expr], ...]
    output: tuple[Argument, tuple[sp.Expr, ...]]
    more_outputs: tuple[tuple[Argument, tuple[sp.Expr, ...]], ...] = ()
    solves: tuple[Solve | RowSolve, ...] = ()

    @property
    def outputs(self) -> tuple[tuple[Argument, tuple[sp.Expr, ...]], ...]:
        """Every (Argument, expressions) output, in order."""
        return (self.output, *self.more_outputs)

    @property
    def operations(self) -> int:
        """Arithmetic operations of the printed code (see :func:`count_operations`)."""
        exprs = [e for _, e in self.assignments] + [e for _, out in self.outputs for e in out]
        exprs += [e for s in self.solves for e in s.exprs]
        return (sum(count_operations(e) for e in exprs)
                + sum(s.operations(self.solve_columns(s)) for s in self.solves))

    def solve_blocks(self, solve: Solve | RowSolve) -> list[tuple[int, int | None, int]]:
        """``solve``'s B by column blocks, left to right: (target, the output below it or
        None, its columns)."""
        below = solve.below or (None,) * len(solve.targets)
        return [(t, b, self.outputs[t][0].size // solve.split)
                for t, b in zip(solve.targets, below, strict=True)]

    def solve_columns(self, solve: Solve | RowSolve) -> int:
        """Columns m of ``solve``'s B: its targets' columns together."""
        return sum(self.outputs[t][0].size for t in solve.targets) // solve.split


def build_program(
    name: str,
    doc: str,
    inputs: Sequence[tuple[Argument, Sequence[sp.Symbol]]],
    definitions: Sequence[tuple[sp.Symbol, sp.Expr]],
    output: Argument,
    expressions: Sequence[sp.Expr],
) -> Program:
    """Prune ``definitions`` to what ``expressions`` need, run CSE, order the result.

    A ``definitions`` *tuple* (a model's ``definitions``) is one shared block: its CSE
    runs once, over the whole block, and every program whose definitions contain a live
    model's ``definitions`` as one contiguous run (``list(model.definitions) + extra``,
    ``[*law, *model.definitions]``) reuses it, pruned to what it needs; the
    definitions before and after the block and the outputs get one CSE of their own,
    with the block's symbols as atoms. Without a block this is one CSE over the pruned
    definitions and the outputs. CSE replacements are emitted just before their first
    use, so the order is deterministic and every symbol is assigned before it is read.
    """
    expressions = [sp.sympify(e) for e in expressions]
    start, block = _SHARED.find(definitions)
    if block is None:
        kept = prune(definitions, expressions)
        assignments, outputs = _cse_in_order(kept, expressions, "_t")
    else:
        inside = {symbol for symbol, _ in block.definitions}
        kept = prune(definitions, expressions)
        preceding = {id(d) for d in definitions[:start]}
        before = [d for d in kept if id(d) in preceding]
        after = [d for d in kept if d[0] not in inside and id(d) not in preceding]
        extra, outputs = _cse_in_order(before + after, expressions, "_u")
        split = _first_after(extra, {s for s, _ in after}, inside)
        needs = [e for _, e in extra[split:]] + list(outputs)
        assignments = extra[:split] + prune(block.reduced, needs) + extra[split:]
    return Program(
        name=name,
        doc=doc,
        inputs=tuple((arg, tuple(symbols)) for arg, symbols in inputs),
        assignments=tuple(assignments),
        output=(output, tuple(outputs)),
    )


def select_outputs(program: Program, name: str, doc: str, output: Argument,
                   indices: Sequence[int]) -> Program:
    """``program`` restricted to its outputs ``indices`` (in that order), named ``name``:
    the assignments those outputs need, pruned, without a CSE of its own (a CSE over a
    subset of outputs finds nothing the whole set's did not: a temporary shared with a
    dropped output is then read once, at the same cost). Same inputs."""
    if program.solves:   # a target's expressions are B, not the output
        raise ValueError(f"{program.name}: outputs of a program with solves are not selected")
    expressions = tuple(program.output[1][k] for k in indices)
    return Program(name=name, doc=doc, inputs=program.inputs,
                   assignments=tuple(prune(program.assignments, expressions)),
                   output=(output, expressions))


def _first_after(extra, after: set, inside: set) -> int:
    """Index of the first of ``extra`` that must follow the block: an ``after``
    definition or a replacement that reads a block symbol."""
    for k, (symbol, expr) in enumerate(extra):
        if symbol in after or expr.free_symbols & inside:
            return k
    return len(extra)


def _cse(exprs: list, prefix: str) -> tuple[list, list]:
    """(replacements, reduced) of :data:`CSE_ENGINE`'s CSE. SymEngine's: for inputs of at
    most :data:`BOTH_BELOW` operations, SymPy's too, and the one with fewer operations
    (SymEngine's on a tie); on larger ones SymEngine's has had fewer on every shipped robot.
    """
    def symbols():
        return sp.numbered_symbols(prefix, real=True)

    if CSE_ENGINE == "sympy":
        return sp.cse(exprs, symbols=symbols(), order="canonical")
    found = cse_engine.cse(exprs, symbols())
    if not _at_most(exprs, BOTH_BELOW):
        return found
    other = sp.cse(exprs, symbols=symbols(), order="canonical")
    return other if _cost(other) < _cost(found) else found


def _at_most(exprs, limit: int) -> bool:
    """Whether ``exprs`` have at most about ``limit`` operations (each call or power 1, a
    sum or product of n terms n - 1); stops counting past ``limit``."""
    total, stack = 0, list(exprs)
    while stack:
        expr = stack.pop()
        if expr.is_Atom:
            continue
        total += max(len(expr.args) - 1, 1)
        if total > limit:
            return False
        stack.extend(expr.args)
    return True


def _cost(result: tuple[list, list]) -> int:
    replacements, reduced = result
    return (sum(count_operations(e) for _, e in replacements)
            + sum(count_operations(e) for e in reduced))


def _cse_in_order(kept, expressions, prefix: str):
    """One CSE over ``kept`` definitions and ``expressions``: (assignments, outputs)."""
    exprs = [e for _, e in kept] + list(expressions)
    replacements, reduced = _cse(exprs, prefix)
    pending = dict(replacements)
    assignments: list[tuple[sp.Symbol, sp.Expr]] = []
    emitted: set[sp.Symbol] = set()

    def emit_dependencies(expr: sp.Expr) -> None:
        for symbol in sorted(expr.free_symbols & pending.keys() - emitted, key=str):
            emit_dependencies(pending[symbol])
            if symbol not in emitted:
                emitted.add(symbol)
                assignments.append((symbol, pending[symbol]))

    for (symbol, _), expr in zip(kept, reduced[: len(kept)], strict=True):
        emit_dependencies(expr)
        assignments.append((symbol, expr))
    outputs = reduced[len(kept):]
    for expr in outputs:
        emit_dependencies(expr)
    return assignments, outputs


@dataclass(frozen=True)
class _Block:
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    reduced: tuple[tuple[sp.Symbol, sp.Expr], ...]


class _SharedBlocks:
    """Which run of a definitions sequence is a shared block, and its CSE'd form.

    A tuple is its own block; in a list, the longest run that is a live model's
    ``definitions`` (:func:`codegen.model.live_definitions`), compared by identity. The
    choice depends only on the arguments and the live models, and a block's CSE only on
    its pairs, so the cache (the last few blocks: bounded memory) changes time only,
    never the output.
    """

    SIZE = 4

    def __init__(self) -> None:
        self._blocks: list[_Block] = []

    def reduced(self, definitions: tuple) -> _Block:
        for block in self._blocks:
            if block.definitions is definitions:
                return block
        reduced, _ = _cse_in_order(list(definitions), [], "_t")
        block = _Block(definitions, tuple(reduced))
        self._blocks = [*self._blocks[-(self.SIZE - 1):], block]
        return block

    def find(self, definitions) -> tuple[int, _Block | None]:
        """(start, block) of the shared block in ``definitions``, or (0, None)."""
        if isinstance(definitions, tuple):
            return (0, self.reduced(definitions)) if definitions else (0, None)
        firsts: dict[int, list[tuple]] = {}
        for candidate in live_definitions():
            if candidate:
                firsts.setdefault(id(candidate[0]), []).append(candidate)
        best: tuple[int, tuple] | None = None
        for k, pair in enumerate(definitions):
            for candidate in firsts.get(id(pair), ()):
                n = len(candidate)
                if (len(definitions) - k >= n and (best is None or n > len(best[1]))
                        and all(a is b for a, b in zip(candidate, definitions[k:k + n],
                                                       strict=True))):
                    best = (k, candidate)
        if best is None:
            return 0, None
        return best[0], self.reduced(best[1])


_SHARED = _SharedBlocks()


def build_outputs(
    name: str,
    doc: str,
    inputs: Sequence[tuple[Argument, Sequence[sp.Symbol]]],
    definitions: Sequence[tuple[sp.Symbol, sp.Expr]],
    outputs: Sequence[tuple[Argument, Sequence[sp.Expr]]],
    cse: bool = True,
    solves: Sequence[Solve | RowSolve] = (),
) -> Program:
    """:func:`build_program` of several outputs: one prune and one CSE over all of them
    (work shared between outputs is done once), then split back into the outputs.

    ``cse=False`` prunes only: for definitions that are already free of repeated
    subexpressions (e.g. :class:`codegen.model.Definitions` output), where a CSE pass
    costs much time for little (the derivative programs: about 1 % fewer operations).
    ``solves``: :class:`Solve` epilogues (their targets' expressions are B); their
    factors share the prune and the CSE.
    """
    flat = [sp.sympify(e) for _, exprs in outputs for e in exprs]
    size = len(flat)
    flat += [sp.sympify(e) for s in solves for e in s.exprs]
    if cse:
        whole = build_program(name, doc, inputs, definitions,
                              Argument(outputs[0][0].name, (len(flat),)), flat)
    else:
        kept, flat = merge_repeated_trig(prune(definitions, flat), flat)
        whole = Program(name, doc, tuple((arg, tuple(symbols)) for arg, symbols in inputs),
                        tuple(kept), (outputs[0][0], tuple(flat)))
    factors = iter(whole.output[1][size:])
    solves = tuple(s.with_exprs([next(factors) for _ in s.exprs]) for s in solves)
    parts, start = [], 0
    for arg, exprs in outputs:
        if len(exprs) != arg.size:
            raise ValueError(f"{name}: {arg.name} has {len(exprs)} values, not {arg.size}")
        parts.append((arg, tuple(whole.output[1][start:start + arg.size])))
        start += arg.size
    for s in solves:
        n = s.rows
        if isinstance(s, Solve) and len(s.lower) != n * (n - 1) // 2:
            raise ValueError(f"{name}: a solve of {n} rows has {len(s.lower)} factors below "
                             "the diagonal")
        heights = [s.split] * len(s.targets) + [n - s.split] * len(s.below)
        if any(outputs[t][0].size % h for t, h in zip((*s.targets, *s.below), heights,
                                                      strict=True)):
            raise ValueError(f"{name}: a solve's target is not {s.split} (or below it "
                             f"{n - s.split}) rows")
    return Program(name=name, doc=doc, inputs=whole.inputs, assignments=whole.assignments,
                   output=parts[0], more_outputs=tuple(parts[1:]), solves=solves)


def merge_repeated_trig(definitions: Sequence[tuple[sp.Symbol, sp.Expr]],
                        outputs: Sequence[sp.Expr]
                        ) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """``definitions`` and ``outputs`` with a second ``sin(a)`` or ``cos(a)`` of the same
    argument dropped, its symbol replaced by the first's. Definitions merged from two
    derivations without a CSE can hold both; the C printer pairs one sine and one cosine
    per argument into a sincos call, by symbol."""
    first: dict[sp.Expr, sp.Symbol] = {}
    alias: dict[sp.Symbol, sp.Symbol] = {}
    for symbol, expr in definitions:
        if isinstance(expr, (sp.sin, sp.cos)):
            alias_of = first.setdefault(expr, symbol)
            if alias_of != symbol:
                alias[symbol] = alias_of
    if not alias:
        return list(definitions), list(outputs)
    return ([(symbol, expr.xreplace(alias)) for symbol, expr in definitions
             if symbol not in alias], [e.xreplace(alias) for e in outputs])
