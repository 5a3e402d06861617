"""The ``pinocchio-cpp`` backend: Pinocchio in a C++ loop
(``sim/bench/templates/pinocchio_loop.cpp.j2``).

Header-only: compiled against the headers the ``pin`` wheel ships (``cmeel.prefix``,
with Eigen from ``cmeel-eigen``), never linked with the wheel's prebuilt libraries, so
-O3 -march=native is safe. The program builds the model itself, through Pinocchio's
API, from :func:`sim.pinocchio_model.model_numbers`; it is the same binary for every
robot. A header-only compile takes minutes and gigabytes, so the binary is cached by
its inputs; ``allow_compile=False`` (``--quick``) uses only a cached one.
"""

from __future__ import annotations

import site
import sysconfig
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from codegen.templating import render
from sim import toolchain
from sim.bench import native
from sim.bench.c_loop import LoopResult
from sim.bench.cases import CHECK, POOL, Case
from sim.kinematics import tool_placement
from sim.pinocchio_model import JOINT_FIELDS, model_numbers

#: -O3 -march=native as the extension, plus the interface definitions of the wheel's
#: CMake target (pinocchioTargets.cmake): the joint variant needs MPL containers of 30.
FLAGS = ("-O3", "-march=native", "-DNDEBUG", "-std=c++17", "-w",
         "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
         "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12")
#: function -> (the Pinocchio call on state k, the Data member it fills)
CALLS = {
    "mass_matrix": ("pinocchio::crba(model, data, s.q[k])", "data.M"),
    "coriolis_matrix": ("pinocchio::computeCoriolisMatrix(model, data, s.q[k], s.qd[k])",
                        "data.C"),
    "gravity": ("pinocchio::computeGeneralizedGravity(model, data, s.q[k])", "data.g"),
    "nonlinear_effects": ("pinocchio::nonLinearEffects(model, data, s.q[k], s.qd[k])",
                          "data.nle"),
    "inverse_dynamics": ("pinocchio::rnea(model, data, s.q[k], s.qd[k], s.qdd[k])", "data.tau"),
    "forward_dynamics": ("pinocchio::aba(model, data, s.q[k], s.qd[k], s.tau[k])", "data.ddq"),
    "regressor": ("pinocchio::computeJointTorqueRegressor(model, data, s.q[k], s.qd[k], "
                  "s.qdd[k])", "data.jointTorqueRegressor"),
    # derivatives (sim/bench/derivatives.py): the first output, dtau/dq and dqdd/dq
    "inverse_dynamics_derivatives": (
        "pinocchio::computeRNEADerivatives(model, data, s.q[k], s.qd[k], s.qdd[k])",
        "data.dtau_dq"),
    "forward_dynamics_derivatives": (
        "pinocchio::computeABADerivatives(model, data, s.q[k], s.qd[k], s.tau[k])",
        "data.ddq_dq"),
}
# kinematics of the tool frame (frame g_tool of the loop's model): function -> (call, the
# value whose (0, 0) the loop adds up, the output in kanegen's [w; v] row order). The value
# read is the element the C loop reads of ours (out[0]: R00, the first column's wx, alpha_x),
# so both loops wait for the same quantity; see sim.kinematics.
# (g_jacobian is zeroed once: on a serial chain every column is the tool's, written each call)
_JACOBIAN = ("pinocchio::computeFrameJacobian(model, data, s.q[k], g_tool, pinocchio::{}, "
             "g_jacobian)")
KINEMATICS_CALLS = {
    "forward_kinematics": ("pinocchio::forwardKinematics(model, data, s.q[k]), "
                           "pinocchio::updateFramePlacement(model, data, g_tool)",
                           "data.oMf[g_tool].rotation()",
                           "data.oMf[g_tool].toHomogeneousMatrix()"),
    **{f"jacobian_{name}": (_JACOBIAN.format(frame), "g_jacobian.row(3)",
                            "angular_first(g_jacobian)")
       for name, frame in (("world", "WORLD"), ("local", "LOCAL"),
                           ("local_world_aligned", "LOCAL_WORLD_ALIGNED"))},
    "jacobian_dot_qd": ("pinocchio::forwardKinematics(model, data, s.q[k], s.qd[k], g_zero), "
                        "g_acceleration = pinocchio::getFrameClassicalAcceleration(model, data, "
                        "g_tool, pinocchio::LOCAL_WORLD_ALIGNED)", "g_acceleration.angular()",
                        "angular_first(g_acceleration.toVector())"),
}


def include_dirs() -> list[Path]:
    """``cmeel.prefix/include`` and its ``eigen3`` (raises ``toolchain.BuildError`` naming what
    is missing)."""
    roots = [Path(p) for p in (*site.getsitepackages(), sysconfig.get_paths()["purelib"])]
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


def program() -> str:
    spec = SimpleNamespace(joint_fields=JOINT_FIELDS, functions=[
        SimpleNamespace(name=name, call=call, value=value, out=(out or [value])[0],
                        doc=call.split("(")[0])
        for name, (call, value, *out) in {**CALLS, **KINEMATICS_CALLS}.items()])
    return render("pinocchio_loop.cpp.j2", spec, native.TEMPLATES)


def pinocchio_executable(allow_compile: bool) -> toolchain.Artefact:
    """The cached binary, compiled now if allowed (minutes; else ``toolchain.NotCached``)."""
    dirs = include_dirs()
    return native.executable("pinocchio_loop", program(), ".cpp", FLAGS, language="c++",
                             system_include_dirs=dirs, identity=_identity(dirs[0]),
                             compile_allowed=allow_compile)


def run_pinocchio_loop(case: Case, exe: toolchain.Artefact, repeats: int, target_ns: float
                       ) -> dict[str, LoopResult]:
    names = [f for f in case.functions if (f in CALLS or f in KINEMATICS_CALLS)
             and not case.pinocchio_lacks(f, armature_known=False)]
    if not names:
        return {}
    with tempfile.TemporaryDirectory(prefix="kanegen-bench-") as tmp:
        model_file, states = Path(tmp) / "model.bin", Path(tmp) / "states.bin"
        tool = tool_placement(case.robot)[:3]       # kinematics: the tool frame's placement
        np.concatenate([model_numbers(case.robot), tool[:, :3].ravel(), tool[:, 3]]
                       ).astype(np.float64).tofile(model_file)
        with open(states, "wb") as fh:
            for a in ("q", "qd", "qdd", "tau"):
                np.ascontiguousarray(case.states[a][:POOL], dtype=np.float64).tofile(fh)
        data = native.run_json([exe.path, model_file, states, str(POOL), f"{target_ns:.0f}",
                                str(repeats), str(CHECK), *names])
    return {f["name"]: LoopResult(tuple(f["ns"]), int(f["calls"]),
                                  np.asarray(f["outputs"], dtype=float))
            for f in data["functions"]}
