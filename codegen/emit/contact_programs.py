"""The contact functions of a robot that declares contacts, as Programs (one CSE each).

==========================  ===================  ========================================
function                    inputs               outputs and value
==========================  ===================  ========================================
contact_jacobian            q, p                 J (m, nv): the contacts' rows, each in
                                                 its frame (point: v; 6d: [ω; v])
contact_drift               q, qd, p             gamma (m,): J̇v at q̈ = 0 (point:
                                                 classical; 6d: spatial, LOCAL)
contact_dynamics            q, qd, tau, p        qdd (nv,), lam (m,):
                                                 M q̈ + h = τ + Jᵀ λ, J q̈ + J̇v = 0
contact_dynamics_corrected  q, qd, tau,          the same with J q̈ + J̇v = correction
                            correction, p        (Baumgarte: −K_d J v − K_p e)
impulse_dynamics            q, qd, p             qd_plus (nv,), impulse (m,): a touchdown
                                                 at q from v⁻ = qd, M (v⁺ − v⁻) = Jᵀ Λ,
                                                 J v⁺ = 0
==========================  ===================  ========================================

and, with ``--derivatives`` (the family ``contact_derivatives``),
``contact_dynamics_derivatives(q, qd, tau, p)`` → ∂q̈/∂q, ∂q̈/∂v, ∂q̈/∂τ (nv × nv) and
∂λ/∂q, ∂λ/∂v, ∂λ/∂τ (m × nv), ∂/∂q along q's tangent (:mod:`codegen.contact_derivatives`).

Generated for a floating robot with :attr:`codegen.robot.Robot.contacts` (``[[contact]]``
in a TOML file, ``--contact FRAME[=point|6d]`` for a URDF, ``Shipped.contacts``); m is
3 per point contact and 6 per 6d one, rows in declaration order. Conventions, signs and
the elimination: :mod:`codegen.contacts`. ``p`` is an input of ``contact_dynamics`` when
the robot has runtime parameters (g), of the others only when their values use one.
"""

from __future__ import annotations

import sympy as sp

from codegen.contact_derivatives import contact_dynamics_derivatives
from codegen.contacts import ContactSolver, contact_kinematics
from codegen.emit import contact_counterparts
from codegen.emit.function_spec import JOINT_TERMS, Family, FunctionSpec, Output, standard_inputs
from codegen.emit.program import Program, RowSolve, build_outputs, build_program, prune
from codegen.joints import free_flyer as ff
from codegen.model import Definitions, DynamicsModel
from codegen.symbols import trig_definitions, vector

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
CONTACT_DYNAMICS_CORRECTED = FunctionSpec(
    "contact_dynamics_corrected", "contact_dynamics with a prescribed contact acceleration: "
    "M qdd + h = tau + J^T lam, J qdd + gamma = correction. Baumgarte stabilisation: "
    "correction = -Kd (J qd) - Kp e, e the contacts' position error in their frames "
    "(Pinocchio's corrector Kp, Kd); correction = 0 is contact_dynamics.",
    ("q", "qd", "tau", "correction"),
    (Output("qdd", ("n",)), Output("lam", ("m",))), symbol="q̈_c,b", terms=JOINT_TERMS,
    pinocchio=contact_counterparts.CONTACT_DYNAMICS_CORRECTED, bench=True)
IMPULSE_DYNAMICS = FunctionSpec(
    "impulse_dynamics", "Impulse of a touchdown (restitution 0): the velocity qd_plus just "
    "after the contacts close at q from qd just before, J qd_plus = 0 and "
    "M (qd_plus - qd) = J^T impulse; impulse on the robot in each contact's frame "
    "(Pinocchio's impulseDynamics, data.impulse_c, 6d halves swapped). A restitution e: "
    "qd + (1 + e) (qd_plus - qd), (1 + e) impulse.", ("q", "qd"),
    (Output("qd_plus", ("n",)), Output("impulse", ("m",))), symbol="v⁺",
    pinocchio=contact_counterparts.IMPULSE_DYNAMICS, bench=True)
_BLOCKS = (("dq", "dq_j (tangent)"), ("dqd", "dqd_j"), ("dtau", "dtau_j"))
CONTACT_DYNAMICS_DERIVATIVES = FunctionSpec(
    "contact_dynamics_derivatives", "Derivatives of contact_dynamics: dqdd/dq (along q's "
    "tangent, as integrate), dqdd/dqd, dqdd/dtau, dlam/dq, dlam/dqd, dlam/dtau; from the "
    "KKT system's derivative with the solution's factors (Pinocchio's "
    "computeConstraintDynamicsDerivatives, LOCAL).", ("q", "qd", "tau"),
    tuple(Output(f"d{out}_{x}", (rows, "n"), f"d{out}_i/{doc}")
          for out, rows in (("qdd", "n"), ("lam", "m")) for x, doc in _BLOCKS),
    symbol="∂q̈_c", terms=JOINT_TERMS,
    pinocchio=contact_counterparts.CONTACT_DYNAMICS_DERIVATIVES, bench=True)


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
    solver = ContactSolver(model.M, robot.velocity_parents, joint_kin.jacobian, m, defs)
    qdd, lam = solver.solve([t - h for t, h in zip(tau, model.h, strict=True)],
                            [-g for g in joint_kin.drift])
    solved = [*model.definitions, *defs.definitions]
    dynamics = build_outputs(
        CONTACT_DYNAMICS.name, f"{CONTACT_DYNAMICS.summary} Contacts: {where}.",
        inputs.of(CONTACT_DYNAMICS), solved,
        [(CONTACT_DYNAMICS.output(0, n=n, m=m), qdd),
         (CONTACT_DYNAMICS.output(1, n=n, m=m), lam)])

    # The same with the contacts' acceleration prescribed (Baumgarte).
    correction = vector("a_c", m)
    corrected_inputs = inputs.plus(
        "correction", "the contacts' prescribed acceleration J qdd + gamma (m,), rows as lam",
        correction)
    corrected_defs = Definitions(prefix="cb")
    corrected_defs.know(solved)
    qdd_b, lam_b = solver.solve([t - h for t, h in zip(tau, model.h, strict=True)],
                                [a - g for a, g in zip(correction, joint_kin.drift,
                                                       strict=True)], corrected_defs)
    corrected = build_outputs(
        CONTACT_DYNAMICS_CORRECTED.name,
        f"{CONTACT_DYNAMICS_CORRECTED.summary} Contacts: {where}.",
        corrected_inputs.of(CONTACT_DYNAMICS_CORRECTED),
        [*solved, *corrected_defs.definitions],
        [(CONTACT_DYNAMICS_CORRECTED.output(0, n=n, m=m), qdd_b),
         (CONTACT_DYNAMICS_CORRECTED.output(1, n=n, m=m), lam_b)])

    # The impulse with the same factors: (v⁺ − v⁻, Λ) = solve(0, −J v⁻).
    jump = Definitions(prefix="im")
    closing = [-sum((joint_kin.jacobian[a * n + j] * model.qd[j] for j in range(n)), sp.S.Zero)
               for a in range(m)]
    change, impulse = solver.solve([sp.S.Zero] * n, closing, jump)
    after = [v + d for v, d in zip(model.qd, change, strict=True)]
    jumped = [*solved, *jump.definitions]
    used = set().union(*(e.free_symbols for e in [*after, *impulse]),
                       *(e.free_symbols for _, e in prune(jumped, [*after, *impulse])))
    impulse_program = build_outputs(
        IMPULSE_DYNAMICS.name, f"{IMPULSE_DYNAMICS.summary} Contacts: {where}.",
        inputs.of(IMPULSE_DYNAMICS, with_p=bool(used & params)), jumped,
        [(IMPULSE_DYNAMICS.output(0, n=n, m=m), after),
         (IMPULSE_DYNAMICS.output(1, n=n, m=m), impulse)])
    return [kinematic(CONTACT_JACOBIAN, kin.jacobian), kinematic(CONTACT_DRIFT, kin.drift),
            dynamics, corrected, impulse_program]


def contact_derivative_programs(model: DynamicsModel) -> list[Program]:
    """``contact_dynamics_derivatives`` of a robot with contacts (none without)."""
    robot = model.robot
    if not robot.contacts:
        return []
    n, m = robot.nv, robot.contact_rows
    where = ", ".join(f"{name} ({kind})" for name, kind in robot.contacts)
    inputs = standard_inputs(model.q, model.qd, model.qdd, model.params)
    spec = CONTACT_DYNAMICS_DERIVATIVES
    defs = Definitions(prefix="cd")
    defs.know(model.definitions)
    kin = contact_kinematics(robot, model.q, model.qd, defs)
    result = contact_dynamics_derivatives(model, inputs.arguments["tau"][1], kin, defs)
    blocks = [*result.dqdd, *result.dlam]
    return [build_outputs(
        spec.name, f"{spec.summary} Contacts: {where}.", inputs.of(spec),
        result.definitions,
        [(spec.output(k, n=n, m=m), [x for row in block for x in row])
         for k, block in enumerate(blocks)], cse=False,
        solves=(RowSolve.of_steps((0, 1, 2), (3, 4, 5), n + m, n, result.steps),))]


CONTACTS = Family("contacts", (CONTACT_JACOBIAN, CONTACT_DRIFT, CONTACT_DYNAMICS,
                               CONTACT_DYNAMICS_CORRECTED, IMPULSE_DYNAMICS),
                  contact_programs, floating=True, fixed=False)
CONTACT_DERIVATIVES = Family("contact_derivatives", (CONTACT_DYNAMICS_DERIVATIVES,),
                             contact_derivative_programs, opt_in="derivatives",
                             floating=True, fixed=False)
