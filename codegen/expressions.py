"""Parse the arithmetic expressions of a robot spec into SymPy, safely.

A spec value is a number or a string such as ``"-(l1 + l2)"`` or ``"m2 * r2**2"``.
Strings are parsed with :mod:`ast` and only a whitelist is accepted: numbers,
parameter names, ``+ - * / **``, unary minus, and the functions ``sqrt``, ``sin``,
``cos`` and the constant ``pi``. No ``eval`` is involved.

Numbers become exact SymPy numbers where they are integral (``1.0`` -> ``1``), so
that exact zeros and ones of axes and home frames survive into the derivation and
its sparsity is exploited.

Resources are bounded before any work: at most :data:`MAX_LENGTH` characters,
:data:`MAX_NODES` syntax nodes nested at most :data:`MAX_DEPTH` deep; an exponent must
be a number of magnitude at most :data:`MAX_EXPONENT`, and a power of numbers whose
result would overflow a double is refused before it is computed (so ``9**9**9**9``
fails at once). Errors quote at most about 60 characters of the expression.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy as sp

MAX_LENGTH = 1000
MAX_NODES = 400
MAX_DEPTH = 100
MAX_EXPONENT = 64
MAX_LOG10 = 308  # |result| of a power of numbers at most 10**308
_FUNCTIONS = {"sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos}
_CONSTANTS = {"pi": sp.pi}
_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
}


class ExpressionError(ValueError):
    """An expression string is malformed or names an unknown parameter."""


def number(value: float | int) -> sp.Expr:
    """Return ``value`` as an exact SymPy integer when integral, else a Float."""
    if isinstance(value, bool):
        raise ExpressionError(f"expected a number, got the boolean {value}")
    if isinstance(value, int) and abs(value) > 10**MAX_LOG10:
        raise ExpressionError(f"the integer {_excerpt(str(value))} overflows a double")
    if isinstance(value, int) or (math.isfinite(value) and float(value).is_integer()):
        return sp.Integer(int(value))
    if not math.isfinite(value):
        raise ExpressionError(f"expected a finite number, got {value}")
    return sp.Float(value, 17)


def parse(value: object, symbols: Mapping[str, sp.Symbol]) -> sp.Expr:
    """Convert a spec value (number or expression string) to a SymPy expression.

    Parameters
    ----------
    value
        An ``int``, ``float`` or expression string.
    symbols
        The parameter symbols the expression may use, by name.

    Raises
    ------
    ExpressionError
        On anything but a number or a whitelisted expression, or an unknown name.
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return number(value)
    if not isinstance(value, str):
        raise ExpressionError(f"expected a number or an expression string, got "
                              f"{_excerpt(value)}")
    if len(value) > MAX_LENGTH:
        raise ExpressionError(f"expression {_excerpt(value)} is {len(value)} characters long; "
                              f"at most {MAX_LENGTH} are allowed")
    try:
        tree = ast.parse(value.strip(), mode="eval")
        _check_size(tree.body, value)
        return _check_numbers(_convert(tree.body, symbols, value), value)
    except SyntaxError as exc:
        raise ExpressionError(f"cannot parse expression {_excerpt(value)}: {exc.msg}") from None
    except (RecursionError, MemoryError):
        raise ExpressionError(f"expression {_excerpt(value)} is too deeply nested or too "
                              "large; simplify it") from None
    except (ValueError, OverflowError, ZeroDivisionError) as exc:
        if isinstance(exc, ExpressionError):
            raise
        raise ExpressionError(f"cannot evaluate {_excerpt(value)}: {exc}") from None


def _excerpt(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:56] + "...'"


def _check_size(root: ast.AST, text: str) -> None:
    """At most MAX_NODES nodes, at most MAX_DEPTH deep (iteratively: no recursion)."""
    stack, count = [(root, 1)], 0
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES or depth > MAX_DEPTH:
            what = f"more than {MAX_NODES} syntax nodes" if count > MAX_NODES else \
                f"nested more than {MAX_DEPTH} deep"
            raise ExpressionError(f"expression {_excerpt(text)} has {what}; simplify it")
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


def _log10(value: sp.Expr) -> float:
    """log10 of a nonzero SymPy number's magnitude, without overflow."""
    try:
        if value.is_Rational:
            return math.log10(abs(int(value.p))) - math.log10(int(value.q))
        return math.log10(abs(float(value)))
    except (TypeError, ValueError, OverflowError):
        return math.inf


def _check_numbers(expr: sp.Expr, text: str) -> sp.Expr:
    """Every number of ``expr`` (after SymPy's folding: ``10**300 * 10**300`` is one
    integer), and both parts of every fraction, is a finite double, as every backend
    writes it: C and SIMD as a double constant, numpy as a Python number."""
    for atom in expr.atoms(sp.Rational, sp.Float):
        try:
            parts = (atom.p, atom.q) if atom.is_Rational else (atom,)
            if not all(math.isfinite(float(part)) for part in parts):
                raise OverflowError
        except OverflowError:
            raise ExpressionError(f"a number in {_excerpt(text)} overflows a double; "
                                  "give a smaller value") from None
    return expr


def _power(base: sp.Expr, exponent: sp.Expr, text: str) -> sp.Expr:
    if not exponent.is_Number:
        raise ExpressionError(f"exponent in {_excerpt(text)} must be a number; write the "
                              "power with a constant exponent")
    if abs(float(exponent)) > MAX_EXPONENT:
        raise ExpressionError(f"exponent {float(exponent):g} in {_excerpt(text)} exceeds "
                              f"{MAX_EXPONENT} in magnitude; no robot needs it")
    if base.is_Number and base != 0 and abs(float(exponent) * _log10(base)) > MAX_LOG10:
        raise ExpressionError(f"{_excerpt(text)} overflows a double; give a smaller value")
    return base**exponent


def _convert(node: ast.AST, symbols: Mapping[str, sp.Symbol], text: str) -> sp.Expr:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return number(node.value)
    if isinstance(node, ast.Name):
        if node.id in symbols:
            return symbols[node.id]
        if node.id in _CONSTANTS:
            return _CONSTANTS[node.id]
        known = ", ".join(sorted(symbols)) or "none"
        if len(known) > 200:
            known = known[:200] + ", ..."
        raise ExpressionError(
            f"unknown parameter {_excerpt(node.id)} in {_excerpt(text)}; declare it under "
            f"[parameters] (known: {known})"
        )
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
        return _power(_convert(node.left, symbols, text), _convert(node.right, symbols, text),
                      text)
    if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
        left = _convert(node.left, symbols, text)
        right = _convert(node.right, symbols, text)
        return _BINARY[type(node.op)](left, right)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        operand = _convert(node.operand, symbols, text)
        return -operand if isinstance(node.op, ast.USub) else operand
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in _FUNCTIONS
        and len(node.args) == 1
        and not node.keywords
    ):
        return _FUNCTIONS[node.func.id](_convert(node.args[0], symbols, text))
    raise ExpressionError(
        f"unsupported syntax in {_excerpt(text)}: only numbers, parameter names, + - * / **, "
        f"parentheses, {', '.join(sorted(_FUNCTIONS))} and pi are allowed"
    )
