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

On a floating base the five are generated too, in the world: q (nq), qd (nv), the
Jacobians (6, nv) with the free-flyer's six columns first (:mod:`codegen.kinematics`).

Conventions and equations: :mod:`codegen.kinematics`. ``p`` (the runtime parameters)
is an input only when the tool frame's kinematics depend on one of them (e.g. planar2's
link lengths); a URDF robot's only parameter, g, does not.
"""

from __future__ import annotations

import sympy as sp

from codegen.emit.function_spec import Family, FunctionSpec, Output, Pinocchio, standard_inputs
from codegen.emit.program import Program, build_program, prune
from codegen.joints import free_flyer as ff
from codegen.kinematics import FRAMES, FrameKinematics, frame_kinematics
from codegen.model import DynamicsModel
from codegen.symbols import trig_definitions

#: The frame's phrase in the summaries, replaced by the frame a program is of.
_TOOL = "the tool frame"
#: Pinocchio's name of each Jacobian frame (its ``ReferenceFrame``).
_PINOCCHIO_FRAMES = {"world": "WORLD", "local": "LOCAL",
                     "local_world_aligned": "LOCAL_WORLD_ALIGNED"}
_DOCS = {
    "world": "Spatial (world) Jacobian of the tool frame: twist [w; v] in base axes, v of "
             "the body point at the base origin (Pinocchio WORLD, rows reordered).",
    "local": "Body Jacobian of the tool frame: twist [w; v] in the tool frame's axes at its "
             "origin (Pinocchio LOCAL, rows reordered).",
    "local_world_aligned": "Jacobian of the tool frame, [w; v] in base axes, v the velocity "
                           "of the tool origin (Pinocchio LOCAL_WORLD_ALIGNED, rows "
                           "reordered).",
}
# The C++ loop reads the element the C loop reads of ours (out[0]: R00, the first
# column's wx, alpha_x), so both loops wait for the same quantity; its g_jacobian is
# zeroed once (on a serial chain every column is the tool's, written each call).
FORWARD_KINEMATICS = FunctionSpec(
    "forward_kinematics", f"Pose g(q) of {_TOOL} in the base frame (4x4 homogeneous).",
    ("q",), (Output("pose", (4, 4)),), symbol="FK",
    reference="sim.kinematics:forward_kinematics",
    pinocchio=Pinocchio("updateFramePlacement",
                        "pinocchio::forwardKinematics(model, data, s.q[k]), "
                        "pinocchio::updateFramePlacement(model, data, g_tool)",
                        "data.oMf[g_tool].rotation()", "data.oMf[g_tool].toHomogeneousMatrix()",
                        tool_frame=True, note="pin.forwardKinematics + updateFramePlacement"),
    bench=True, per_frame=True)
#: Jacobian frame (:data:`codegen.kinematics.FRAMES`) -> the spec of ``jacobian_<frame>``.
JACOBIANS = {frame: FunctionSpec(
    f"jacobian_{frame}", _DOCS[frame], ("q",), (Output("J", (6, "n")),),
    symbol={"world": "J_w", "local": "J_l", "local_world_aligned": "J_lwa"}[frame],
    reference=f"sim.kinematics:jacobian_{frame}",
    pinocchio=Pinocchio("computeFrameJacobian",
                        "pinocchio::computeFrameJacobian(model, data, s.q[k], g_tool, "
                        f"pinocchio::{_PINOCCHIO_FRAMES[frame]}, g_jacobian)",
                        "g_jacobian.row(3)", "angular_first(g_jacobian)",
                        frame=_PINOCCHIO_FRAMES[frame], tool_frame=True, convert="linear_first",
                        note=f"pin.computeFrameJacobian {_PINOCCHIO_FRAMES[frame]}"),
    bench=True, per_frame=True) for frame in FRAMES}
JACOBIAN_DOT_QD = FunctionSpec(
    "jacobian_dot_qd", f"Jdot(q, qd) qd of {_TOOL} at qdd = 0: [angular acc; classical acc "
    "of the origin] in base axes (Pinocchio getFrameClassicalAcceleration, "
    "LOCAL_WORLD_ALIGNED, rows reordered).", ("q", "qd"), (Output("a", (6,)),), symbol="J̇q̇",
    reference="sim.kinematics:jacobian_dot_qd",
    pinocchio=Pinocchio("getFrameClassicalAcceleration",
                        "pinocchio::forwardKinematics(model, data, s.q[k], s.qd[k], g_zero), "
                        "g_acceleration = pinocchio::getFrameClassicalAcceleration(model, data, "
                        "g_tool, pinocchio::LOCAL_WORLD_ALIGNED)", "g_acceleration.angular()",
                        "angular_first(g_acceleration.toVector())",
                        frame="LOCAL_WORLD_ALIGNED", tool_frame=True, convert="linear_first",
                        note="pin.forwardKinematics(q, v, 0) + getFrameClassicalAcceleration "
                             "LWA"),
    bench=True, per_frame=True)


def kinematics_programs(model: DynamicsModel) -> list[Program]:
    """``forward_kinematics``, the three ``jacobian_<frame>`` and ``jacobian_dot_qd`` of the
    tool frame, then the same five suffixed ``_<name>`` for each frame on request."""
    robot = model.robot
    tool = _TOOL if robot.tool is not None else "the last link's COM frame (no tool)"
    programs = _frame_programs(model, frame_kinematics(robot, model.q, model.qd), "", tool)
    for frame in robot.frames:
        kin = frame_kinematics(robot, model.q, model.qd, link=frame.link, home=frame.home,
                               prefix=f"k_{frame.name}_")
        body = robot.base if frame.link < 0 else robot.joints[frame.link].link
        what = f"frame {frame.name} (on link {body.name})"
        programs += _frame_programs(model, kin, f"_{frame.name}", what)
    return programs


def _on_floating_base(summary: str) -> str:
    """A summary as it reads on a floating base: the world's axes, not the base's, and
    the base's six columns first (v's order)."""
    summary = summary.replace("base frame", "world frame").replace("base axes", "world axes")
    summary = summary.replace("the base origin", "the world origin")
    if summary.startswith(("Spatial", "Body", "Jacobian")):
        summary += " Columns in v's order: the free-flyer's six (v_b, w_b) first."
    return summary


def _frame_programs(model: DynamicsModel, kin: FrameKinematics, suffix: str,
                    what: str) -> list[Program]:
    """The five functions of one frame, named ``<function><suffix>``."""
    robot = model.robot
    n = robot.nv
    trig = (trig_definitions(robot, model.q[ff.NQ:], first=ff.NQ) if robot.floating
            else trig_definitions(robot, model.q))
    definitions = [*trig, *kin.definitions]
    inputs = standard_inputs(model.q, model.qd, params=model.params)
    params = set(model.params)

    def program(spec: FunctionSpec, exprs) -> Program:
        exprs = [sp.sympify(e) for e in exprs]
        used = set().union(*(e.free_symbols for e in exprs),
                           *(e.free_symbols for _, e in prune(definitions, exprs)))
        summary = spec.summary.replace(_TOOL, what)
        if robot.floating:
            summary = _on_floating_base(summary)
        return build_program(spec.name + suffix, summary,
                             inputs.of(spec, with_p=bool(used & params)), definitions,
                             spec.output(n=n), exprs)

    return [program(FORWARD_KINEMATICS, kin.pose),
            *(program(JACOBIANS[frame], kin.jacobians[frame]) for frame in FRAMES),
            program(JACOBIAN_DOT_QD, kin.bias)]


KINEMATICS = Family("kinematics", (FORWARD_KINEMATICS, *JACOBIANS.values(), JACOBIAN_DOT_QD),
                    kinematics_programs, floating=True)
