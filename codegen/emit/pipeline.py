"""``generate``: robot description → ``generated/<robot>/``, every chosen backend at once.

Stages (each timed): derive (SymPy Kane), cse (one pass per function), then the typed
manifest and each backend of the registry (:mod:`codegen.emit.backends`) in its stage
(emit: the C and the numpy module, each with its runtime files; casadi: the CasADi
Functions, serialized and as C, and their extension source); then the folder is
swapped in atomically. On two cores and more, ``parallel`` builds the regressor family
(it needs the robot only) in a worker process during derive, and a caller's ``build``
compiles the C on a thread from the moment it is written, overlapping the other
backends. The package is self-contained: importing it compiles its own
files, with neither Jinja nor the templates. Output bytes depend only on the robot
description and this generator: no timestamps, versions or hash-seed order (nor where
the regressor family was built).

Only the dynamics family is required: an error in any other family (the passivity torque,
the control laws, the kinematics and its frames, the regressors and base parameters, the
derivatives) leaves that family out of the package with one :class:`FamilySkipped`
warning naming the family and the error, and the other functions are generated.
"""

from __future__ import annotations

import hashlib
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import sympy as sp

from codegen import manifest, sympy_speedups
from codegen.dynamics import derive
from codegen.emit import backends as registry
from codegen.emit.backends.protocol import Backend
from codegen.emit.emission import Emission
from codegen.emit.function_set import FAMILIES
from codegen.emit.program import Argument, Program
from codegen.emit.worker import Pending, usable_cpus
from codegen.emit.writer import atomic_folder, package_folder
from codegen.joint_terms import with_joint_terms
from codegen.model import DynamicsModel
from codegen.paths import project_relative
from codegen.robot import Robot

#: The timed stages, in order: the derivation, the CSE, then the backends' stages.
STAGES = ("derive", "cse", *dict.fromkeys(b.stage for b in registry.BACKENDS))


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
    parts = (robot.name, robot.gravity, robot.tool, robot.parameters, robot.joints)
    text = sp.srepr(parts + ((robot.parents,) if robot.parents else ()))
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
        floating=robot.floating,
        joints=tuple(j.name for j in robot.joints),
        contacts=tuple(robot.contacts),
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
            if (fam.opt_in and fam.opt_in not in opt_in) or not fam.applies(model.robot):
                continue
            try:
                programs += (regressors.result() if fam.source == "robot"
                             else fam.programs(model))
            except Exception as exc:   # an optional family may not kill the others
                if fam.name == REQUIRED_FAMILY:
                    raise
                warnings.warn(FamilySkipped(
                    f"{model.robot.name}: the {fam.name} functions are left out of the "
                    f"package ({type(exc).__name__}: {exc}); the other functions are "
                    "generated; please report this with the description"), stacklevel=2)
    finally:   # the worker stops with it
        regressors.close()
    return programs


#: The family every package has; an error in any other one skips that one alone.
REQUIRED_FAMILY = "dynamics"


class FamilySkipped(UserWarning):
    """An optional function family failed for this robot and is not in its package."""


#: From this many joints the regressor family is worth a worker of its own: the worker's
#: start-up (about 0.6 s of imports, on the otherwise idle core) is then well below the
#: family's time (general7: 1.8 s), which below 5 joints is about that start-up.
PARALLEL_FROM_DOF = 5


def regressor_family(robot: Robot, parallel: bool) -> Pending[list[Program]]:
    """The programs of the family built from the robot alone (the regressors), in a worker
    process when ``parallel`` and this process may use two CPUs or more and the robot has
    at least :data:`PARALLEL_FROM_DOF` joints; else computed when its result is asked."""
    (from_robot,) = (fam for fam in FAMILIES if fam.source == "robot")
    in_worker = (parallel and usable_cpus() >= 2 and robot.dof >= PARALLEL_FROM_DOF
                 and from_robot.applies(robot))
    return Pending(from_robot.programs, robot, in_worker=in_worker)


def write_backends(emission: Emission, folder: Path, backends: Sequence[Backend],
                   stage: Callable[[str], AbstractContextManager[None]],
                   built: Callable[[], None] = lambda: None) -> None:
    """Write ``emission``'s manifest, then each of ``backends`` (registry order), each in
    its stage (seconds add up); ``built()`` once every one of them that is compiled at
    import is written."""
    emission.manifest.write(folder)
    waiting = {b.name for b in backends if b.at_import}
    if not waiting:
        built()
    for b in backends:
        with stage(b.stage):
            registry.generator(b).write(emission, folder)
        if b.name in waiting:
            waiting.discard(b.name)
            if not waiting:   # C complete: compiled while the others print
                built()


@sympy_speedups.installed()
def generate(
    robot: Robot,
    out_dir: Path,
    *,
    backends: Iterable[str] | None = None,
    derivatives: bool = False,
    on_stage: Callable[[str], None] | None = None,
    build: Callable[[Path], object] | None = None,
    parallel: bool = False,
) -> Report:
    """Generate ``out_dir/<robot.name>/`` from ``robot``, atomically.

    ``backends``: the optional backends to write by name, beside the required ones
    (:func:`codegen.emit.backends.selection`; None: the default ones).
    ``derivatives`` adds the derivative functions (:mod:`codegen.emit.derivative_programs`).
    ``on_stage(name)`` is called as each stage starts (for progress displays).
    ``parallel`` builds the regressor family in a worker process while the model is
    derived (:func:`regressor_family`; the same bytes).
    ``build(folder)``, if given, compiles the package's C into a cache (the caller's,
    e.g. ``sim.loader.compile_folder``): it runs on a thread as soon as the C files are
    written, while the other backends print, and the ``compile``
    stage waits for it before the folder is swapped in. Its key must not depend on the
    folder's path or on the files written after the C (the extension's key hashes the
    headers its sources include): the caller's build of the final folder then finds it.
    Any exception leaves a previous ``out_dir/<robot.name>/`` untouched. SymPy's Float
    has the speedups of :mod:`codegen.sympy_speedups` for the time of the call.
    """
    chosen = registry.selection(backends)
    folder = package_folder(out_dir, robot.name)
    report = Report(robot.name, folder)

    @contextmanager
    def stage(name: str) -> Iterator[None]:
        if on_stage is not None:
            on_stage(name)
        start = time.perf_counter()
        yield
        report.seconds[name] = report.seconds.get(name, 0.0) + time.perf_counter() - start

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
            emission = Emission(package_manifest(robot, programs), tuple(programs), robot)

            def built() -> None:
                nonlocal building
                if build is not None:
                    building = _start(build, staging)

            write_backends(emission, staging, chosen, stage, built)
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
