"""The JAX backend's files of one package (:func:`write`): ``<robot>_jax.py``
(``templates/jax_module.py.j2`` of this folder), no runtime file.

Where the package has a function's analytic derivatives (``<name>_derivatives``, whose
outputs are named ``d<output>_d<input>``: ``inverse_dynamics_derivatives``,
``forward_dynamics_derivatives``), the function is a ``jax.custom_jvp`` whose tangents
in those inputs are the generated derivatives (:func:`jvp_lines`); inverse dynamics'
tangent in qdd is the mass matrix
(:data:`codegen.emit.array_programs.MORE`). A function whose levelled form pays
(:func:`.levels.pays`: wide outputs, a floating base's mass matrix) has it too, and the
module evaluates it on few states.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from codegen.emit.array_programs import arguments, jacobian_sources
from codegen.emit.backends.jax import levels as _levels
from codegen.emit.backends.jax.printer import PRINTER, jax_function
from codegen.emit.context import Context
from codegen.emit.emission import Emission, write_files
from codegen.emit.program import Program
from codegen.manifest import Function, Manifest
from codegen.templating import render

__all__ = ["FOLDER", "PRINTER", "TEMPLATES", "files", "jvp_lines", "levelled", "write"]

#: The templates it renders, in :data:`FOLDER`.
TEMPLATES = ("jax_module.py.j2",)
FOLDER = Path(__file__).resolve().parent / "templates"


def write(emission: Emission, folder: Path) -> None:
    """Write the JAX backend's files of ``emission``'s package into ``folder``."""
    write_files(folder, files(emission))


def files(emission: Emission) -> dict[str, str]:
    """The JAX backend's files, by name."""
    man, programs = emission.manifest, emission.programs
    printed = []
    operations: dict[str, int] = {}
    for sig, prog in zip(man.functions, programs, strict=True):
        args = arguments(man, sig)
        form = levelled(prog, args, operations)
        jvp, covered = jvp_lines(man, sig, levelled=form is not None)
        p = jax_function(sig, prog)
        printed.append(replace(p, extra={"args": args, "jvp": jvp, "covered": covered,
                                         "levels": form}))
    spec = Context(man, tuple(printed), extra={"operations": tuple(operations)})
    return {f"{man.robot}_jax.py": render(TEMPLATES[0], spec, FOLDER)}


def levelled(program: Program, args: tuple[str, ...], operations: dict[str, int]
             ) -> str | None:
    """The arguments of ``_KgLevels`` for ``program``'s levelled form (:mod:`.levels`),
    its operations numbered in ``operations`` (the module's table, extended); None
    when it has none, reads an input the function does not take, or does not pay
    (:func:`.levels.pays`)."""
    form = _levels.levels(program, PRINTER.doprint)
    if form is None or any(name not in args for name in form.inputs):
        return None
    if not _levels.pays(form):
        return None
    steps = tuple(tuple((operations.setdefault(op, len(operations)), operands)
                        for op, operands in step) for step in form.steps)
    inputs = tuple(args.index(name) for name in form.inputs)
    return (f"{inputs!r}, {form.constants!r}, {steps!r}, {form.outputs!r}, "
            f"{form.shapes!r}")


def jvp_lines(man: Manifest, f: Function, levelled: bool = False
              ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The lines that make ``_<f>`` a ``jax.custom_jvp`` with the package's derivatives
    (its primal the levelled dispatch ``_kg_few`` when ``levelled``), and the inputs
    whose tangents they give; ``((), ())`` when the package has none."""
    by_name = {g.name: g for g in man.functions}
    args = arguments(man, f)
    sources = jacobian_sources(man, f)
    if not sources:
        return (), ()
    name = f"_{f.name}"
    tangents = {x: f"_kg_d{x}" for x in args}
    rest = ", ".join("None" if x in sources else tangents[x] for x in args)
    primal = f"_kg_few({name}_plain, {name}_LEVELS)" if levelled else f"{name}_plain"
    lines = [f"{name}_plain = {name}",
             f"{name} = jax.custom_jvp({primal})",
             "", "",
             f"def {name}_jvp(primals, tangents):",
             f'    """The tangent of {f.name}: the generated derivatives in '
             f'{", ".join(sources)}, forward mode on the function for the rest."""',
             f"    {', '.join(args)}, = primals",
             f"    {', '.join(tangents.values())}, = tangents",
             f"    result, tangent = _kg_primal_jvp({name}_plain, primals, ({rest}, ))"]
    for source in dict.fromkeys(s for s, _ in sources.values()):
        inputs = [x for x, (s, _) in sources.items() if s == source]
        call = f"_{source}({', '.join(arguments(man, by_name[source]))})"
        listed = "".join(f"{tangents[x]}, " for x in inputs)
        lines.append(f"    if not all(_kg_zero(t) for t in ({listed})):")
        lines.append(f"        _kg_j = {call}")
        for x in inputs:
            k = sources[x][1]
            jacobian = "_kg_j" if k is None else f"_kg_j[{k}]"
            lines.append(f"        tangent = _kg_add(tangent, {jacobian}, {tangents[x]})")
    lines += ["    return result, tangent", "", "",
              f"{name}.defjvp({name}_jvp, symbolic_zeros=True)"]
    return tuple(lines), tuple(sources)
