"""The CasADi backend's printer: each :class:`~codegen.emit.program.Program` as a
``casadi.Function``.

The straight-line program is rebuilt as a CasADi SX graph (SymPy nodes converted
once each, so shared subexpressions stay shared); :mod:`.generator` writes it.

Inputs are column vectors, one per input argument. :func:`to_casadi` (and the
serialized ``<robot>_<name>.casadi``) returns each output as a dense matrix of its
shape: an (rows × cols) matrix for a 2-D output (``M(q)`` is n × n, a Jacobian 6 × n, a
derivative block n × n), a column for a vector (a Function with several outputs, e.g.
the derivatives, has one such matrix per output); ``np.array(f(...))`` is then the
output as the other backends return it. The Functions behind CasADi's C (and so the
adapter's ``out``) keep one flat column per output, row-major, the layout of the C
backend.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi
import sympy as sp

from codegen.emit.program import Program, RowSolve, Solve

_UNARY: dict[type, Callable[[casadi.SX], casadi.SX]] = {
    sp.sin: casadi.sin,
    sp.cos: casadi.cos,
    sp.tan: casadi.tan,
    sp.asin: casadi.asin,
    sp.acos: casadi.acos,
    sp.atan: casadi.atan,
    sp.sinh: casadi.sinh,
    sp.cosh: casadi.cosh,
    sp.tanh: casadi.tanh,
    sp.exp: casadi.exp,
    sp.log: casadi.log,
    sp.Abs: casadi.fabs,
    sp.sign: casadi.sign,
}

_BINARY: dict[type, Callable[[casadi.SX, casadi.SX], casadi.SX]] = {
    sp.atan2: casadi.atan2,
}


class CasadiConversionError(ValueError):
    """A SymPy expression that has no CasADi counterpart here."""


# ---------------------------------------------------------------------------
# SymPy -> SX
# ---------------------------------------------------------------------------


def _describe(node: sp.Basic) -> str:
    text = str(node)
    return text if len(text) <= 80 else text[:77] + "..."


def _number(node: sp.Expr) -> casadi.SX:
    value = float(node)
    if value != value or value in (float("inf"), float("-inf")):
        raise CasadiConversionError(f"non-finite number {node} has no SX constant")
    return casadi.SX(value)


def _sum(terms: Sequence[casadi.SX]) -> casadi.SX:
    total = terms[0]
    for term in terms[1:]:
        total = total + term
    return total


def _product(node: sp.Mul, factors: Sequence[casadi.SX]) -> casadi.SX:
    """Product of the factors; a leading −1 becomes one negation, so a + (−b) is a − b."""
    negate = node.args[0] is sp.S.NegativeOne
    if negate:
        factors = factors[1:]
    product = factors[0]
    for factor in factors[1:]:
        product = product * factor
    return -product if negate else product


def _power(node: sp.Pow, base: casadi.SX, exponent: casadi.SX) -> casadi.SX:
    """xᵏ for integer k by CasADi's squarings, x^(±1/2) as (1/)sqrt, else pow."""
    k = node.exp
    if k.is_Integer:
        return base ** int(k)
    if k == sp.S.Half:
        return casadi.sqrt(base)
    if k == -sp.S.Half:
        return 1 / casadi.sqrt(base)
    if k.is_Number:
        return casadi.power(base, float(k))
    return casadi.power(base, exponent)


def _apply(node: sp.Basic, args: Sequence[casadi.SX]) -> casadi.SX:
    """The SX of one SymPy node whose arguments are already converted."""
    if node.is_Number or node.is_NumberSymbol:
        return _number(node)
    if node.is_Symbol:
        raise CasadiConversionError(
            f"free symbol {node} is neither an input nor an earlier assignment")
    if node.is_Add:
        return _sum(args)
    if node.is_Mul:
        return _product(node, args)
    if node.is_Pow:
        return _power(node, *args)
    kind = type(node)
    if kind in _UNARY and len(args) == 1:
        return _UNARY[kind](args[0])
    if kind in _BINARY and len(args) == 2:
        return _BINARY[kind](*args)
    raise CasadiConversionError(
        f"unsupported SymPy node {kind.__name__} in {_describe(node)}")


def sympy_to_sx(expr: sp.Expr, memo: dict[sp.Basic, casadi.SX]) -> casadi.SX:
    """Convert ``expr`` to a scalar SX, each distinct node once.

    Parameters
    ----------
    expr
        The SymPy expression.
    memo
        SymPy node → SX, updated in place. It must hold every symbol of ``expr``
        (inputs and earlier assignments); shared subtrees are then converted once,
        so the cost is linear in the number of distinct nodes.

    Returns
    -------
    casadi.SX
        A 1×1 SX expression.

    Raises
    ------
    CasadiConversionError
        For a node with no CasADi counterpart, or an unknown free symbol.
    """
    stack: list[tuple[sp.Basic, bool]] = [(expr, False)]
    while stack:
        node, ready = stack.pop()
        if node in memo:
            continue
        if ready or not node.args:
            memo[node] = _apply(node, [memo[arg] for arg in node.args])
            continue
        stack.append((node, True))
        stack.extend((arg, False) for arg in node.args if arg not in memo)
    return memo[expr]


def program_sx(program: Program) -> tuple[list[casadi.SX], casadi.SX]:
    """The SX inputs (one column per input argument) and flat output of ``program``.

    Returns
    -------
    inputs
        ``casadi.SX.sym(name, size)`` for each input argument, in order.
    output
        A dense column of ``output.size`` elements, the row-major output matrix (a list
        of such columns for a program with several outputs).
    """
    memo: dict[sp.Basic, casadi.SX] = {}
    inputs = []
    for arg, symbols in program.inputs:
        sx = casadi.SX.sym(arg.name, arg.size)
        inputs.append(sx)
        memo.update((symbol, sx[k]) for k, symbol in enumerate(symbols))
    for symbol, expr in program.assignments:
        if symbol in memo:
            raise CasadiConversionError(f"{program.name}: {symbol} is assigned twice")
        memo[symbol] = sympy_to_sx(expr, memo)
    outputs = []
    for out_arg, exprs in program.outputs:
        output = casadi.vertcat(*(sympy_to_sx(sp.sympify(e), memo) for e in exprs))
        if output.numel() != out_arg.size or not output.is_dense():
            raise CasadiConversionError(
                f"{program.name}: {out_arg.name} is not {out_arg.size} dense values")
        outputs.append(output)
    for solve in program.solves:   # the Solve epilogues: scale · (L D Lᵀ)⁻¹ B, by rows
        _solve_sx(program, solve, outputs, memo)
    if len(outputs) > 1:
        return inputs, outputs
    return inputs, outputs[0]


def _solve_sx(program: Program, solve: Solve | RowSolve, outputs: list, memo) -> None:
    """``outputs``' targets of ``solve`` (holding B, flat row-major; with the outputs
    below them) replaced by ``scale · x``: ``solve.steps()`` on rows of SX."""
    n, split = solve.rows, solve.split
    blocks = program.solve_blocks(solve)

    def block(t: int, b: int | None, w: int):
        top = casadi.reshape(outputs[t], w, split).T
        return top if b is None else casadi.vertcat(top, casadi.reshape(outputs[b], w,
                                                                        n - split).T)

    b = casadi.horzcat(*(block(t, under, w) for t, under, w in blocks))
    for e in solve.exprs:   # converted in one order (the SX graph's), then looked up
        sympy_to_sx(sp.sympify(e), memo)
    rows = [b[i, :] for i in range(n)]
    for i, k, f in solve.steps():
        factor = sympy_to_sx(sp.sympify(f), memo)
        rows[i] = factor * rows[i] if k is None else rows[i] - factor * rows[k]
    x = solve.scale * casadi.vertcat(*rows)
    start = 0
    for t, under, w in blocks:
        outputs[t] = casadi.reshape(x[:split, start:start + w].T, split * w, 1)
        if under is not None:
            outputs[under] = casadi.reshape(x[split:, start:start + w].T, (n - split) * w, 1)
        start += w


def sx_function(name: str, program: Program, inputs: list[casadi.SX],
              output: casadi.SX | list[casadi.SX]) -> casadi.Function:
    outputs = output if isinstance(output, list) else [output]
    return casadi.Function(name, inputs, outputs, [arg.name for arg, _ in program.inputs],
                           [arg.name for arg, _ in program.outputs])


def matrix_outputs(program: Program, output: casadi.SX | list[casadi.SX]
                   ) -> casadi.SX | list[casadi.SX]:
    """The flat row-major output column(s) of :func:`program_sx` as matrices of their
    arguments' shapes (rows × cols for a 2-D output; a vector or scalar stays a column)."""
    outputs = output if isinstance(output, list) else [output]
    shaped = [casadi.reshape(column, arg.shape[1], arg.shape[0]).T if len(arg.shape) == 2
              else column for (arg, _), column in zip(program.outputs, outputs, strict=True)]
    return shaped if isinstance(output, list) else shaped[0]


def to_casadi(program: Program, name: str | None = None) -> casadi.Function:
    """``program`` as an SX ``casadi.Function``.

    Parameters
    ----------
    program
        The straight-line program.
    name
        Name of the Function; ``program.name`` by default.

    Returns
    -------
    casadi.Function
        ``f(*inputs) -> output``: one column input per argument (named as the
        arguments), each output a matrix of its shape (:func:`matrix_outputs`).
    """
    inputs, output = program_sx(program)
    return sx_function(name or program.name, program, inputs, matrix_outputs(program, output))


def casadi_operations(f: casadi.Function) -> int:
    """Instructions of an SX Function that compute: not input, output or constant loads."""
    skip = {casadi.OP_INPUT, casadi.OP_OUTPUT, casadi.OP_CONST, casadi.OP_PARAMETER}
    return sum(1 for k in range(f.n_instructions()) if f.instruction_id(k) not in skip)
