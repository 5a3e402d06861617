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
    and, with a vector type, the SIMD backend); in the scalar C, two or more such pairs
    become one ``kg_sincos_n`` call (:func:`_sincos_batch`), which the compiler runs on
    SIMD lanes: general7's M 6 % faster, bitwise the same results."""
    trig: dict[sp.Expr, dict[str, sp.Symbol]] = {}
    for symbol, expr in assignments:
        if isinstance(expr, (sp.sin, sp.cos)):
            trig.setdefault(expr.args[0], {})[type(expr).__name__] = symbol
    lines, done = [], set()
    # the scalar C: the sincos of two or more arguments in one kg_sincos_n call
    batched, at = _sincos_batch(assignments, trig) if real == "double" else ([], -1)
    done.update(batched)
    for k, (symbol, expr) in enumerate(assignments):
        if k == at:
            lines.extend(_batch_lines(batched, trig, value))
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
    if at == len(assignments):
        lines.extend(_batch_lines(batched, trig, value))
    return tuple(lines)


def _sincos_batch(assignments, trig) -> tuple[list[sp.Expr], int]:
    """The arguments whose sin and cos one ``kg_sincos_n`` call computes, and the index of
    the assignment it stands before: the first that uses one of their sines or cosines,
    every argument defined before it (at least two arguments, else none)."""
    defined = {symbol: k for k, (symbol, _) in enumerate(assignments)}
    args = [a for a, pair in trig.items() if len(pair) == 2]
    while True:
        outputs = {pair[f] for a in args for pair in [trig[a]] for f in ("sin", "cos")}
        first = next((k for k, (symbol, expr) in enumerate(assignments)
                      if symbol not in outputs and expr.free_symbols & outputs),
                     len(assignments))
        kept = [a for a in args if all(defined.get(s, -1) < first for s in a.free_symbols)]
        if kept == args:
            break
        args = kept
    return (args, first) if len(args) >= 2 else ([], -1)


def _batch_lines(args, trig, value) -> list[str]:
    """One ``kg_sincos_n`` over ``args`` (its loop runs on SIMD lanes), then the sines and
    cosines by their symbols."""
    n = len(args)
    lines = [f"double kg_trig_x[{n}], kg_trig_s[{n}], kg_trig_c[{n}];"]
    lines += [f"kg_trig_x[{k}] = {value(a)};" for k, a in enumerate(args)]
    lines.append(f"kg_sincos_n({n}, kg_trig_x, kg_trig_s, kg_trig_c);")
    for k, a in enumerate(args):
        lines.append(f"const double {trig[a]['sin'].name} = kg_trig_s[{k}];")
        lines.append(f"const double {trig[a]['cos'].name} = kg_trig_c[{k}];")
    return lines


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
