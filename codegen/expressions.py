"""Parse the arithmetic expressions of a robot spec into SymPy, safely.

A spec value is a number or a string such as ``"-(l1 + l2)"`` or ``"m2 * r2**2"``.
Strings are parsed with :mod:`ast` and only a whitelist is accepted: numbers,
parameter names, ``+ - * / **``, unary minus, and the functions ``sqrt``, ``sin``,
``cos`` and the constant ``pi``. No ``eval`` is involved.

Numbers become exact SymPy numbers where they are integral (``1.0`` -> ``1``), so
that exact zeros and ones of axes and home frames survive into the derivation and
its sparsity is exploited.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy as sp

_FUNCTIONS = {"sqrt": sp.sqrt, "sin": sp.sin, "cos": sp.cos}
_CONSTANTS = {"pi": sp.pi}
_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


class ExpressionError(ValueError):
    """An expression string is malformed or names an unknown parameter."""


def number(value: float | int) -> sp.Expr:
    """Return ``value`` as an exact SymPy integer when integral, else a Float."""
    if isinstance(value, bool):
        raise ExpressionError(f"expected a number, got the boolean {value}")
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
        raise ExpressionError(f"expected a number or an expression string, got {value!r}")
    try:
        tree = ast.parse(value.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"cannot parse expression {value!r}: {exc.msg}") from None
    return _convert(tree.body, symbols, value)


def _convert(node: ast.AST, symbols: Mapping[str, sp.Symbol], text: str) -> sp.Expr:
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return number(node.value)
    if isinstance(node, ast.Name):
        if node.id in symbols:
            return symbols[node.id]
        if node.id in _CONSTANTS:
            return _CONSTANTS[node.id]
        known = ", ".join(sorted(symbols)) or "none"
        raise ExpressionError(
            f"unknown parameter {node.id!r} in {text!r}; declare it under [parameters] "
            f"(known: {known})"
        )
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
        f"unsupported syntax in {text!r}: only numbers, parameter names, + - * / **, "
        f"parentheses, {', '.join(sorted(_FUNCTIONS))} and pi are allowed"
    )
