"""The JAX backend's levelled form of a program, for calls on a few states.

On one state XLA's CPU runtime spends about 0.1 µs on every kernel it launches, and the
straight line of scalar statements compiles to hundreds of small kernels: solo12's
mass matrix (762 operations) took 93-122 µs a call, 80 times its C. The levelled form
evaluates the same operations as vectors instead. Every operation of the printed
program (a binary ``+ - * /``, a negation, a call such as ``jax.numpy.sin``, a power
whose exponent is a node or a number) is a node; a node's *level* is one more than its
operands' highest (inputs and constants: level 0); the nodes of one level and one
operation are one vector operation on gathered operands. The values live in one array
``V`` (inputs, constants, then level by level), so a level is a few gathers
``V[..., idx]``, one elementwise operation each, and its results written into ``V`` in
place: solo12's mass matrix has 21 levels.

The operations and their order are those of the printed straight line (the text of
:func:`codegen.emit.backends.jax.printer.jax_function`, parsed), so the results are
those of the straight line to the last bit wherever XLA rounds both alike. Identical
nodes (the same operation on the same operands) are evaluated once. A solve epilogue
(:class:`~codegen.emit.program.Solve`) becomes the scalar nodes of its row sweeps.

On many states the gathers cost more than the kernels they save (the straight line was
the faster from about 8 states up on solo12), and the module takes this form only for
few states (:data:`FEW` in the generated module), and only where it pays
(:func:`pays`): XLA fuses a straight line of scalars into about one kernel per output
entry, the levelled form costs one or two per vector operation. On one state (AMD EPYC,
AVX2, 2026-12-24) solo12's mass matrix (324 entries, 55 vector operations) took 33 µs
levelled against 57-72 µs straight; panda's (49 entries, 96 operations) 47 µs against
13 µs, and every h and q̈ was 1.1 to 8 times slower levelled.
"""

from __future__ import annotations

import ast
from collections.abc import Callable
from dataclasses import dataclass

from codegen.emit.program import Program

__all__ = ["OUTPUTS_PER_OPERATION", "Levels", "levels", "pays"]

#: The output entries per vector operation above which the levelled form is emitted.
OUTPUTS_PER_OPERATION = 2

_BINARY = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


@dataclass(frozen=True)
class Levels:
    """A program's levelled form.

    Attributes
    ----------
    inputs, widths
        The names and sizes of the program's inputs: ``V`` starts with their entries
        side by side.
    constants
        The numbers that follow them in ``V``.
    steps
        Per level, its vector operations ``(operation, operands)``: ``operation`` the
        text of a ``lambda`` over the operands (``"lambda a, b: a * b"``), ``operands``
        one tuple of positions in ``V`` per argument. A level's results follow ``V``'s
        values in this order.
    outputs, shapes
        Per output, the positions in ``V`` of its entries (row-major) and its shape.
    """

    inputs: tuple[str, ...]
    widths: tuple[int, ...]
    constants: tuple[float, ...]
    steps: tuple[tuple[tuple[str, tuple[tuple[int, ...], ...]], ...], ...]
    outputs: tuple[tuple[int, ...], ...]
    shapes: tuple[tuple[int, ...], ...]

    @property
    def operations(self) -> int:
        """The scalar operations it evaluates."""
        return sum(len(operands[0]) for step in self.steps for _, operands in step)

    @property
    def vector_operations(self) -> int:
        """Its vector operations: one per level and kind."""
        return sum(len(step) for step in self.steps)

    @property
    def output_entries(self) -> int:
        """The entries of its outputs."""
        return sum(len(out) for out in self.outputs)


def pays(form: Levels, outputs_per_operation: float | None = None) -> bool:
    """Whether ``form`` is expected faster than the straight line on one state: more
    than ``outputs_per_operation`` (default :data:`OUTPUTS_PER_OPERATION`) output
    entries per vector operation."""
    rule = OUTPUTS_PER_OPERATION if outputs_per_operation is None else outputs_per_operation
    return form.output_entries > rule * form.vector_operations


class _Graph:
    """Nodes ``(operation, operands)`` (operands: node ids; leaves: ``("input", k)``,
    ``("constant", value)``), identical nodes merged."""

    def __init__(self) -> None:
        self.nodes: list[tuple[str, tuple]] = []
        self._ids: dict[tuple[str, tuple], int] = {}

    def node(self, operation: str, operands: tuple) -> int:
        key = (operation, operands)
        found = self._ids.get(key)
        if found is None:
            found = self._ids[key] = len(self.nodes)
            self.nodes.append(key)
        return found

    def constant(self, value: float) -> int:
        return self.node("constant", (float(value),))


class _Unsupported(Exception):
    """A construct the levelled form does not evaluate."""


def _parse(text: str, graph: _Graph, names: dict[str, int]) -> int:
    """The node of the printed expression ``text``."""
    return _node(ast.parse(text, mode="eval").body, graph, names)


def _node(e: ast.expr, graph: _Graph, names: dict[str, int]) -> int:
    if isinstance(e, ast.Constant) and isinstance(e.value, (int, float)) \
            and not isinstance(e.value, bool):
        return graph.constant(e.value)
    if isinstance(e, ast.Name):
        if e.id not in names:
            raise _Unsupported(f"name {e.id}")
        return names[e.id]
    if isinstance(e, ast.UnaryOp) and isinstance(e.op, (ast.USub, ast.UAdd)):
        operand = _node(e.operand, graph, names)
        return operand if isinstance(e.op, ast.UAdd) else graph.node("lambda a: -a", (operand,))
    if isinstance(e, ast.BinOp) and type(e.op) in _BINARY:
        symbol = _BINARY[type(e.op)]
        left = _node(e.left, graph, names)
        if symbol == "**" and isinstance(e.right, ast.Constant):   # x**3 stays an integer power
            return graph.node(f"lambda a: a**{e.right.value!r}", (left,))
        return graph.node(f"lambda a, b: a {symbol} b", (left, _node(e.right, graph, names)))
    if isinstance(e, ast.Call) and not e.keywords and e.args \
            and isinstance(e.func, (ast.Name, ast.Attribute)):
        operands = tuple(_node(a, graph, names) for a in e.args)
        letters = ", ".join(f"a{k}" for k in range(len(operands)))
        return graph.node(f"lambda {letters}: {ast.unparse(e.func)}({letters})", operands)
    raise _Unsupported(ast.unparse(e))


def levels(program: Program, value: Callable[[object], str]) -> Levels | None:
    """The levelled form of ``program`` printed by ``value`` (the JAX printer's
    ``doprint``); None when its text has a construct other than numbers, names,
    ``+ - * / **``, negation and calls of positional arguments."""
    graph = _Graph()
    names: dict[str, int] = {}
    offset = 0
    for arg, symbols in program.inputs:
        if len(symbols) != arg.size:
            raise ValueError(f"{program.name}: input {arg.name} has {len(symbols)} symbols "
                             f"for {arg.size} entries")
        for k, symbol in enumerate(symbols):
            names[symbol.name] = graph.node("input", (offset + k,))
        offset += arg.size
    try:
        for symbol, expr in program.assignments:
            names[symbol.name] = _parse(value(expr), graph, names)
        outputs = [[_parse(value(e), graph, names) if e != 0 else graph.constant(0.0)
                    for e in exprs] for _, exprs in program.outputs]
        for solve in program.solves:
            _solve(program, solve, value, graph, names, outputs)
    except _Unsupported:
        return None
    return _layout(graph, program, outputs)


def _solve(program: Program, solve, value, graph: _Graph, names: dict[str, int],
           outputs: list[list[int]]) -> None:
    """The nodes of ``solve``'s row sweeps (those of
    :func:`codegen.emit.array_programs.functional_solve`), written into ``outputs``."""
    n, split = solve.rows, solve.split
    blocks = program.solve_blocks(solve)

    def entry(t: int, b: int | None, w: int, i: int, c: int) -> int:
        return outputs[t][i * w + c] if i < split else outputs[b][(i - split) * w + c]

    rows = [[entry(t, b, w, i, c) for t, b, w in blocks for c in range(w)] for i in range(n)]
    mul, sub = "lambda a, b: a * b", "lambda a, b: a - b"
    parsed = {text: _parse(text, graph, names) for text in map(value, solve.exprs)}
    for i, k, f in solve.steps():
        factor = parsed[value(f)]
        if k is None:
            rows[i] = [graph.node(mul, (r, factor)) for r in rows[i]]
        else:
            rows[i] = [graph.node(sub, (r, graph.node(mul, (factor, s)))) for r, s in
                       zip(rows[i], rows[k], strict=True)]
    start = 0
    for t, b, w in blocks:
        for target, lo, hi in ((t, 0, split), (b, split, n)):
            if target is None:
                continue
            entries = [rows[i][start + c] for i in range(lo, hi) for c in range(w)]
            if solve.scale != 1:
                scale = graph.constant(solve.scale)
                entries = [graph.node(mul, (scale, x)) for x in entries]
            outputs[target] = entries
        start += w


def _layout(graph: _Graph, program: Program, outputs: list[list[int]]) -> Levels:
    """Positions in ``V`` (inputs, constants, levels; within a level by operation in
    order of first appearance, then by node) of the nodes the outputs need."""
    needed = set()
    stack = [x for out in outputs for x in out]
    while stack:
        x = stack.pop()
        if x not in needed:
            needed.add(x)
            operation, operands = graph.nodes[x]
            if operation not in ("input", "constant"):
                stack.extend(operands)
    level: dict[int, int] = {}
    for x in sorted(needed):   # operands have smaller ids than their node
        operation, operands = graph.nodes[x]
        leaf = operation in ("input", "constant")
        level[x] = 0 if leaf else 1 + max(level[o] for o in operands)
    position: dict[int, int] = {}
    for x in sorted(needed):
        operation, operands = graph.nodes[x]
        if operation == "input":
            position[x] = operands[0]
    constants = [x for x in sorted(needed) if graph.nodes[x][0] == "constant"]
    widths = tuple(arg.size for arg, _ in program.inputs)
    size = sum(widths)
    for k, x in enumerate(constants):
        position[x] = size + k
    size += len(constants)
    by_level: dict[int, dict[str, list[int]]] = {}
    for x in sorted(needed):
        if level[x]:
            by_level.setdefault(level[x], {}).setdefault(graph.nodes[x][0], []).append(x)
    steps = []
    for lv in sorted(by_level):
        step = []
        for operation, xs in by_level[lv].items():
            arity = len(graph.nodes[xs[0]][1])
            operands = tuple(tuple(position[graph.nodes[x][1][j]] for x in xs)
                             for j in range(arity))
            step.append((operation, operands))
        for xs in by_level[lv].values():
            for x in xs:
                position[x] = size
                size += 1
        steps.append(tuple(step))
    return Levels(tuple(arg.name for arg, _ in program.inputs), widths,
                  tuple(graph.nodes[x][1][0] for x in constants),
                  tuple(steps), tuple(tuple(position[x] for x in out) for out in outputs),
                  tuple(tuple(arg.shape) for arg, _ in program.outputs))
