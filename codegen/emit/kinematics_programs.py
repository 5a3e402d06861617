"""The tool-frame kinematics functions of a robot, as Programs (one CSE each).

===============================  ==========  ======  ====================================
function                         inputs      output  value
===============================  ==========  ======  ====================================
forward_kinematics               q, p        (4, 4)  g(q), tool pose in the base frame
jacobian_world                   q, p        (6, n)  spatial Jacobian, base axes [ω; v]
jacobian_local                   q, p        (6, n)  body Jacobian, tool axes [ω; v]
jacobian_local_world_aligned     q, p        (6, n)  [ω; ṗ] of the tool origin, base axes
jacobian_dot_qd                  q, qd, p    (6,)    J̇q̇ = [α; p̈] at q̈ = 0, base axes
===============================  ==========  ======  ====================================

Frames on request (``Robot.frames``: ``[[frame]]`` in a TOML file, ``--frame LINK`` for
a URDF, :mod:`codegen.loaders.frames`) get the same five functions named
``<function>_<frame name>``, e.g. ``forward_kinematics_wrist``, ``jacobian_local_wrist``,
``jacobian_dot_qd_wrist``.

Conventions and equations: :mod:`codegen.kinematics`. ``p`` (the runtime parameters)
is an input only when the tool frame's kinematics depend on one of them (e.g. planar2's
link lengths); a URDF robot's only parameter, g, does not.
"""

from __future__ import annotations

import sympy as sp

from codegen.emit.program import Argument, Program, build_program, prune
from codegen.kinematics import FRAMES, FrameKinematics, frame_kinematics
from codegen.model import DynamicsModel
from codegen.symbols import trig_definitions

_DOCS = {
    "world": "Spatial (world) Jacobian of the tool frame: twist [w; v] in base axes, v of "
             "the body point at the base origin (Pinocchio WORLD, rows reordered).",
    "local": "Body Jacobian of the tool frame: twist [w; v] in the tool frame's axes at its "
             "origin (Pinocchio LOCAL, rows reordered).",
    "local_world_aligned": "Jacobian of the tool frame, [w; v] in base axes, v the velocity "
                           "of the tool origin (Pinocchio LOCAL_WORLD_ALIGNED, rows "
                           "reordered).",
}


def kinematics_programs(model: DynamicsModel) -> list[Program]:
    """``forward_kinematics``, the three ``jacobian_<frame>`` and ``jacobian_dot_qd`` of the
    tool frame, then the same five suffixed ``_<name>`` for each frame on request."""
    robot = model.robot
    tool = "the tool frame" if robot.tool is not None else "the last link's COM frame (no tool)"
    programs = _frame_programs(model, frame_kinematics(robot, model.q, model.qd), "", tool)
    for frame in robot.frames:
        kin = frame_kinematics(robot, model.q, model.qd, link=frame.link, home=frame.home,
                               prefix=f"k_{frame.name}_")
        what = f"frame {frame.name} (on link {robot.joints[frame.link].link.name})"
        programs += _frame_programs(model, kin, f"_{frame.name}", what)
    return programs


def _frame_programs(model: DynamicsModel, kin: FrameKinematics, suffix: str,
                    what: str) -> list[Program]:
    """The five functions of one frame, named ``<function><suffix>``."""
    n = model.robot.dof
    definitions = [*trig_definitions(model.robot, model.q), *kin.definitions]
    args = {
        "q": (Argument("q", (n,), "joint positions [rad or m]"), model.q),
        "qd": (Argument("qd", (n,), "joint velocities"), model.qd),
    }
    params = set(model.params)

    def program(name: str, doc: str, ins: tuple[str, ...], out: Argument, exprs) -> Program:
        exprs = [sp.sympify(e) for e in exprs]
        used = set().union(*(e.free_symbols for e in exprs),
                           *(e.free_symbols for _, e in prune(definitions, exprs)))
        inputs = [args[k] for k in ins]
        if used & params:
            names = ", ".join(str(p) for p in model.params)
            inputs.append((Argument("p", (len(model.params),),
                                    f"runtime parameters ({names})"), model.params))
        return build_program(name + suffix, doc, inputs, definitions, out, exprs)

    programs = [program(
        "forward_kinematics", f"Pose g(q) of {what} in the base frame (4x4 homogeneous).",
        ("q",), Argument("pose", (4, 4)), kin.pose)]
    for frame in FRAMES:
        programs.append(program(f"jacobian_{frame}", _DOCS[frame].replace(
            "the tool frame", what), ("q",), Argument("J", (6, n)), kin.jacobians[frame]))
    programs.append(program(
        "jacobian_dot_qd", f"Jdot(q, qd) qd of {what} at qdd = 0: [angular acc; classical "
        "acc of the origin] in base axes (Pinocchio getFrameClassicalAcceleration, "
        "LOCAL_WORLD_ALIGNED, rows reordered).", ("q", "qd"), Argument("a", (6,)), kin.bias))
    return programs
