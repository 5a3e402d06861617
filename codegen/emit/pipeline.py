"""``generate``: robot description → ``generated/<robot>/``, every backend at once.

Stages (each timed): derive (SymPy Kane), cse (one pass per function), emit
(the typed manifest, then from it the C, header, Python extension source, simulation
kernel, numpy module, package, CMakeLists.txt, and copies of the fixed C), casadi
(Functions, serialized and as C, and their extension source); then the folder is
swapped in atomically. On two cores and more, ``parallel`` builds the regressor family
(it needs the robot only) in a worker process during derive, and a caller's ``build``
compiles the C on a thread from the moment it is written, overlapping the numpy module
and the CasADi stage. The package is self-contained: importing it compiles its own
files, with neither Jinja nor the templates. Output bytes depend only on the robot
description and this generator: no timestamps, versions or hash-seed order (nor where
the regressor family was built).
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from codegen import manifest, sympy_speedups
from codegen.emit.c_backend import c_function, solve_size
from codegen.emit.context import Context
from codegen.emit.function_set import FAMILIES
from codegen.emit.numpy_backend import py_function
from codegen.emit.program import Argument, Program
from codegen.emit.simd_backend import simd_function
from codegen.emit.worker import Pending, usable_cpus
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


def programs_of(model: DynamicsModel, regressors: Pending[list[Program]] | None = None,
                opt_in: frozenset[str] = frozenset()) -> list[Program]:
    """Every generated function of a model, family by family in the order of
    :data:`codegen.emit.function_set.FAMILIES` (dynamics, passivity torque, the control
    laws, the kinematics, the regressors), then the opt-in families named in ``opt_in``
    (``"derivatives"``). ``regressors``: the family built from the robot alone, already
    under way (:func:`regressor_family`)."""
    if regressors is None:
        regressors = regressor_family(model.robot, parallel=False)
    programs: list[Program] = []
    try:
        for fam in FAMILIES:
            if fam.opt_in and fam.opt_in not in opt_in:
                continue
            programs += regressors.result() if fam.source == "robot" else fam.programs(model)
    finally:   # the worker stops with it
        regressors.close()
    return programs


#: From this many joints the regressor family is worth a worker of its own: the worker's
#: start-up (about 0.6 s of imports, on the otherwise idle core) is then well below the
#: family's time (general7: 1.8 s), which below 5 joints is about that start-up.
PARALLEL_FROM_DOF = 5


def regressor_family(robot: Robot, parallel: bool) -> Pending[list[Program]]:
    """The programs of the family built from the robot alone (the regressors), in a worker
    process when ``parallel`` and this process may use two CPUs or more and the robot has
    at least :data:`PARALLEL_FROM_DOF` joints; else computed when its result is asked."""
    in_worker = parallel and usable_cpus() >= 2 and robot.dof >= PARALLEL_FROM_DOF
    (from_robot,) = (fam for fam in FAMILIES if fam.source == "robot")
    return Pending(from_robot.programs, robot, in_worker=in_worker)


def simulation_laws(man: manifest.Manifest) -> dict[str, int]:
    """The control laws the simulation kernel can run: law ``L`` for each generated
    ``L_torque`` taking ``gains``, with the size of its gains (needs forward_dynamics)."""
    if "forward_dynamics" not in man.function_names:
        return {}
    return {f.name.removesuffix("_torque"): f.input("gains").size for f in man.functions
            if f.name.endswith("_torque") and "gains" in f.input_names}


def render_python_files(programs: list[Program], man: manifest.Manifest) -> dict[str, str]:
    """The package's Python side: the numpy module, ``__init__.py``, CMakeLists.txt."""
    py_spec = Context(man, tuple(py_function(sig, prog)
                                 for sig, prog in zip(man.functions, programs, strict=True)))
    return {
        f"{man.robot}_numpy.py": render("python/numpy_module.py.j2", py_spec),
        "__init__.py": render("python/package.py.j2", py_spec),
        "kg_numpy.py": (TEMPLATES / "python" / "kg_numpy.py").read_text(encoding="utf-8"),
        "CMakeLists.txt": render("cmake/CMakeLists.txt.j2", Context(man)),
    }


def render_c_files(model: DynamicsModel, programs: list[Program], man: manifest.Manifest
                   ) -> dict[str, str]:
    """The package's C (the extension's sources and headers, the simulation kernel, the
    fixed C) and its manifest: everything the C extension's build reads."""
    robot = model.robot
    name = robot.name
    pairs = list(zip(man.functions, programs, strict=True))
    c_spec = Context(man, tuple(c_function(sig, prog) for sig, prog in pairs),
                     extra={"solve": max(solve_size(p) for p in programs)})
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


@sympy_speedups.installed()
def generate(
    robot: Robot,
    out_dir: Path,
    *,
    casadi: bool = True,
    derivatives: bool = False,
    on_stage: Callable[[str], None] | None = None,
    build: Callable[[Path], object] | None = None,
    parallel: bool = False,
) -> Report:
    """Generate ``out_dir/<robot.name>/`` from ``robot``, atomically.

    ``derivatives`` adds the derivative functions (:mod:`codegen.emit.derivative_programs`).
    ``on_stage(name)`` is called as each stage starts (for progress displays).
    ``parallel`` builds the regressor family in a worker process while the model is
    derived (:func:`regressor_family`; the same bytes).
    ``build(folder)``, if given, compiles the package's C into a cache (the caller's,
    e.g. ``sim.loader.compile_folder``): it runs on a thread as soon as the C files are
    written, while the numpy module and the CasADi stage print, and the ``compile``
    stage waits for it before the folder is swapped in. Its key must not depend on the
    folder's path or on the files written after the C (the extension's key hashes the
    headers its sources include): the caller's build of the final folder then finds it.
    Any exception leaves a previous ``out_dir/<robot.name>/`` untouched. SymPy's Float
    has the speedups of :mod:`codegen.sympy_speedups` for the time of the call.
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

    building: threading.Thread | None = None
    regressors: Pending[list[Program]] | None = None
    with atomic_folder(folder) as staging:
        try:
            with stage("derive"):
                regressors = regressor_family(robot, parallel)   # under way from now on
                model = with_joint_terms(derive(robot))
            with stage("cse"):
                programs = programs_of(model, regressors, frozenset(
                    {"derivatives"} if derivatives else ()))
            report.operations = {p.name: p.operations for p in programs}
            with stage("emit"):
                man = package_manifest(robot, programs)
                for name, text in render_c_files(model, programs, man).items():
                    (staging / name).write_text(text, encoding="utf-8")
                if build is not None:   # C complete: compiled while numpy and CasADi print
                    building = _start(build, staging)
                for name, text in render_python_files(programs, man).items():
                    (staging / name).write_text(text, encoding="utf-8")
            if casadi:
                with stage("casadi"):
                    from codegen.emit.casadi_backend import write_casadi

                    man = manifest.Manifest.read(staging)
                    write_casadi(programs, man, staging)
                    file_name, text = render_casadi_extension(man)
                    (staging / file_name).write_text(text, encoding="utf-8")
        finally:   # no worker left; the compiler done before the folder moves (or goes)
            if regressors is not None:
                regressors.close()
            if building is not None:
                with stage("compile"):
                    building.join()
    return report


def _start(build: Callable[[Path], object], folder: Path) -> threading.Thread:
    """``build(folder)`` on a thread of its own; what it raises is for the caller's own
    later build of the swapped-in folder to report (its cache entry then is missing)."""
    def run() -> None:
        try:
            build(folder)
        except Exception:   # the caller's build of the written folder reports it
            pass

    thread = threading.Thread(target=run, name=f"build {folder.name}", daemon=True)
    thread.start()
    return thread
