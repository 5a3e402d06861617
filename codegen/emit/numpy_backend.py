"""numpy backend: a pure-Python module with the same functions as the compiled C.

Every function accepts a leading batch shape on any input (broadcast together) and
evaluates elementwise; it is also the fallback when no C compiler is available.
"""

from __future__ import annotations

from dataclasses import dataclass

from codegen.emit.printers import NumpyPrinter
from codegen.emit.program import Program


@dataclass(frozen=True)
class PyFunction:
    """What the Python templates need of one function."""

    name: str
    doc: str
    inputs: tuple[tuple[str, int, str], ...]
    output: tuple[str, tuple[int, ...]]
    operations: int
    unpack: tuple[str, ...]
    body: tuple[str, ...]
    store: tuple[str, ...]

    @property
    def positional(self) -> tuple[str, ...]:
        return tuple(name for name, _, _ in self.inputs if name != "p")

    @property
    def has_params(self) -> bool:
        return any(name == "p" for name, _, _ in self.inputs)


def _index(shape: tuple[int, ...], k: int) -> str:
    if len(shape) == 1:
        return f"..., {k}"
    return f"..., {k // shape[1]}, {k % shape[1]}"


def py_function(program: Program) -> PyFunction:
    """Print ``program`` as the statements of a numpy function body."""
    printer = NumpyPrinter({"fully_qualified_modules": True})
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for e in program.output[1]))
    unpack = tuple(
        f"{symbol} = {arg.name}[..., {k}]"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    )
    body = tuple(f"{symbol} = {printer.doprint(expr)}" for symbol, expr in program.assignments)
    out_arg, exprs = program.output
    store = tuple(f"out[{_index(out_arg.shape, k)}] = {printer.doprint(expr)}"
                  for k, expr in enumerate(exprs) if expr != 0)
    return PyFunction(
        name=program.name,
        doc=program.doc,
        inputs=tuple((arg.name, arg.size, arg.doc) for arg, _ in program.inputs),
        output=(out_arg.name, out_arg.shape),
        operations=program.operations,
        unpack=unpack,
        body=body,
        store=store,
    )
