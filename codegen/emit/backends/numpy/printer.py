"""numpy backend: a pure-Python module with the same functions as the compiled C.

Every function accepts a leading batch shape on any input (broadcast together) and
evaluates elementwise; it is also the fallback when no C compiler is available.
"""

from __future__ import annotations

from codegen.emit.array_programs import unpack_and_body
from codegen.emit.context import Printed
from codegen.emit.program import Program, RowSolve, Solve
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


def _solve_lines(program: Program, solve: Solve | RowSolve, value) -> tuple[str, ...]:
    """A :class:`Solve` (or :class:`RowSolve`) epilogue: B (the targets side by side,
    each with the output below it) swept row by row on the batch (``solve.steps()``),
    then each target's (and the one below's) ``scale · x`` columns."""
    split = solve.split

    def column(expr) -> str:
        return f"numpy.asarray({value(expr)})[..., None]"

    def block(t: int, b: int | None) -> str:
        return f"out[{t}]" if b is None else f"numpy.concatenate((out[{t}], out[{b}]), axis=-2)"

    blocks = program.solve_blocks(solve)
    lines = [f"_kg_b = numpy.concatenate(({''.join(f'{block(t, b)}, ' for t, b, _ in blocks)}),"
             " axis=-1)"]
    lines += [f"_kg_b[..., {i}, :] *= {column(f)}" if k is None
              else f"_kg_b[..., {i}, :] -= {column(f)} * _kg_b[..., {k}, :]"
              for i, k, f in solve.steps()]
    start = 0
    for t, b, width in blocks:
        columns = f"{start}:{start + width}"
        if b is None:
            lines.append(f"out[{t}][...] = {float(solve.scale)!r} * _kg_b[..., {columns}]")
        else:
            lines += [f"out[{t}][...] = {float(solve.scale)!r} * _kg_b[..., :{split}, {columns}]",
                      f"out[{b}][...] = {float(solve.scale)!r} * _kg_b[..., {split}:, {columns}]"]
        start += width
    return tuple(lines)
