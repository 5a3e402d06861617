"""The contact functions of a robot that declares contacts, as Programs (one CSE each).

================  =============  =====================  ===================================
function          inputs         outputs                value
================  =============  =====================  ===================================
contact_jacobian  q, p           J (m, nv)              the contacts' rows, each in its
                                                        frame (point: v; 6d: [ω; v])
contact_drift     q, qd, p       gamma (m,)             J̇v at q̈ = 0 (point: classical;
                                                        6d: spatial acceleration, LOCAL)
contact_dynamics  q, qd, tau, p  qdd (nv,), lam (m,)    M q̈ + h = τ + Jᵀ λ, J q̈ + J̇v = 0
================  =============  =====================  ===================================

Generated for a floating robot with :attr:`codegen.robot.Robot.contacts` (``[[contact]]``
in a TOML file, ``--contact FRAME[=point|6d]`` for a URDF, ``Shipped.contacts``); m is
3 per point contact and 6 per 6d one, rows in declaration order. Conventions, signs and
the elimination: :mod:`codegen.contacts`. ``p`` is an input of ``contact_dynamics`` when
the robot has runtime parameters (g), of the other two only when their values use one.
"""

from __future__ import annotations

import sympy as sp

from codegen.contacts import contact_dynamics, contact_kinematics
from codegen.emit import contact_counterparts
from codegen.emit.function_spec import JOINT_TERMS, Family, FunctionSpec, Output, standard_inputs
from codegen.emit.program import Program, build_outputs, build_program, prune
from codegen.joints import free_flyer as ff
from codegen.model import Definitions, DynamicsModel
from codegen.symbols import trig_definitions

CONTACT_JACOBIAN = FunctionSpec(
    "contact_jacobian", "Contact Jacobian J(q), the contacts' rows stacked in declaration "
    "order, each in its own frame (Pinocchio LOCAL): a point contact's 3 rows the frame "
    "origin's linear velocity, a 6d contact's 6 rows its twist [w; v] (Pinocchio's "
    "CONTACT_6D rows [v; w] swapped). Columns in v's order.", ("q",),
    (Output("J", ("m", "n")),), symbol="J_c", pinocchio=contact_counterparts.CONTACT_JACOBIAN,
    bench=True)
CONTACT_DRIFT = FunctionSpec(
    "contact_drift", "Contact drift gamma = Jdot(q, v) v at qdd = 0, as pin.constraintDynamics "
    "uses it: a point contact's classical acceleration of the frame origin, a 6d "
    "contact's spatial acceleration [alpha; a] in its frame (LOCAL).", ("q", "qd"),
    (Output("gamma", ("m",)),), symbol="γ_c", pinocchio=contact_counterparts.CONTACT_DRIFT,
    bench=True)
CONTACT_DYNAMICS = FunctionSpec(
    "contact_dynamics", "Constrained forward dynamics: M qdd + h = tau + J^T lam, "
    "J qdd + gamma = 0; lam the contact forces (6d: [moment; force]) on the robot in each "
    "contact's frame (Pinocchio's data.lambda_c, 6d halves swapped). Tree LTDL sweeps of "
    "M, dense LDL^T of the m x m Schur complement J M^-1 J^T.", ("q", "qd", "tau"),
    (Output("qdd", ("n",)), Output("lam", ("m",))), symbol="q̈_c", terms=JOINT_TERMS,
    pinocchio=contact_counterparts.CONTACT_DYNAMICS, bench=True)


def contact_programs(model: DynamicsModel) -> list[Program]:
    """``contact_jacobian``, ``contact_drift`` and ``contact_dynamics`` of a robot with
    contacts (none without)."""
    robot = model.robot
    if not robot.contacts:
        return []
    n, m = robot.nv, robot.contact_rows
    where = ", ".join(f"{name} ({kind})" for name, kind in robot.contacts)
    inputs = standard_inputs(model.q, model.qd, model.qdd, model.params)
    params = set(model.params)

    trig = trig_definitions(robot, model.q[ff.NQ:], first=ff.NQ)
    kin = contact_kinematics(robot, model.q, model.qd)
    definitions = [*trig, *kin.definitions]

    def kinematic(spec: FunctionSpec, exprs) -> Program:
        exprs = [sp.sympify(e) for e in exprs]
        used = set().union(*(e.free_symbols for e in exprs),
                           *(e.free_symbols for _, e in prune(definitions, exprs)))
        return build_program(spec.name, f"{spec.summary} Contacts: {where}.",
                             inputs.of(spec, with_p=bool(used & params)), definitions,
                             spec.output(n=n, m=m), exprs)

    # The dynamics: the contacts' kinematics defined on top of the model's (its joint
    # frames and base rotation are known, not defined again), then the elimination.
    defs = Definitions(prefix="cd")
    defs.know(model.definitions)
    tau = inputs.arguments["tau"][1]
    joint_kin = contact_kinematics(robot, model.q, model.qd, defs)
    qdd, lam = contact_dynamics(model.M, [t - h for t, h in zip(tau, model.h, strict=True)],
                                robot.velocity_parents, joint_kin, defs)
    dynamics = build_outputs(
        CONTACT_DYNAMICS.name, f"{CONTACT_DYNAMICS.summary} Contacts: {where}.",
        inputs.of(CONTACT_DYNAMICS), [*model.definitions, *defs.definitions],
        [(CONTACT_DYNAMICS.output(0, n=n, m=m), qdd),
         (CONTACT_DYNAMICS.output(1, n=n, m=m), lam)])
    return [kinematic(CONTACT_JACOBIAN, kin.jacobian), kinematic(CONTACT_DRIFT, kin.drift),
            dynamics]


CONTACTS = Family("contacts", (CONTACT_JACOBIAN, CONTACT_DRIFT, CONTACT_DYNAMICS),
                  contact_programs, floating=True, fixed=False)
