"""The C backend's files of one package (:func:`write`).

``<robot>.h``/``.c`` (``c/dynamics.*.j2``), ``<robot>_simd.h`` (``c/simd.h.j2``) and its
parts ``<robot>_simd_<k>.c``, the extension source ``<robot>_python.c``
(``c/extension.c.j2``), the simulation kernel ``<robot>_simulate.c`` when the package has
control laws (``c/simulate.c.j2``), ``CMakeLists.txt`` (``cmake/CMakeLists.txt.j2``) and
its runtime files (:data:`codegen.templating.RUNTIME`): everything the C extension's build
reads, with the manifest the pipeline wrote first.
"""

from __future__ import annotations

from pathlib import Path

from codegen import manifest
from codegen.emit.backends.c import BACKEND
from codegen.emit.backends.c.printer import C_PRINTER, c_function, solve_size
from codegen.emit.backends.c.simd import simd_function
from codegen.emit.context import Context
from codegen.emit.emission import Emission, write_files
from codegen.gains import LAW_FUNCTIONS
from codegen.task_gains import TASK_LAWS
from codegen.templating import adaptive_kernel, render, runtime_files

#: Its printer (the SIMD printer reuses its text).
PRINTER = C_PRINTER
#: The templates it renders, in ``templates/``.
TEMPLATES = ("c/dynamics.h.j2", "c/dynamics.c.j2", "c/simd.h.j2", "c/extension.c.j2",
             "c/simulate.c.j2", "cmake/CMakeLists.txt.j2")


def write(emission: Emission, folder: Path) -> None:
    """Write the C backend's files of ``emission``'s package into ``folder``."""
    write_files(folder, files(emission))


def files(emission: Emission) -> dict[str, str]:
    """The C backend's files, by name."""
    man, programs = emission.manifest, emission.programs
    name = man.robot
    pairs = list(zip(man.functions, programs, strict=True))
    solve = max(solve_size(p) for p in programs)
    c_parts = man.c_part_of
    printed = tuple(c_function(sig, prog) for sig, prog in pairs)
    c_spec = Context(man, printed, extra={"solve": solve})
    extension = BACKEND.views(man)["c"]
    simd = [(sig, prog) for sig, prog in pairs if not prog.more_outputs]  # several: scalar
    parts = manifest.balanced_parts([(sig.c_name, prog.operations) for sig, prog in simd],
                                    manifest.SIMD_PARTS)
    out = {
        f"{name}.h": render("c/dynamics.h.j2", c_spec),
        **{source: render("c/dynamics.c.j2", Context(
            man, tuple(f for f in printed if c_parts[f.sig.c_name] == k),
            extra={"solve": solve, "part": k, "parts": man.c_parts}))
           for k, source in enumerate(man.c_sources)},
        f"{name}_simd.h": render("c/simd.h.j2", Context(
            man, tuple(simd_function(sig, prog) for sig, prog in simd),
            extra={"parts": parts})),
        **{f"{name}_simd_{k}.c": simd_part_source(name, k) for k in range(manifest.SIMD_PARTS)},
        extension.sources[0]: render("c/extension.c.j2", Context(
            man, module=extension.module, header=f"{name}.h",
            extra={"simd_header": f"{name}_simd.h", "simd_parts": manifest.SIMD_PARTS})),
        **runtime_files(BACKEND.name, man, programs),
        "CMakeLists.txt": render("cmake/CMakeLists.txt.j2", Context(man)),
    }
    laws = simulation_laws(man)
    if laws:
        robot = emission.robot
        out[man.simulation_sources[0]] = render("c/simulate.c.j2", Context(
            man, header=f"{name}.h", extra={"simd_header": f"{name}_simd.h",
                "laws": laws, "gains_size": max(size for _, size in laws.values()),
                "task_laws": simulation_laws(man, TASK_LAWS),
                "adaptive": adaptive_sizes(man),
                "joint_terms": robot.has_friction or robot.has_armature}))
    return out


def simulation_laws(man: manifest.Manifest, functions: dict[str, str] = LAW_FUNCTIONS
                    ) -> dict[str, tuple[str, int]]:
    """The control laws the simulation kernel can run: law → (generated function, size of
    its gains) for each of ``functions`` (law → function: the joint-space
    :data:`codegen.gains.LAW_FUNCTIONS`, or the task-space
    :data:`codegen.task_gains.TASK_LAWS`) the package has (needs forward_dynamics)."""
    if "forward_dynamics" not in man.function_names:
        return {}
    names = set(man.function_names)
    return {law: (fn, next(f for f in man.functions if f.name == fn).input("gains").size)
            for law, fn in functions.items() if fn in names}


def adaptive_sizes(man: manifest.Manifest) -> dict[str, int] | None:
    """The adaptive FNTSM kernel's sizes (``columns``: the base parameters, ``gains``:
    FNTSM's), or None where the package lacks its functions."""
    if not adaptive_kernel(man):
        return None
    functions = {f.name: f for f in man.functions}
    return {"columns": functions["base_passivity_regressor"].output.shape[1],
            "gains": functions["fntsm_torque"].input("gains").size}


def simd_part_source(robot: str, k: int) -> str:
    """``<robot>_simd_<k>.c``: the SIMD variants of part ``k`` (see ``<robot>_simd.h``)."""
    return (f"/* {robot}: the SIMD variants of part {k} of {robot}_simd.h (its linkage "
            f"note). Generated by kanegen; do not edit. */\n"
            f"#define KG_SIMD_PARTS {manifest.SIMD_PARTS}\n#define KG_SIMD_PART {k}\n"
            f"#include \"{robot}_simd.h\"\n")
