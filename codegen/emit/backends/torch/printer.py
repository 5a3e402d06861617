"""PyTorch backend printer: each program as a pure ``torch`` function body.

The same statements as the numpy module's (:mod:`codegen.emit.backends.numpy.printer`):
one assignment per statement of the straight line, read from the inputs' last axis
(``q1 = q[..., 0]``), so leading batch axes broadcast. Instead of stores into ``out``,
each output is built by the module's helper ``_kg_stack`` (its entries made tensors of
the dtype and device, broadcast to the batch shape, stacked on a last axis, reshaped to
batch + its shape) and returned. A :class:`Solve` epilogue is the numpy module's row
sweeps written functionally: each row of B is a variable, each sweep step a new value of
it, the rows stacked again at the end (no in-place operation, so autograd goes through
it).
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.pytorch import TorchPrinter as _SympyTorchPrinter

from codegen.emit.array_programs import functional_store, unpack_and_body
from codegen.emit.context import Printed
from codegen.emit.program import Program
from codegen.manifest import Function
from codegen.printers import ArrayRules, StraightLinePrinter

__all__ = ["PRINTER", "TorchPrinter", "torch_function"]


class TorchPrinter(ArrayRules, _SympyTorchPrinter):
    """SymPy's ``torch`` printer with the numpy backend's rules (unrolled integer powers,
    an integer of :data:`~codegen.printers.C_EXACT_INTEGER` or more in magnitude written
    as the float nearest it), and two of its own: a call on constants only (``sqrt(2)``)
    is the float nearest it (``torch.sqrt`` takes tensors only), and ``Min``/``Max`` are
    ``torch.minimum``/``torch.maximum`` of tensors of the function's dtype and device."""

    def _print(self, expr, **kwargs) -> str:
        if (isinstance(expr, sp.Expr) and not expr.is_Atom and not expr.free_symbols
                and not expr.is_Rational):
            return repr(float(expr))
        return super()._print(expr, **kwargs)

    def _pairwise(self, name: str, args) -> str:
        printed = [f"_kg_tensor({self._print(a)}, _kg_dtype, _kg_device)" for a in args]
        text = printed[0]
        for other in printed[1:]:
            text = f"torch.{name}({text}, {other})"
        return text

    def _print_Min(self, expr) -> str:
        return self._pairwise("minimum", expr.args)

    def _print_Max(self, expr) -> str:
        return self._pairwise("maximum", expr.args)


#: One printer for every function: shared definitions are printed once.
PRINTER = StraightLinePrinter(TorchPrinter({"fully_qualified_modules": True}), c_trig=False)


def torch_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a torch function
    body: ``unpack`` reads the inputs, ``body`` is the straight line, ``store`` builds
    the outputs (``_kg_o0``, ...) and returns them. The body reads ``_kg_batch`` (the
    inputs' broadcast batch shape), ``_kg_dtype`` and ``_kg_device`` (theirs), set by
    the template."""
    printer = PRINTER
    unpack, body = unpack_and_body(program, printer.doprint)
    store = functional_store(
        program, printer.doprint,
        lambda shape, entries: f"_kg_stack(({entries}), _kg_batch, _kg_dtype, _kg_device)",
        column=lambda e: f"_kg_tensor({e}, _kg_dtype, _kg_device)[..., None]",
        concatenate="torch.cat", stack="torch.stack")
    return Printed(signature, unpack, body, store)

