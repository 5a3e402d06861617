"""The task-space FNTSM law of a robot, as a Program (one CSE).

===================  ===========================================  ======  ===================
function             inputs                                       output  equation
===================  ===========================================  ======  ===================
task_fntsm_torque    q, qd, x_ref, xd_ref, xdd_ref, gains, p      (n,)    τ = M q̈_cmd + h
===================  ===========================================  ======  ===================

Generated for every fixed-base serial arm with n ≥ 3 joints and a tool frame
(``Robot.tool``): the task is the tool origin's world position, so without a declared
tool (general7: the last link's COM) there is no tool to steer, and a tree (a hand) has
no one tool. The law (surface, derivation, the damped pseudo-inverse, the gains layout)
is :mod:`codegen.task_control`'s; its kinematics are :func:`codegen.kinematics.frame_kinematics`
of the tool frame (the generated ``forward_kinematics``, ``jacobian_local_world_aligned``
and ``jacobian_dot_qd``), its τ the model's inverse dynamics at q̈ = q̈_cmd, so M, h,
friction and armature are the model's (as ``fntsm_torque``).

One CSE over the kinematics, the law and the model's definitions: the model's block is
not shared here (the kinematics read the joints' sines, which the block defines), so the
program is pruned and simplified on its own.
"""

from __future__ import annotations

from codegen.emit.function_spec import JOINT_TERMS, Family, FunctionSpec, Output, standard_inputs
from codegen.emit.program import Program, build_program
from codegen.kinematics import frame_kinematics
from codegen.model import DynamicsModel
from codegen.robot import Robot
from codegen.symbols import trig_definitions, vector
from codegen.task_control import TaskGainSymbols, task_law
from codegen.task_gains import MIN_DOF, TASK_FUNCTION, TASK_GAINS_LAYOUT, TASK_ROWS

TASK_FNTSM_TORQUE = FunctionSpec(
    TASK_FUNCTION, "Task-space FNTSM torque on the tool position (world frame), damped "
    "pseudo-inverse, on the model's M and h.",
    ("q", "qd", "x_ref", "xd_ref", "xdd_ref", "gains"), (Output("tau", ("n",)),),
    symbol="TFNTSM", terms=JOINT_TERMS)


def has_task_law(robot: Robot) -> bool:
    """Whether ``robot`` gets ``task_fntsm_torque``: a fixed-base serial chain of
    :data:`~codegen.task_gains.MIN_DOF` joints or more with a tool frame."""
    return (not robot.floating and robot.is_chain and robot.dof >= MIN_DOF
            and robot.tool is not None)


def task_control_programs(model: DynamicsModel) -> list[Program]:
    """``task_fntsm_torque`` of ``model`` (see the module docstring)."""
    robot = model.robot
    n = robot.dof
    kin = frame_kinematics(robot, model.q, model.qd, prefix="tk")
    position = [kin.pose[4 * a + 3] for a in range(TASK_ROWS)]
    lwa = kin.jacobians["local_world_aligned"]
    jacobian = [[lwa[(3 + a) * n + j] for j in range(n)] for a in range(TASK_ROWS)]
    bias = list(kin.bias[3:])
    refs = {name: vector(name, TASK_ROWS) for name in ("x_ref", "xd_ref", "xdd_ref")}
    gains = TaskGainSymbols.make()
    law = task_law(position, jacobian, bias, model.qd, refs["x_ref"], refs["xd_ref"],
                   refs["xdd_ref"], gains)
    trig = trig_definitions(robot, model.q)
    if list(model.definitions[:len(trig)]) != trig:
        raise ValueError(f"{robot.name}: the model's definitions do not start with the "
                         "joints' sines and cosines; the task law cannot share them")
    definitions = [*trig, *kin.definitions, *law.definitions,
                   *zip(model.qdd, law.acceleration, strict=True),
                   *model.definitions[len(trig):]]
    inputs = (standard_inputs(model.q, model.qd, model.qdd, model.params)
              .plus("x_ref", "reference tool position, world frame [m]", refs["x_ref"])
              .plus("xd_ref", "reference tool velocity [m/s]", refs["xd_ref"])
              .plus("xdd_ref", "reference tool acceleration [m/s^2]", refs["xdd_ref"])
              .plus("gains", f"gains {TASK_GAINS_LAYOUT}; phi <= 0: sgn(s), phi > 0: "
                    "sat(s/phi); damping lambda >= 0 [m], null_damping k_n >= 0 [1/s]",
                    gains.flat))
    doc = ("Task-space FNTSM torque on the tool origin x (world frame): tau = M qdd_cmd + "
           "C qd + G, qdd_cmd = J+ (a - Jdot qd) - (I - J+ J) k_n qd, J+ = J^T (J J^T + "
           "lambda^2 I)^-1, a = xdd_ref + u + K sw(s), s = e1 + beta sig(e1)^r + c "
           "sig(e2)^(p/q), u = (q/p) c^-1 (1 + r beta |e1|^(r-1)) sig(e2)^(2-p/q), "
           "e1 = x_ref - x, e2 = xd_ref - J qd.")
    if robot.has_friction or robot.has_armature:
        doc += " The model terms M and h include the joints' armature and friction."
    spec = TASK_FNTSM_TORQUE
    return [build_program(spec.name, doc, inputs.of(spec), definitions, spec.output(n=n),
                          list(model.tau))]


TASK_CONTROL = Family("task_control", (TASK_FNTSM_TORQUE,), task_control_programs,
                      when=has_task_law)
