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
"""

from __future__ import annotations

from sympy.printing.numpy import JaxPrinter as _SympyJaxPrinter

from codegen.emit.context import Printed
from codegen.emit.program import Program, Solve
from codegen.manifest import Function
from codegen.printers import C_EXACT_INTEGER, StraightLinePrinter, _power_as_product

__all__ = ["PRINTER", "JaxPrinter", "jax_function"]


class JaxPrinter(_SympyJaxPrinter):
    """SymPy's ``jax.numpy`` printer with the numpy backend's rules: unrolled integer
    powers, an integer of :data:`~codegen.printers.C_EXACT_INTEGER` or more in magnitude
    written as the float nearest it."""

    def _print_Integer(self, expr) -> str:
        if abs(int(expr)) < C_EXACT_INTEGER:
            return super()._print_Integer(expr)
        return repr(float(int(expr)))

    def _print_Pow(self, expr, rational: bool = False) -> str:
        printed = _power_as_product(self, expr)
        if printed is not None:
            return printed
        return super()._print_Pow(expr, rational=rational)


#: One printer for every function: shared definitions are printed once.
PRINTER = StraightLinePrinter(JaxPrinter({"fully_qualified_modules": True}), c_trig=False)


def jax_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a JAX function body:
    ``unpack`` reads the inputs, ``body`` is the straight line, ``store`` builds the
    outputs (``_kg_o0``, ...) and returns them. The body reads ``_kg_batch`` (the
    inputs' broadcast batch shape) and ``_kg_dtype`` (their dtype), set by the
    template."""
    printer = PRINTER
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for _, out in program.outputs for e in out),
                       *(e.free_symbols for s in program.solves for e in s.exprs))
    unpack = tuple(
        f"{symbol.name} = {arg.name}[..., {k}]"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    )
    body = tuple(f"{symbol.name} = {printer.doprint(expr)}" for symbol, expr in program.assignments)
    store = []
    for j, (arg, exprs) in enumerate(program.outputs):
        entries = "".join(f"{printer.doprint(e) if e != 0 else '0.0'}, " for e in exprs)
        helper = "_kg_stack" if len(arg.shape) > 1 else "_kg_set"   # see the template
        store.append(f"_kg_o{j} = {helper}(({entries}), _kg_batch, _kg_dtype)"
                     f".reshape(_kg_batch + {tuple(arg.shape)!r})")
    for solve in program.solves:
        store += _solve_lines(program, solve, printer.doprint)
    outputs = ", ".join(f"_kg_o{j}" for j in range(len(program.outputs)))
    store.append(f"return {outputs}" if len(program.outputs) == 1 else f"return ({outputs}, )")
    return Printed(signature, unpack, body, tuple(store))


def _solve_lines(program: Program, solve: Solve, value) -> list[str]:
    """A :class:`Solve` epilogue, functionally: B (the targets side by side, n rows) as
    n row variables, L y = B, z = D⁻¹ y, Lᵀ x = z by reassigning them, then each target
    ``scale · x``'s columns (a new array)."""
    n = len(solve.inv_d)
    lower = iter(solve.lower)
    factor = {(i, k): value(next(lower)) for i in range(n) for k in range(i)}

    def column(expr: str) -> str:
        return f"jax.numpy.asarray({expr})[..., None]"

    widths = [program.outputs[t][0].size // n for t in solve.targets]
    parts = "".join(f"_kg_o{t}.reshape(_kg_batch + ({n}, {w})), "
                    for t, w in zip(solve.targets, widths, strict=True))
    lines = [f"_kg_b = jax.numpy.concatenate(({parts}), axis=-1)"]
    lines += [f"_kg_r{i} = _kg_b[..., {i}, :]" for i in range(n)]
    lines += [f"_kg_r{i} = _kg_r{i} - {column(factor[i, k])} * _kg_r{k}"
              for i in range(n) for k in range(i)]
    for i in reversed(range(n)):
        lines.append(f"_kg_r{i} = _kg_r{i} * {column(value(solve.inv_d[i]))}")
        lines += [f"_kg_r{i} = _kg_r{i} - {column(factor[k, i])} * _kg_r{k}"
                  for k in range(i + 1, n)]
    rows = "".join(f"_kg_r{i}, " for i in range(n))
    lines.append(f"_kg_x = jax.numpy.stack(({rows}), axis=-2)")
    start = 0
    for t, w in zip(solve.targets, widths, strict=True):
        shape = tuple(program.outputs[t][0].shape)
        lines.append(f"_kg_o{t} = ({float(solve.scale)!r} * _kg_x[..., {start}:{start + w}])"
                     f".reshape(_kg_batch + {shape!r})")
        start += w
    return lines
