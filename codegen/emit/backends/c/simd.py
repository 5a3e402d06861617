"""SIMD backend: every generated function on W states at once, ``<robot>_simd.h``.

The same straight-line :class:`~codegen.emit.program.Program` as the scalar C backend
(:mod:`.printer`), printed with the W-lane vector type ``kg_vd`` of the
plain ``templates/runtime/kg_simd.h`` for ``double``: lane l of every variable holds state
l's value, so the arithmetic is the scalar program's, lane-wise (GCC/Clang vector
extensions; a scalar operand of ``+ - * /`` is broadcast). Calls become the ``kg_v*``
functions of ``kg_simd.h`` (:class:`SimdPrinter`): the pairs ``sin(a)``/``cos(a)``
one ``kg_vsincos`` (lane-wise ``kg_sincos``), ``|x|`` and ``sign`` bit operations,
``sqrt`` the vector instruction, ``pow`` and the other libm functions lane by lane.

Each function is ``static inline void <c_name>_simd(const kg_vd *in..., kg_vd *out)``
with ``in[k]`` element k of an input across the W lanes (structure of arrays); the
header is included by the extension (batches, :mod:`sim.toolchain`) and by the batched
simulation kernel, and compiles to nothing when ``KG_SIMD_W`` is 1.

Why vector types rather than a loop left to the auto-vectorizer: a loop over states
around the scalar function would need the compiler to inline and if-convert thousands
of statements, ``kg_sincos``'s libm branch and its bit casts, and to keep the
input/output layout row-major; the explicit vector code is the scalar code's
instruction sequence on full registers, whatever the compiler's cost model says, and
lane l of every result is what the scalar code computes for state l (bitwise on gcc 12
for panda, up to multiply-add contraction in general). W = 8 (AVX-512) was measured
faster than 4 and 16 on every function timed (docs/guide/batches.md).
"""

from __future__ import annotations

import sympy as sp

from codegen.emit.backends.c.chunks import Flavour, chunked, parameter_list
from codegen.emit.backends.c.printer import C_PRINTER, statements, zero_runs
from codegen.emit.context import Printed
from codegen.emit.program import Program
from codegen.manifest import Function
from codegen.printers import CPrinter, StraightLinePrinter

#: The vector type of ``kg_simd.h``.
VECTOR = "kg_vd"
_MAX_PRODUCT = 8   # integer powers up to this are products (as the scalar printer's)


def simd_signature(f: Function) -> str:
    """``static inline void <c_name>_simd(const kg_vd *KG_RESTRICT <in>, ...,
    kg_vd *KG_RESTRICT out)``."""
    args = [f"const {VECTOR} *KG_RESTRICT {a.name}" for a in f.inputs]
    return (f"static inline void {f.c_name}_simd("
            f"{', '.join([*args, f'{VECTOR} *KG_RESTRICT out'])})")


class SimdPrinter(CPrinter):
    """The C printer with vector calls: ``name(args)`` → ``kg_v<name>(args)``, constant
    arguments broadcast with ``kg_vset``; ``sign`` → ``kg_vsign``."""

    _ns = "kg_v"

    def _vector(self, expr: sp.Expr) -> str:
        """An argument as a vector: a constant printed as a scalar, broadcast once."""
        if expr.free_symbols:
            return self._print(expr)
        return f"kg_vset({C_PRINTER.doprint(expr)})"

    def _print_math_func(self, expr: sp.Expr, nest: bool = False, known=None) -> str:
        name = known or self.known_functions[type(expr).__name__]
        if not isinstance(name, str):
            raise NotImplementedError(f"no SIMD printer for {type(expr).__name__}")
        args = list(expr.args)
        if nest and len(args) > 2:   # Max/Min: fmax(a, fmax(b, c))
            return f"kg_v{name}({self._vector(args[0])}, {self._vector(expr.func(*args[1:]))})"
        return f"kg_v{name}({', '.join(self._vector(a) for a in args)})"

    def _print_sin(self, expr: sp.sin) -> str:
        return f"kg_vsin({self._vector(expr.args[0])})"

    def _print_cos(self, expr: sp.cos) -> str:
        return f"kg_vcos({self._vector(expr.args[0])})"

    def _print_sign(self, expr: sp.sign) -> str:
        return f"kg_vsign({self._vector(expr.args[0])})"

    def _print_Abs(self, expr: sp.Abs) -> str:
        return f"kg_vfabs({self._vector(expr.args[0])})"

    def _print_Pow(self, expr: sp.Pow) -> str:
        exponent = expr.exp
        if exponent.is_Integer and 0 < abs(int(exponent)) <= _MAX_PRODUCT:
            return super()._print_Pow(expr)   # products, as the scalar code
        if exponent == sp.Rational(1, 2):
            return f"kg_vsqrt({self._vector(expr.base)})"
        if exponent == sp.Rational(-1, 2):
            return f"1.0/kg_vsqrt({self._vector(expr.base)})"
        return f"kg_vpow({self._vector(expr.base)}, {self._vector(exponent)})"


for _name in ("Sqrt exp exp2 expm1 log log10 log2 log1p Cbrt hypot tan asin acos atan atan2 "
              "sinh cosh tanh asinh acosh atanh erf erfc Max Min").split():
    setattr(SimdPrinter, f"_print_{_name}", SimdPrinter._print_math_func)
SimdPrinter._print_Max = lambda self, expr: self._print_math_func(expr, nest=True)
SimdPrinter._print_Min = lambda self, expr: self._print_math_func(expr, nest=True)


#: One printer for every function (memoised: shared definitions are printed once), the
#: scalar C's arithmetic in the scalar C's term order (its text reused where it has no
#: call: the C is printed first); other nodes go to SimdPrinter.
_PRINTER = StraightLinePrinter(SimdPrinter(), c_trig=True, trig=("kg_vsin", "kg_vcos"),
                               broadcast="kg_vset", reuse=C_PRINTER)


def _value(expr: sp.Expr) -> str:
    """An expression as a vector: constants (no symbol) broadcast."""
    return _PRINTER.value(expr)


def simd_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (manifest entry ``signature``) as a SIMD function body;
    ``extra["signature"]`` is its C signature (:func:`simd_signature`)."""
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for e in program.output[1]))
    unpack = tuple(
        f"const {VECTOR} {symbol.name} = {arg.name}[{k}];"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    ) + tuple(f"(void) {arg.name};" for arg, symbols in program.inputs
              if not used.intersection(symbols))
    body = statements(program.assignments, _value, VECTOR,
                      "kg_vsincos")
    store = tuple(zero_runs("out", program.output[1], _value))
    size = program.operations + len(program.output[1])
    sig = simd_signature(signature)
    flavour = Flavour(VECTOR, f"{signature.c_name}_simd", parameter_list(sig),
                      (*(a.name for a, _ in program.inputs), "out"))
    return chunked(Printed(signature, unpack, body, store, extra={"signature": sig}), size,
                   flavour)
