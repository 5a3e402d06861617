"""numpy backend: a pure-Python module with the same functions as the compiled C.

Every function accepts a leading batch shape on any input (broadcast together) and
evaluates elementwise; it is also the fallback when no C compiler is available.
"""

from __future__ import annotations

from codegen.emit.context import Printed
from codegen.emit.printers import NumpyPrinter, StraightLinePrinter
from codegen.emit.program import Program
from codegen.manifest import Function


def _index(shape: tuple[int, ...], k: int) -> str:
    if len(shape) == 1:
        return f"..., {k}"
    return f"..., {k // shape[1]}, {k % shape[1]}"


#: One printer for every function: shared definitions are printed once.
_PRINTER = StraightLinePrinter(NumpyPrinter({"fully_qualified_modules": True}), c_trig=False)


def py_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a numpy function body."""
    printer = _PRINTER
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for _, out in program.outputs for e in out))
    unpack = tuple(
        f"{symbol.name} = {arg.name}[..., {k}]"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    )
    body = tuple(f"{symbol.name} = {printer.doprint(expr)}" for symbol, expr in program.assignments)
    several = len(program.outputs) > 1
    store = tuple(f"out{f'[{j}]' if several else ''}[{_index(arg.shape, k)}] = "
                  f"{printer.doprint(expr)}"
                  for j, (arg, exprs) in enumerate(program.outputs)
                  for k, expr in enumerate(exprs) if expr != 0)
    return Printed(signature, unpack, body, store)
