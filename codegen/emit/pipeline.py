"""``generate``: robot description → ``generated/<robot>/``, every backend at once.

Stages (each timed): derive (SymPy Kane), cse (one pass per function), emit
(the typed manifest, then from it the C, header, Python extension source, simulation
kernel, numpy module, package, CMakeLists.txt, and copies of the fixed C), casadi
(Functions, serialized and as C, and their extension source); then the folder is
swapped in atomically. The package is self-contained: importing it compiles its own
files, with neither Jinja nor the templates. Output bytes depend only on the robot
description and this generator: no timestamps, versions or hash-seed order.
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from codegen import manifest
from codegen.emit.c_backend import c_function, solve_size
from codegen.emit.context import Context
from codegen.emit.derivative_programs import derivative_programs
from codegen.emit.functions import control_programs, dynamics_programs
from codegen.emit.kinematics_programs import kinematics_programs
from codegen.emit.numpy_backend import py_function
from codegen.emit.passivity_programs import passivity_programs
from codegen.emit.program import Argument, Program
from codegen.emit.regressor_programs import regressor_programs
from codegen.emit.simd_backend import simd_function
from codegen.emit.writer import atomic_folder, package_folder
from codegen.joint_terms import with_joint_terms
from codegen.model import DynamicsModel
from codegen.paths import project_relative
from codegen.recursive import derive
from codegen.robot import Robot
from codegen.templating import FIXED_C, TEMPLATES, fixed_c, render

STAGES = ("derive", "cse", "emit", "casadi")


@dataclass
class Report:
    """What one generation did: the folder, seconds per stage, operations per function."""

    robot: str
    folder: Path
    seconds: dict[str, float] = field(default_factory=dict)
    operations: dict[str, int] = field(default_factory=dict)


def spec_hash(robot: Robot) -> str:
    """:func:`codegen.manifest.files_hash` of the description file and the files it reads,
    or sha256 of a canonical text of the robot when it has no file."""
    path = Path(robot.source)
    if path.is_file():
        return manifest.files_hash([path, *map(Path, robot.depends)])
    text = sp.srepr((robot.name, robot.gravity, robot.tool, robot.parameters, robot.joints))
    return hashlib.sha256(text.encode()).hexdigest()


def relative_source(robot: Robot) -> str:
    """The description's path, relative to the project root when inside it (deterministic)."""
    path = Path(robot.source)
    if not path.is_file():
        return robot.source
    return project_relative(path)


def _argument(arg: Argument) -> manifest.Argument:
    return manifest.Argument(arg.name, tuple(arg.shape), arg.doc)  # the same type, normalised


def package_manifest(robot: Robot, programs: list[Program]) -> manifest.Manifest:
    """The typed manifest of ``robot``'s package with the functions ``programs``."""
    return manifest.Manifest(
        robot=robot.name,
        description=robot.description,
        source=relative_source(robot),
        spec_hash=spec_hash(robot),
        depends=tuple(project_relative(Path(d)) for d in robot.depends),
        dof=robot.dof,
        joints=tuple(j.name for j in robot.joints),
        parameters=tuple(manifest.Parameter(p.name, float(p.value), p.unit, p.doc)
                         for p in robot.runtime_parameters),
        functions=tuple(function_signature(robot.name, prog) for prog in programs),
    ).validate()


def function_signature(robot_name: str, program: Program) -> manifest.Function:
    """The manifest entry of ``program``: C name ``<robot>_<name>``, arguments, docs."""
    return manifest.Function(
        name=program.name,
        c_name=f"{robot_name}_{program.name}",
        doc=program.doc,
        inputs=tuple(_argument(arg) for arg, _ in program.inputs),
        output=_argument(program.output[0]),
        operations=program.operations,
        more_outputs=tuple(_argument(arg) for arg, _ in program.more_outputs),
    )


def programs_of(model: DynamicsModel) -> list[Program]:
    """Every generated function of a model: dynamics, passivity torque, the control laws,
    the kinematics, then the regressors (the opt-in derivatives follow them, see
    :func:`generate`)."""
    return (dynamics_programs(model) + passivity_programs(model) + control_programs(model)
            + kinematics_programs(model) + regressor_programs(model))


def simulation_laws(man: manifest.Manifest) -> dict[str, int]:
    """The control laws the simulation kernel can run: law ``L`` for each generated
    ``L_torque`` taking ``gains``, with the size of its gains (needs forward_dynamics)."""
    if "forward_dynamics" not in man.function_names:
        return {}
    return {f.name.removesuffix("_torque"): f.input("gains").size for f in man.functions
            if f.name.endswith("_torque") and "gains" in f.input_names}


def render_files(model: DynamicsModel, programs: list[Program]) -> dict[str, str]:
    """The files of one robot's package (rendered templates and fixed C), by file name."""
    robot = model.robot
    man = package_manifest(robot, programs)
    name = robot.name
    pairs = list(zip(man.functions, programs, strict=True))
    c_spec = Context(man, tuple(c_function(sig, prog) for sig, prog in pairs),
                     extra={"solve": max(solve_size(p) for p in programs)})
    py_spec = Context(man, tuple(py_function(sig, prog) for sig, prog in pairs))
    extension = man.extension("c")
    simd = [(sig, prog) for sig, prog in pairs if not prog.more_outputs]  # several: scalar
    parts = simd_parts(simd, manifest.SIMD_PARTS)
    files = {
        f"{name}.h": render("c/dynamics.h.j2", c_spec),
        f"{name}.c": render("c/dynamics.c.j2", c_spec),
        f"{name}_simd.h": render("c/simd.h.j2", Context(
            man, tuple(simd_function(sig, prog) for sig, prog in simd),
            extra={"parts": parts})),
        **{f"{name}_simd_{k}.c": simd_part_source(name, k) for k in range(manifest.SIMD_PARTS)},
        extension.sources[0]: render("c/extension.c.j2", Context(
            man, module=extension.module, header=f"{name}.h",
            extra={"simd_header": f"{name}_simd.h", "simd_parts": manifest.SIMD_PARTS})),
        f"{name}_numpy.py": render("python/numpy_module.py.j2", py_spec),
        "__init__.py": render("python/package.py.j2", py_spec),
        "kg_numpy.py": (TEMPLATES / "python" / "kg_numpy.py").read_text(encoding="utf-8"),
        "CMakeLists.txt": render("cmake/CMakeLists.txt.j2", Context(man)),
        manifest.FILE_NAME: man.to_json(),
        **{fixed: fixed_c(fixed) for fixed in FIXED_C},
    }
    if any(p.more_outputs for p in programs):   # several outputs (derivatives): the split
        files["kg_outputs.h"] = (TEMPLATES / "c" / "kg_outputs.h").read_text(encoding="utf-8")
    if any(p.solves for p in programs):   # LDLᵀ solve epilogues (Solve): the lanes kernel
        files["kg_solve.h"] = (TEMPLATES / "c" / "kg_solve.h").read_text(encoding="utf-8")
    if "forward_dynamics_derivatives" in man.function_names:   # the RK4 composition in C
        files["kg_rk4.h"] = (TEMPLATES / "c" / "kg_rk4.h").read_text(encoding="utf-8")
    laws = simulation_laws(man)
    if laws:
        gains = set(laws.values())
        if len(gains) != 1:
            raise ValueError(f"{name}: the control laws take gains of sizes {sorted(gains)}")
        files[man.simulation_sources[0]] = render("c/simulate.c.j2", Context(
            man, header=f"{name}.h", extra={"simd_header": f"{name}_simd.h",
                "laws": list(laws), "gains_size": gains.pop(),
                "joint_terms": robot.has_friction or robot.has_armature}))
    return files


def simd_parts(functions: list[tuple[manifest.Function, Program]], count: int
               ) -> dict[str, int]:
    """The part (``<robot>_simd_<k>.c``) defining each SIMD variant, by C name: longest
    first, each to the part with the fewest operations so far (ties: the lowest k), so
    the parts compile in about equal times. Deterministic (operations, then order)."""
    load = [0] * count
    parts: dict[str, int] = {}
    for sig, prog in sorted(functions, key=lambda f: -f[1].operations):
        k = load.index(min(load))
        parts[sig.c_name] = k
        load[k] += prog.operations
    return parts


def simd_part_source(robot: str, k: int) -> str:
    """``<robot>_simd_<k>.c``: the SIMD variants of part ``k`` (see ``<robot>_simd.h``)."""
    return (f"/* {robot}: the SIMD variants of part {k} of {robot}_simd.h (its linkage "
            f"note). Generated by kanegen; do not edit. */\n"
            f"#define KG_SIMD_PARTS {manifest.SIMD_PARTS}\n#define KG_SIMD_PART {k}\n"
            f"#include \"{robot}_simd.h\"\n")


def render_casadi_extension(man: manifest.Manifest) -> tuple[str, str]:
    """File name and C source of the extension wrapping CasADi's C (adapter names)."""
    extension = man.extension("casadi")
    return extension.sources[0], render("c/extension.c.j2", Context(
        man.with_c_prefix("casadi_"), module=extension.module,
        header=f"{man.robot}_casadi_adapter.h"))


def generate(
    robot: Robot,
    out_dir: Path,
    *,
    casadi: bool = True,
    derivatives: bool = False,
    on_stage: Callable[[str], None] | None = None,
) -> Report:
    """Generate ``out_dir/<robot.name>/`` from ``robot``, atomically.

    ``derivatives`` adds the derivative functions (:mod:`codegen.emit.derivative_programs`).
    ``on_stage(name)`` is called as each stage starts (for progress displays).
    Any exception leaves a previous ``out_dir/<robot.name>/`` untouched.
    """
    folder = package_folder(out_dir, robot.name)
    report = Report(robot.name, folder)

    @contextmanager
    def stage(name: str) -> Iterator[None]:
        if on_stage is not None:
            on_stage(name)
        start = time.perf_counter()
        yield
        report.seconds[name] = time.perf_counter() - start

    with atomic_folder(folder) as staging:
        with stage("derive"):
            model = with_joint_terms(derive(robot))
        with stage("cse"):
            programs = programs_of(model) + (derivative_programs(model) if derivatives else [])
        report.operations = {p.name: p.operations for p in programs}
        with stage("emit"):
            for name, text in render_files(model, programs).items():
                (staging / name).write_text(text, encoding="utf-8")
        if casadi:
            with stage("casadi"):
                from codegen.emit.casadi_backend import write_casadi

                man = manifest.Manifest.read(staging)
                write_casadi(programs, man, staging)
                file_name, text = render_casadi_extension(man)
                (staging / file_name).write_text(text, encoding="utf-8")
    return report
