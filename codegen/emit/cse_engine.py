"""Common-subexpression elimination by SymEngine's C++ ``cse``, behind SymPy's interface.

:func:`cse` takes and returns SymPy expressions, as :func:`sympy.cse` does
(``(replacements, reduced)``), but runs the search in SymEngine (about 10x faster on the
generated functions). The expressions are translated once each way, node by node, with
a memo (shared subtrees are translated once):

- a SymPy symbol becomes a SymEngine symbol ``_s<k>`` (``k``: first appearance), a Float
  ``_f<k>``, and a call of any function ``f(args)`` an undefined SymEngine function
  ``_c<k>(args)`` (so nothing is renamed, re-rounded or simplified on the way: the
  Floats keep their 17 digits, ``sign``/``tanh``/``sin`` their SymPy classes); back, the
  same objects return;
- integers, rationals, sums, products and powers are translated as they are; SymEngine's
  replacement ``x<j>`` becomes ``symbols[j]`` (``symbols``: an iterator, e.g.
  :func:`sympy.numbered_symbols`).

The names SymEngine sees depend only on the order of the expressions, and SymEngine's
hashes and orders are its own (not Python's hash seed), so the result depends only on
the input: the same on every run.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence

import symengine as se
import sympy as sp

__all__ = ["cse"]

#: SymPy's canonical order of a sum's terms and a product's factors (Basic.compare).
_ORDER = functools.cmp_to_key(sp.Basic.compare)


class _ToSymEngine:
    """SymPy → SymEngine, remembering the opaque atoms to translate back."""

    def __init__(self) -> None:
        self.memo: dict[sp.Basic, se.Basic] = {}
        self.atoms: dict[str, sp.Basic] = {}     # SymEngine name -> SymPy atom
        self.calls: dict[str, type] = {}         # SymEngine function name -> SymPy class
        self._call_names: dict[type, str] = {}

    def _atom(self, expr: sp.Basic, letter: str) -> se.Basic:
        name = f"_{letter}{len(self.atoms)}"
        self.atoms[name] = expr
        return se.Symbol(name)

    def __call__(self, expr: sp.Basic) -> se.Basic:
        memo = self.memo
        done = memo.get(expr)
        if done is not None:
            return done
        if expr.is_Symbol:
            out = self._atom(expr, "s")
        elif expr.is_Integer:
            out = se.Integer(int(expr))
        elif expr.is_Rational:
            out = se.Rational(int(expr.p), int(expr.q))
        elif expr.is_Float or expr.is_Number or expr.is_NumberSymbol:
            out = self._atom(expr, "f")
        elif expr.is_Add:
            out = se.Add(*[self(a) for a in expr.args])
        elif expr.is_Mul:
            out = se.Mul(*[self(a) for a in expr.args])
        elif expr.is_Pow:
            out = se.Pow(self(expr.base), self(expr.exp))
        elif expr.is_Function:
            cls = type(expr)
            name = self._call_names.get(cls)
            if name is None:
                name = self._call_names[cls] = f"_c{len(self._call_names)}"
                self.calls[name] = cls
            out = se.Function(name)(*[self(a) for a in expr.args])
        else:
            raise TypeError(f"cse: cannot translate {type(expr).__name__} {expr}")
        memo[expr] = out
        return out


class _ToSymPy:
    """SymEngine → SymPy: the atoms and calls of a :class:`_ToSymEngine`, and the
    replacement symbols."""

    def __init__(self, forward: _ToSymEngine, replacements: dict[se.Basic, sp.Symbol]
                 ) -> None:
        self.forward = forward
        self.memo: dict[se.Basic, sp.Basic] = dict(replacements)

    def __call__(self, expr: se.Basic) -> sp.Basic:
        memo = self.memo
        done = memo.get(expr)
        if done is not None:
            return done
        if isinstance(expr, se.Symbol) and not isinstance(expr, se.Dummy):
            out = self.forward.atoms[expr.name]
        elif isinstance(expr, se.Integer):
            out = sp.Integer(int(expr))
        elif isinstance(expr, se.Rational):
            out = sp.Rational(int(expr.p), int(expr.q))
        elif isinstance(expr, se.Add):
            out = sp.Add._from_args(sorted((self(a) for a in expr.args), key=_ORDER))
        elif isinstance(expr, se.Mul):
            out = sp.Mul._from_args(sorted((self(a) for a in expr.args), key=_ORDER))
        elif isinstance(expr, se.Pow):
            base, exp = expr.args
            out = sp.Pow(self(base), self(exp), evaluate=False)
        elif isinstance(expr, se.FunctionSymbol):
            out = self.forward.calls[expr.get_name()](*[self(a) for a in expr.args])
        else:
            raise TypeError(f"cse: cannot translate SymEngine {type(expr).__name__} {expr}")
        memo[expr] = out
        return out


def cse(exprs: Sequence[sp.Expr], symbols: Iterator[sp.Symbol]
        ) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    """SymEngine's CSE of SymPy ``exprs``: (replacements, reduced) as :func:`sympy.cse`.

    ``replacements`` are (symbol, expression) pairs in dependency order (each reads only
    earlier ones), their symbols drawn from ``symbols``; ``reduced`` are ``exprs`` in
    terms of them.
    """
    forward = _ToSymEngine()
    translated = [forward(sp.sympify(e)) for e in exprs]
    if not translated:
        return [], []
    pairs, reduced = se.cse(translated)
    names = {symbol: next(symbols) for symbol, _ in pairs}
    back = _ToSymPy(forward, names)
    replacements = [(names[symbol], back(expr)) for symbol, expr in pairs]
    return replacements, [back(e) for e in reduced]
