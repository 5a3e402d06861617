"""C99 backend: one ``<robot>.c`` and ``<robot>.h`` per robot, from Jinja templates.

Each function is ``void <robot>_<name>(const double *in..., double *out)``: flat
row-major arrays, no heap, no static state (re-entrant), ``-std=c99 -pedantic`` clean;
the header also compiles as C++11..20 (``KG_RESTRICT``, ``extern "C"``, from the plain
``kg_common.h``). The sine and cosine of one argument are computed together by the
branch-free ``kg_sincos`` of the plain ``templates/c/kg_sincos.h``; the tanh of the
inputs (smooth friction) together on vectors, in stages spread among the statements
(:mod:`codegen.emit.tanh_batch`).
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp

from codegen.emit.context import Printed
from codegen.emit.printers import CPrinter, StraightLinePrinter
from codegen.emit.program import Program
from codegen.emit.tanh_batch import batch_tanh, interleave
from codegen.manifest import Function

#: One printer for every function: shared definitions are printed once.
_PRINTER = StraightLinePrinter(CPrinter(), c_trig=True)


def statements(assignments, value: Callable[[sp.Expr], str], real: str = "double",
               sincos: str = "kg_sincos") -> tuple[str, ...]:
    """``const <real> x = value(expr);`` per assignment; a ``sin(a)`` and a ``cos(a)`` of the
    same argument become one ``sincos`` call where the first of them stood (the scalar C
    and, with a vector type, the SIMD backend)."""
    trig: dict[sp.Expr, dict[str, sp.Symbol]] = {}
    for symbol, expr in assignments:
        if isinstance(expr, (sp.sin, sp.cos)):
            trig.setdefault(expr.args[0], {})[type(expr).__name__] = symbol
    lines, done = [], set()
    for symbol, expr in assignments:
        if isinstance(expr, (sp.sin, sp.cos)):
            arg = expr.args[0]
            pair = trig[arg]
            if len(pair) == 2:
                if arg not in done:
                    done.add(arg)
                    sin, cos = pair["sin"].name, pair["cos"].name
                    lines.append(f"{real} {sin}, {cos};")
                    lines.append(f"{sincos}({value(arg)}, &{sin}, &{cos});")
                continue
        lines.append(f"const {real} {symbol.name} = {value(expr)};")
    return tuple(lines)


def c_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a C function body."""
    printer = _PRINTER
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for _, out in program.outputs for e in out))
    unpack = tuple(
        f"const double {symbol.name} = {arg.name}[{k}];"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    ) + tuple(f"(void) {arg.name};" for arg, symbols in program.inputs
              if not used.intersection(symbols))
    program, tanh_stages = batch_tanh(program, printer.doprint)   # after `used`: args stay
    body = interleave(tanh_stages, statements(program.assignments, printer.doprint))
    targets = [arg.name for arg, _ in program.outputs] if program.more_outputs else ["out"]
    store = tuple(f"{target}[{k}] = {printer.doprint(expr)};"  # as Function.output_names
                  for target, (_, exprs) in zip(targets, program.outputs, strict=True)
                  for k, expr in enumerate(exprs))
    return Printed(signature, unpack, body, store)
