"""The PyTorch backend's files of one package (:func:`write`): ``<robot>_torch.py``
(``templates/torch_module.py.j2`` of this folder), no runtime file.

Where the package has a function's analytic derivatives (``<name>_derivatives``, whose
outputs are named ``d<output>_d<input>``: ``inverse_dynamics_derivatives``,
``forward_dynamics_derivatives``), the function is a ``torch.autograd.Function`` whose
backward is the vector-Jacobian product with the generated derivatives in those inputs
(:func:`codegen.emit.array_programs.jacobian_sources`; inverse dynamics' Jacobian in
qdd is the mass matrix). A call where another input (the runtime parameters) requires a
gradient runs the plain straight line instead, differentiated by autograd.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from codegen.emit.array_programs import arguments, jacobian_sources
from codegen.emit.backends.torch.printer import PRINTER, torch_function
from codegen.emit.context import Context
from codegen.emit.emission import Emission, write_files
from codegen.templating import render

__all__ = ["FOLDER", "PRINTER", "TEMPLATES", "files", "write"]

#: The templates it renders, in :data:`FOLDER`.
TEMPLATES = ("torch_module.py.j2",)
FOLDER = Path(__file__).resolve().parent / "templates"


def write(emission: Emission, folder: Path) -> None:
    """Write the PyTorch backend's files of ``emission``'s package into ``folder``."""
    write_files(folder, files(emission))


def files(emission: Emission) -> dict[str, str]:
    """The PyTorch backend's files, by name."""
    man, programs = emission.manifest, emission.programs
    by_name = {g.name: g for g in man.functions}
    printed = []
    for sig, prog in zip(man.functions, programs, strict=True):
        sources = jacobian_sources(man, sig)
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
