"""What the Python array backends (numpy, JAX, PyTorch) print alike from a program.

- :func:`unpack_and_body`: the inputs read from their last axis (``q1 = q[..., 0]``, only
  the symbols the program uses), so that leading batch axes broadcast, and one
  assignment per statement of the straight line;
- :func:`functional_store`: the outputs as new arrays (``_kg_o<j>``, built by the
  backend's helper call, reshaped to batch + their shape), the solves, the return;
- :func:`jacobian_sources`: which generated function gives the Jacobian of a function
  in each of its inputs (its ``<name>_derivatives``, and :data:`MORE`), for the
  backends that attach the analytic derivatives to their autodiff;
- :func:`functional_solve`: a :class:`~codegen.emit.program.Solve` epilogue without an
  in-place update (JAX's arrays are immutable, PyTorch's autograd refuses in-place
  updates of what it differentiates): B (the targets side by side, n rows) as n row
  variables, swept by :meth:`~codegen.emit.program.Solve.steps` by reassigning them,
  then each target ``scale · x``'s columns, a new array. The backend names its array calls.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from codegen.emit.program import Program, RowSolve, Solve
from codegen.manifest import Function, Manifest

__all__ = ["MORE", "arguments", "functional_solve", "functional_store", "jacobian_sources",
           "unpack_and_body"]

#: Jacobians a function's derivatives leave out, by function and input: the function
#: (one output, inputs among the function's) that is that Jacobian.
MORE = {"inverse_dynamics": {"qdd": "mass_matrix"}}


def unpack_and_body(program: Program, value: Callable[[object], str]
                    ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The unpacking lines of ``program``'s inputs and its assignments, printed by
    ``value``."""
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for _, out in program.outputs for e in out),
                       *(e.free_symbols for s in program.solves for e in s.exprs))
    unpack = tuple(
        f"{symbol.name} = {arg.name}[..., {k}]"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    )
    body = tuple(f"{symbol.name} = {value(expr)}" for symbol, expr in program.assignments)
    return unpack, body


def functional_store(program: Program, value: Callable[[object], str],
                     build: Callable[[tuple[int, ...], str], str], **calls: Any) -> tuple[str, ...]:
    """The lines that build ``program``'s outputs and return them: output j is
    ``build(shape, entries)`` (``entries`` its printed entries, "a, b, "), reshaped to
    ``_kg_batch`` + its shape; then each solve (:func:`functional_solve` with the
    backend's ``calls``); then the return (a tuple for several outputs)."""
    store = []
    for j, (arg, exprs) in enumerate(program.outputs):
        entries = "".join(f"{value(e) if e != 0 else '0.0'}, " for e in exprs)
        store.append(f"_kg_o{j} = {build(tuple(arg.shape), entries)}"
                     f".reshape(_kg_batch + {tuple(arg.shape)!r})")
    for solve in program.solves:
        store += functional_solve(program, solve, value, **calls)
    outputs = ", ".join(f"_kg_o{j}" for j in range(len(program.outputs)))
    store.append(f"return {outputs}" if len(program.outputs) == 1 else f"return ({outputs}, )")
    return tuple(store)


def functional_solve(program: Program, solve: Solve | RowSolve,
                     value: Callable[[object], str], *, column: Callable[[str], str],
                     concatenate: str, stack: str) -> list[str]:
    """The lines of ``solve`` on the outputs ``_kg_o<t>`` (see the module docstring).
    ``column(text)`` makes a scalar expression a (..., 1) array of the function's kind;
    ``concatenate`` and ``stack`` are the backend's calls, each taking the axis as its
    second argument (``jax.numpy.concatenate``, ``torch.cat``)."""
    n, split = solve.rows, solve.split
    blocks = program.solve_blocks(solve)

    def block(t: int, b: int | None, w: int) -> str:
        top = f"_kg_o{t}.reshape(_kg_batch + ({split}, {w}))"
        if b is None:
            return top
        return f"{concatenate}(({top}, _kg_o{b}.reshape(_kg_batch + ({n - split}, {w}))), -2)"

    parts = "".join(f"{block(t, b, w)}, " for t, b, w in blocks)
    lines = [f"_kg_b = {concatenate}(({parts}), -1)"]
    lines += [f"_kg_r{i} = _kg_b[..., {i}, :]" for i in range(n)]
    lines += [f"_kg_r{i} = _kg_r{i} * {column(value(f))}" if k is None
              else f"_kg_r{i} = _kg_r{i} - {column(value(f))} * _kg_r{k}"
              for i, k, f in solve.steps()]
    rows = "".join(f"_kg_r{i}, " for i in range(n))
    lines.append(f"_kg_x = {stack}(({rows}), -2)")
    start = 0
    scale = float(solve.scale)
    for t, b, w in blocks:
        shape = tuple(program.outputs[t][0].shape)
        if b is None:
            lines.append(f"_kg_o{t} = ({scale!r} * _kg_x[..., {start}:{start + w}])"
                         f".reshape(_kg_batch + {shape!r})")
        else:
            lines += [f"_kg_o{t} = ({scale!r} * _kg_x[..., :{split}, {start}:{start + w}])"
                      f".reshape(_kg_batch + {shape!r})",
                      f"_kg_o{b} = ({scale!r} * _kg_x[..., {split}:, {start}:{start + w}])"
                      f".reshape(_kg_batch + {tuple(program.outputs[b][0].shape)!r})"]
        start += w
    return lines


def arguments(man: Manifest, f: Function) -> tuple[str, ...]:
    """The arguments of ``f``'s inner function: its inputs, ``p`` among them only when
    the package has runtime parameters (as the public function builds it)."""
    if f.has_params and not man.parameters:
        return tuple(a.name for a in f.positional)
    return f.input_names


def jacobian_sources(man: Manifest, f: Function) -> dict[str, tuple[str, int | None]]:
    """The inputs of ``f`` whose Jacobian the package generates: input → (function,
    output index; None for a function of one output). Empty when the package has no
    ``<f>_derivatives`` or ``f`` is not a function to a vector."""
    by_name = {g.name: g for g in man.functions}
    args = arguments(man, f)
    derivatives = by_name.get(f"{f.name}_derivatives")
    if derivatives is None or f.more_outputs or len(f.output.shape) != 1:
        return {}
    n = f.output.size

    def fits(g: Function, k: int, x: str) -> bool:
        return (set(arguments(man, g)) <= set(args)
                and g.outputs[k].shape == (n, f.input(x).size))

    sources: dict[str, tuple[str, int | None]] = {}
    for k, o in enumerate(derivatives.outputs):
        for x in args:
            if o.name == f"d{f.output.name}_d{x}" and fits(derivatives, k, x):
                sources[x] = (derivatives.name, k if derivatives.more_outputs else None)
    for x, name in MORE.get(f.name, {}).items():
        g = by_name.get(name)
        if x in args and x not in sources and g is not None and not g.more_outputs \
                and fits(g, 0, x):
            sources[x] = (name, None)
    return sources
