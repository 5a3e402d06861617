"""JAX backend printer: each program as a pure ``jax.numpy`` function body.

The same statements as the numpy module's (:mod:`codegen.emit.backends.numpy.printer`):
one assignment per statement of the straight line, read from the inputs' last axis
(``q1 = q[..., 0]``), so leading batch axes broadcast. Instead of stores into ``out``,
each output is built by a helper of the module, ``_kg_stack`` for a matrix, ``_kg_set``
for a vector (its entries broadcast to the batch shape, stacked or set one by one on a
last axis, reshaped to batch + its shape; the template says why two), and returned. A :class:`Solve`
epilogue is the numpy module's row sweeps written functionally: each row of B is a
variable, each sweep step a new value of it, the rows stacked again at the end (no
in-place update, so ``jax.jit``, ``jax.vmap`` and ``jax.grad`` go through it).

Every :data:`~codegen.emit.backends.jax.fusion.EVERY` assignments, the values still
needed later pass through the module's ``_kg_barrier`` (:mod:`.fusion`: XLA's CPU
compiler would otherwise evaluate each shared subexpression once per kernel that
reads it).
"""

from __future__ import annotations

from sympy.printing.numpy import JaxPrinter as _SympyJaxPrinter

from codegen.emit.array_programs import functional_store, unpack_and_body
from codegen.emit.backends.jax.fusion import EVERY, cuts
from codegen.emit.context import Printed
from codegen.emit.program import Program
from codegen.manifest import Function
from codegen.printers import ArrayRules, StraightLinePrinter

__all__ = ["PRINTER", "JaxPrinter", "jax_function", "with_barriers"]


class JaxPrinter(ArrayRules, _SympyJaxPrinter):
    """SymPy's ``jax.numpy`` printer with the numpy backend's rules: unrolled integer
    powers, an integer of :data:`~codegen.printers.C_EXACT_INTEGER` or more in magnitude
    written as the float nearest it."""


#: One printer for every function: shared definitions are printed once.
PRINTER = StraightLinePrinter(JaxPrinter({"fully_qualified_modules": True}), c_trig=False)


def jax_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a JAX function body:
    ``unpack`` reads the inputs, ``body`` is the straight line, ``store`` builds the
    outputs (``_kg_o0``, ...) and returns them. The body reads ``_kg_batch`` (the
    inputs' broadcast batch shape) and ``_kg_dtype`` (their dtype), set by the
    template."""
    printer = PRINTER
    unpack, body = unpack_and_body(program, printer.doprint)
    body = with_barriers(program, body)
    store = functional_store(
        program, printer.doprint,
        # see the template for the two helpers
        lambda shape, entries: (f"{'_kg_stack' if len(shape) > 1 else '_kg_set'}"
                                f"(({entries}), _kg_batch, _kg_dtype)"),
        column=lambda e: f"jax.numpy.asarray({e})[..., None]",
        concatenate="jax.numpy.concatenate", stack="jax.numpy.stack")
    return Printed(signature, unpack, body, store)


def with_barriers(program: Program, body: tuple[str, ...], every: int = EVERY
                  ) -> tuple[str, ...]:
    """``body`` (one line per assignment of ``program``) with the line
    ``a, b, = _kg_barrier(a, b, )`` after each cut of :func:`.fusion.cuts` (one every
    ``every`` assignments)."""
    found = cuts(program, every)
    lines = []
    for k, line in enumerate(body):
        lines.append(line)
        if k in found:
            names = "".join(f"{s.name}, " for s in found[k])
            lines.append(f"{names}= _kg_barrier({names})")
    return tuple(lines)

