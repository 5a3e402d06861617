"""The ``pinocchio-cpp`` backend: Pinocchio in a C++ loop
(``sim/bench/templates/pinocchio_loop.cpp.j2``).

Header-only: compiled against the headers the ``pin`` wheel ships (``cmeel.prefix``,
with Eigen from ``cmeel-eigen``), never linked with the wheel's prebuilt libraries, so
-O3 -march=native is safe. The program builds the model itself, through Pinocchio's
API, from :func:`sim.pinocchio_model.model_numbers`; it is the same binary for every
robot. A header-only compile takes minutes and gigabytes (every counterpart: about 10
minutes on a 2-core AMD EPYC; Pinocchio's templates are instantiated per algorithm), so
the binary is cached by its inputs, and a run that times only some functions (``make
run``'s sample) compiles a loop of those alone unless the loop of every function is
cached already. ``allow_compile=False`` (``--quick``) uses only a cached one.
"""

from __future__ import annotations

import site
import sys
import sysconfig
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from codegen.emit import function_set
from codegen.emit.contact_counterparts import BAUMGARTE_KD
from codegen.templating import render
from sim import toolchain
from sim.bench import native
from sim.bench.c_loop import LoopResult, loop_results
from sim.bench.cases import CHECK, POOL, Case
from sim.kinematics import tool_placement
from sim.pinocchio_model import (
    BASE_FIELDS,
    CONTACT_FIELDS,
    JOINT_FIELDS,
    contact_numbers,
    model_numbers,
)

#: -O3 -march=native as the extension, plus the interface definitions of the wheel's
#: CMake target (pinocchioTargets.cmake): the joint variant needs MPL containers of 30.
FLAGS = ("-O3", "-march=native", "-DNDEBUG", "-std=c++17", "-w",
         "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
         "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")
#: The functions with a C++ counterpart (their specs' ``pinocchio``), those on the model
#: itself first, then the tool frame's kinematics (frame g_tool of the loop's model). The
#: loop's states are q, qd, qdd and tau: the configuration maps (on v, q0, q1) are not in it.
#: A Baumgarte counterpart's ``correction`` is its corrector's, computed inside Pinocchio.
LOOP_SPECS = tuple(sorted((s for s in function_set.SPECS if s.pinocchio is not None
                           and set(s.inputs) <= {"q", "qd", "qdd", "tau",
                                                 *(("correction",) if s.pinocchio.baumgarte_kd
                                                   else ())}
                           and "g_q" not in s.pinocchio.cpp),
                          key=lambda s: s.pinocchio.tool_frame))


def include_dirs() -> list[Path]:
    """``cmeel.prefix/include`` and its ``eigen3`` under a site-packages folder or a
    ``sys.path`` entry (a venv layered over another by a .pth); raises
    ``toolchain.BuildError`` naming what is missing."""
    roots = [Path(p) for p in (*site.getsitepackages(), sysconfig.get_paths()["purelib"],
                               *sys.path) if p]
    for root in roots:
        include = root / "cmeel.prefix" / "include"
        if (include / "pinocchio" / "multibody.hpp").is_file():
            if not (include / "eigen3" / "Eigen" / "Core").is_file():
                raise toolchain.BuildError(
                    f"no Eigen headers beside {include}; pip install cmeel-eigen")
            return [include, include / "eigen3"]
    raise toolchain.BuildError("no Pinocchio headers (pinocchio/multibody.hpp) under "
                           "cmeel.prefix/include in site-packages; pip install pin")


def _identity(include: Path) -> str:
    config = (include / "pinocchio" / "config.hpp").read_bytes()
    eigen = (include / "eigen3" / "Eigen" / "src" / "Core" / "util" / "Macros.h")
    return config.decode(errors="replace") + (eigen.read_text(errors="replace")[:4000]
                                              if eigen.is_file() else "")


def program(functions: Sequence[str] | None = None) -> str:
    """The loop's C++ source with the counterparts of ``functions`` (None: every one); the
    constraint models and their helpers only when one of them uses the robot's contacts
    (:attr:`codegen.emit.function_spec.Pinocchio.constraints`)."""
    chosen = [s for s in LOOP_SPECS if functions is None or s.name in functions]
    spec = SimpleNamespace(
        joint_fields=JOINT_FIELDS, base_fields=BASE_FIELDS, contact_fields=CONTACT_FIELDS,
        baumgarte_kd=f"{BAUMGARTE_KD!r}",
        contacts=any(s.pinocchio.constraints for s in chosen), functions=[
            SimpleNamespace(name=s.name, call=s.pinocchio.cpp, value=s.pinocchio.value,
                            out=s.pinocchio.out or s.pinocchio.value,
                            doc=s.pinocchio.cpp.split("(")[0])
            for s in chosen])
    return render("pinocchio_loop.cpp.j2", spec, native.TEMPLATES)


@dataclass(frozen=True)
class PinocchioLoop:
    """A built loop: the executable and the functions it times."""

    artefact: toolchain.Artefact
    functions: frozenset[str]

    @property
    def path(self) -> Path:
        return self.artefact.path


def pinocchio_executable(allow_compile: bool, functions: Iterable[str] | None = None
                         ) -> PinocchioLoop:
    """The cached loop of every counterpart if there is one, else the loop of those of
    ``functions`` (None: every one), compiled now if allowed (minutes; else
    ``toolchain.NotCached``)."""
    dirs = include_dirs()

    def build(names: Sequence[str] | None, allowed: bool) -> PinocchioLoop:
        artefact = native.executable("pinocchio_loop", program(names), ".cpp", FLAGS,
                                     language="c++", system_include_dirs=dirs,
                                     identity=_identity(dirs[0]), compile_allowed=allowed)
        every = {s.name for s in LOOP_SPECS}
        return PinocchioLoop(artefact, frozenset(every if names is None else names) & every)

    chosen = None if functions is None else sorted(
        set(functions) & {s.name for s in LOOP_SPECS})
    if chosen is None or len(chosen) == len(LOOP_SPECS):
        return build(None, allow_compile)
    try:
        return build(None, False)
    except toolchain.NotCached:
        return build(chosen, allow_compile)


def run_pinocchio_loop(case: Case, exe: PinocchioLoop, repeats: int, target_ns: float
                       ) -> dict[str, LoopResult]:
    names = [f for f in case.functions if f in exe.functions
             and not case.pinocchio_lacks(f, armature_known=False)]
    if not names:
        return {}
    with tempfile.TemporaryDirectory(prefix="kanegen-bench-") as tmp:
        model_file, states = Path(tmp) / "model.bin", Path(tmp) / "states.bin"
        numbers = [model_numbers(case.robot)]
        if not case.robot.floating:   # kinematics: the tool frame's placement (fixed bases)
            tool = tool_placement(case.robot)[:3]
            numbers += [tool[:, :3].ravel(), tool[:, 3]]
        else:                         # contacts: the constraint models' frames
            numbers.append(contact_numbers(case.robot))
        np.concatenate(numbers).astype(np.float64).tofile(model_file)
        with open(states, "wb") as fh:
            for a in ("q", "qd", "qdd", "tau"):
                np.ascontiguousarray(case.states[a][:POOL], dtype=np.float64).tofile(fh)
        data = native.run_json([exe.path, model_file, states, str(POOL), f"{target_ns:.0f}",
                                str(repeats), str(CHECK), *names])
    return loop_results(data)
