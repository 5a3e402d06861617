"""numpy backend: a pure-Python module with the same functions as the compiled C.

Every function accepts a leading batch shape on any input (broadcast together) and
evaluates elementwise; it is also the fallback when no C compiler is available.
"""

from __future__ import annotations

from codegen.emit.array_programs import unpack_and_body
from codegen.emit.context import Printed
from codegen.emit.program import Program, Solve
from codegen.manifest import Function
from codegen.printers import NumpyPrinter, StraightLinePrinter


def _index(shape: tuple[int, ...], k: int) -> str:
    if len(shape) == 1:
        return f"..., {k}"
    return f"..., {k // shape[1]}, {k % shape[1]}"


#: One printer for every function: shared definitions are printed once.
PRINTER = StraightLinePrinter(NumpyPrinter({"fully_qualified_modules": True}), c_trig=False)


def py_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a numpy function body."""
    printer = PRINTER
    unpack, body = unpack_and_body(program, printer.doprint)
    several = len(program.outputs) > 1
    store = tuple(f"out{f'[{j}]' if several else ''}[{_index(arg.shape, k)}] = "
                  f"{printer.doprint(expr)}"
                  for j, (arg, exprs) in enumerate(program.outputs)
                  for k, expr in enumerate(exprs) if expr != 0)
    for solve in program.solves:
        store += _solve_lines(program, solve, printer.doprint)
    return Printed(signature, unpack, body, store)


def _solve_lines(program: Program, solve: Solve, value) -> tuple[str, ...]:
    """A :class:`Solve` epilogue: B (the targets, side by side) swept row by row on the
    batch (:meth:`Solve.steps`), then each target ``scale · x``'s columns."""
    n = len(solve.inv_d)

    def column(expr) -> str:
        return f"numpy.asarray({value(expr)})[..., None]"

    lines = [f"_kg_b = numpy.concatenate(({''.join(f'out[{t}], ' for t in solve.targets)}),"
             " axis=-1)"]
    lines += [f"_kg_b[..., {i}, :] *= {column(f)}" if k is None
              else f"_kg_b[..., {i}, :] -= {column(f)} * _kg_b[..., {k}, :]"
              for i, k, f in solve.steps()]
    start = 0
    for t in solve.targets:
        width = program.outputs[t][0].size // n
        lines.append(f"out[{t}][...] = {float(solve.scale)!r} * "
                     f"_kg_b[..., {start}:{start + width}]")
        start += width
    return tuple(lines)
