"""Expression printers of the C and numpy backends (SymPy's, with a few rules).

- Integer powers are written as products (x*x*x), negative ones as 1.0/(...): no
  ``pow`` calls for what a multiplication does exactly.
- C: sin and cos are the branch-free ``kg_sin``/``kg_cos`` of the generated file, tanh
  the branch-free ``kg_tanh`` (``templates/runtime/kg_tanh.h``).
- Floats keep 17 significant digits, so the printed code is bit-faithful.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE, precedence

_MAX_UNROLLED_POWER = 8
#: Integers of this magnitude and beyond are written as doubles, in C (a C integer
#: constant beyond ``long long`` does not exist, and a SIMD vector times an ``__int128``
#: does not compile) and in numpy (a Python integer beyond int64 is an object array).
#: Below 2**53 an integer is a double exactly, whichever way it is written; at and
#: above it the code gets the double nearest the integer, the value to which numpy and
#: CasADi convert a Python integer.
C_EXACT_INTEGER = 2**53


def _power_as_product(printer, expr: sp.Pow) -> str | None:
    exponent = expr.exp
    if not exponent.is_Integer or abs(int(exponent)) > _MAX_UNROLLED_POWER:
        return None
    k = int(exponent)
    base = printer.parenthesize(expr.base, sp.printing.precedence.PRECEDENCE["Mul"])
    product = "*".join([base] * abs(k))
    if k > 0:
        return product if k > 1 else base
    return f"1.0/{product}" if abs(k) == 1 else f"1.0/({product})"


class CPrinter(C99CodePrinter):
    """C99 printer: unrolled integer powers, sqrt for x**(1/2), and ``kg_sin``/``kg_cos``
    (the branch-free kernels of ``templates/runtime/kg_sincos.h``) for sin and cos.

    Constants such as π and √2 are numbers (17 digits) or ``sqrt(2)``, never ``M_PI`` or
    ``M_SQRT2``: those macros are POSIX, not C99, and ``-std=c99`` does not define them.
    """

    def __init__(self, settings=None) -> None:
        super().__init__({"math_macros": {}, **(settings or {})})

    def _print_NumberSymbol(self, expr: sp.NumberSymbol) -> str:
        return self._print(sp.Float(expr.evalf(17), 17))

    def _print_Integer(self, expr: sp.Integer) -> str:
        """An integer as C's int constant below :data:`C_EXACT_INTEGER` in magnitude, else
        the double nearest it (17 digits)."""
        if abs(int(expr)) < C_EXACT_INTEGER:
            return super()._print_Integer(expr)
        return self._print(sp.Float(float(int(expr)), 17))

    def _print_sin(self, expr: sp.sin) -> str:
        return f"kg_sin({self._print(expr.args[0])})"

    def _print_cos(self, expr: sp.cos) -> str:
        return f"kg_cos({self._print(expr.args[0])})"

    def _print_Pow(self, expr: sp.Pow) -> str:
        printed = _power_as_product(self, expr)
        if printed is not None:
            return printed
        return super()._print_Pow(expr)

    def _print_tanh(self, expr: sp.tanh) -> str:
        """``kg_tanh``: the branch-free tanh of ``templates/runtime/kg_tanh.h`` (issue 13)."""
        return f"kg_tanh({self._print(expr.args[0])})"


class ArrayRules:
    """The rules every Python array printer adds to SymPy's (numpy's, JAX's, PyTorch's,
    as a mixin before it): unrolled integer powers (elementwise, batch-friendly), and an
    integer of :data:`C_EXACT_INTEGER` or more in magnitude written as the float nearest
    it (a Python integer beyond int64 makes numpy's ufuncs fail on an object array)."""

    def _print_Integer(self, expr: sp.Integer) -> str:
        if abs(int(expr)) < C_EXACT_INTEGER:
            return super()._print_Integer(expr)
        return repr(float(int(expr)))

    def _print_Pow(self, expr: sp.Pow, **kwargs) -> str:
        printed = _power_as_product(self, expr)
        if printed is not None:
            return printed
        return super()._print_Pow(expr, **kwargs)


class NumpyPrinter(ArrayRules, NumPyPrinter):
    """numpy printer with the :class:`ArrayRules`."""


class StraightLinePrinter:
    """A fast printer for the straight-line programs' arithmetic, beside SymPy's.

    Sums, products, integer powers (as :func:`_power_as_product` writes them), symbols,
    numbers, and ``sin``/``cos`` in C are printed here, from the expression's own
    argument order (SymPy's canonical order, independent of the hash seed) without
    SymPy's per-node term ordering and assumption queries; every other node (``sign``,
    ``Abs``, fractional powers, user functions ...) and every atom goes through
    ``base``, the backend's SymPy printer. The text is the same expression tree as
    ``base`` prints, with the same precedence rules: a sum's terms and a product's
    factors may stand in another order. Printed subtrees are memoised (shared
    definitions are printed once for all the functions of a robot). ``trig`` names the
    sine and cosine calls; ``broadcast`` (SIMD: ``kg_vset``) wraps a constant call
    argument or value (:meth:`value`). ``reuse``: a printer whose text of a subtree
    without any call is this printer's too (the SIMD printer reuses the scalar C's,
    printed first: the same arithmetic, only the calls differ).
    """

    _LIMIT = 400_000

    def __init__(self, base, c_trig: bool, trig: tuple[str, str] = ("kg_sin", "kg_cos"),
                 broadcast: str | None = None, reuse: StraightLinePrinter | None = None
                 ) -> None:
        self.base = base
        self.c_trig = c_trig
        self.trig = trig
        self.broadcast = broadcast
        self.reuse = reuse
        self._memo: dict[sp.Expr, tuple[str, int]] = {}
        self._constants: dict[sp.Expr, bool] = {}
        self._plain: dict[sp.Expr, bool] = {}

    def doprint(self, expr) -> str:
        if len(self._memo) > self._LIMIT:
            self._memo.clear()
            self._constants.clear()
            self._plain.clear()
        return self._print(sp.sympify(expr))[0]

    def value(self, expr) -> str:
        """:meth:`doprint`, a constant (no free symbol) wrapped in ``broadcast(...)``
        when the printer has one (the SIMD backend's ``kg_vset``): the constant printed
        as a scalar (by ``reuse``, the scalar printer), so that its calls (``sqrt(2)``)
        are scalar calls, broadcast once."""
        expr = sp.sympify(expr)
        if self.broadcast is None or not self._constant(expr):
            return self.doprint(expr)
        return f"{self.broadcast}({(self.reuse or self).doprint(expr)})"

    def _constant(self, expr: sp.Expr) -> bool:
        """No symbol in ``expr`` (memoised: ``free_symbols`` walks the whole tree)."""
        found = self._constants.get(expr)
        if found is None:
            found = self._constants[expr] = (not expr.is_Symbol if expr.is_Atom
                                             else all(self._constant(a) for a in expr.args))
        return found

    def _print(self, expr: sp.Expr) -> tuple[str, int]:
        found = self._memo.get(expr)
        if found is None:
            shared = self.reuse._memo.get(expr) if self.reuse is not None else None
            if shared is not None and self._arithmetic(expr):
                found = shared   # no call: the same text
            else:
                found = self._compute(expr)
            self._memo[expr] = found
        return found

    def _arithmetic(self, expr: sp.Expr) -> bool:
        """Only sums, products, integer powers printed as products, symbols and numbers
        in ``expr`` (memoised), whose text every printer here writes alike."""
        found = self._plain.get(expr)
        if found is None:
            if expr.is_Atom:
                found = bool(expr.is_Symbol or expr.is_Number)
            elif expr.is_Add or expr.is_Mul or (
                    expr.is_Pow and expr.exp.is_Integer
                    and abs(int(expr.exp)) <= _MAX_UNROLLED_POWER):
                found = all(self._arithmetic(a) for a in expr.args)
            else:
                found = False
            self._plain[expr] = found
        return found

    def _paren(self, expr: sp.Expr, level: int, strict: bool = False) -> str:
        text, prec = self._print(expr)
        return f"({text})" if prec < level or (strict and prec == level) else text

    def _compute(self, expr: sp.Expr) -> tuple[str, int]:
        if expr.is_Add:
            parts = []
            for k, term in enumerate(expr.args):
                text = self._paren(term, _ADD)
                if k == 0:
                    parts.append(text)
                elif text.startswith("-"):
                    parts.append(" - " + text[1:])
                else:
                    parts.append(" + " + text)
            return "".join(parts), _ADD
        if expr.is_Mul:
            return self._mul(expr)
        if expr.is_Pow and expr.exp.is_Integer and abs(int(expr.exp)) <= _MAX_UNROLLED_POWER:
            k = int(expr.exp)
            base = self._paren(expr.base, _MUL, strict=k == -1)
            product = "*".join([base] * abs(k))
            if k > 0:
                return product, (_MUL if k > 1 else self._print(expr.base)[1])
            return (f"1.0/{product}" if abs(k) == 1 else f"1.0/({product})"), _MUL
        if self.c_trig and isinstance(expr, (sp.sin, sp.cos)):
            name = self.trig[0] if isinstance(expr, sp.sin) else self.trig[1]
            return f"{name}({self.value(expr.args[0])})", _ATOM
        if expr.is_Integer and abs(int(expr)) < C_EXACT_INTEGER:
            return str(int(expr)), (_ATOM if expr >= 0 else _ADD)
        if expr.is_Integer:   # the backend's own text (C: a double constant)
            return self.base._print(expr), precedence(expr)
        if expr.is_Symbol or expr.is_Float:   # base's text without doprint's set-up
            return self.base._print(expr), precedence(expr)
        return self.base.doprint(expr), precedence(expr)

    def _mul(self, expr: sp.Mul) -> tuple[str, int]:
        coeff, rest = expr.as_coeff_Mul()
        sign = ""
        if coeff.is_negative:
            sign, coeff = "-", -coeff
        numerator, denominator = [], []
        for factor in sp.Mul.make_args(rest):
            if (factor.is_Pow and factor.exp.is_Integer and factor.exp < 0
                    and abs(int(factor.exp)) <= _MAX_UNROLLED_POWER):
                denominator.append(factor.base if factor.exp == -1
                                   else sp.Pow(factor.base, -factor.exp, evaluate=False))
            else:
                numerator.append(self._paren(factor, _MUL))
        if coeff == 1 and not numerator:
            numerator.append("1.0")
        elif coeff != 1:
            text, prec = self._print(coeff)
            numerator.insert(0, f"({text})" if prec < _ATOM and not coeff.is_Float else text)
        text = "*".join(numerator)
        if denominator:
            if len(denominator) == 1:
                text += "/" + self._paren(denominator[0], _MUL, strict=True)
            else:
                text += "/(" + "*".join(self._paren(d, _MUL) for d in denominator) + ")"
        return sign + text, _MUL


_ADD = PRECEDENCE["Add"]
_MUL = PRECEDENCE["Mul"]
_ATOM = PRECEDENCE["Atom"]
