"""The PyTorch backend's files of one package (:func:`write`): ``<robot>_torch.py``
(``templates/torch_module.py.j2`` of this folder), no runtime file.

Where the package has a function's analytic derivatives (``<name>_derivatives``, whose
outputs are named ``d<output>_d<input>``: ``inverse_dynamics_derivatives``,
``forward_dynamics_derivatives``), the function is a ``torch.autograd.Function`` whose
backward is the vector-Jacobian product with the generated derivatives in those inputs
(:func:`vjp_sources`); inverse dynamics' Jacobian in qdd is the mass matrix
(:data:`MORE`). A call where another input (the runtime parameters) requires a gradient
runs the plain straight line instead, differentiated by autograd.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from codegen.emit.backends.torch.printer import PRINTER, torch_function
from codegen.emit.context import Context
from codegen.emit.emission import Emission, write_files
from codegen.manifest import Function, Manifest
from codegen.templating import render

__all__ = ["FOLDER", "MORE", "PRINTER", "TEMPLATES", "files", "vjp_sources", "write"]

#: The templates it renders, in :data:`FOLDER`.
TEMPLATES = ("torch_module.py.j2",)
FOLDER = Path(__file__).resolve().parent / "templates"
#: Jacobians a function's derivatives leave out, by function and input: the function
#: (one output, inputs among the function's) that is that Jacobian.
MORE = {"inverse_dynamics": {"qdd": "mass_matrix"}}


def write(emission: Emission, folder: Path) -> None:
    """Write the PyTorch backend's files of ``emission``'s package into ``folder``."""
    write_files(folder, files(emission))


def files(emission: Emission) -> dict[str, str]:
    """The PyTorch backend's files, by name."""
    man, programs = emission.manifest, emission.programs
    by_name = {g.name: g for g in man.functions}
    printed = []
    for sig, prog in zip(man.functions, programs, strict=True):
        sources = vjp_sources(man, sig)
        p = torch_function(sig, prog)
        vjp = tuple(
            {"input": x, "index": args_index, "source": s, "k": k,
             "source_args": arguments(man, by_name[s])}
            for args_index, x in enumerate(arguments(man, sig))
            if x in sources
            for s, k in (sources[x],))
        printed.append(replace(p, extra={"args": arguments(man, sig), "vjp": vjp,
                                         "covered": tuple(sources)}))
    spec = Context(man, tuple(printed))
    return {f"{man.robot}_torch.py": render(TEMPLATES[0], spec, FOLDER)}


def arguments(man: Manifest, f: Function) -> tuple[str, ...]:
    """The arguments of ``f``'s inner function: its inputs, ``p`` among them only when
    the package has runtime parameters (as the public function builds it)."""
    if f.has_params and not man.parameters:
        return tuple(a.name for a in f.positional)
    return f.input_names


def vjp_sources(man: Manifest, f: Function) -> dict[str, tuple[str, int | None]]:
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
