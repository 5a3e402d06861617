"""Pinocchio's counterparts of the contact functions (the specs' ``pinocchio``).

Each is evaluated on the robot's declared contacts as ``RigidConstraintModel`` objects
(``CONTACT_3D`` for a point, ``CONTACT_6D`` for a 6d contact, placed at the contact
frame's joint with the frame's placement, reference frame LOCAL): ``constraint_rows``
says which of Pinocchio's outputs have the contacts' rows.
The C++ statements run in the bench's Pinocchio loop
(``sim/bench/templates/pinocchio_loop.cpp.j2``), whose helpers they name:

- ``contact_jacobian(model, data, q)``: ``computeJointJacobians``,
  ``updateFramePlacements``, then ``getFrameJacobian(LOCAL)`` of each contact frame (a
  point's 3 linear rows, a 6d contact's 6) into ``g_contact_jacobian``;
- ``contact_drift(model, data, q, v)``: ``forwardKinematics`` with a = 0, then a point's
  ``getFrameClassicalAcceleration(LOCAL).linear()``, a 6d contact's
  ``getFrameAcceleration(LOCAL)`` into ``g_contact_drift``;
- ``constraintDynamics`` (after ``initConstraintDynamics``, done once outside the timed
  loop; default ``ProximalSettings``: mu = 0, one iteration, as Pinocchio's Python
  binding) into ``data.ddq`` and ``data.lambda_c``;
- ``constraintDynamics`` on ``g_corrected_models`` (the same contacts with a Baumgarte
  corrector, Kp = 0, Kd = :data:`BAUMGARTE_KD`): ``contact_dynamics_corrected``'s
  counterpart, whose ``correction`` input the bench sets to what that corrector
  prescribes, −Kd J v (Pinocchio's −Kd times the contact velocity error; with Kp = 0 the
  placement error, measured from the world origin, drops out);
- ``impulseDynamics`` (restitution 0, the default ``ProximalSettings``) into
  ``data.dq_after`` and ``data.impulse_c``;
- ``computeConstraintDynamicsDerivatives`` after ``constraintDynamics`` into
  ``data.ddq_dq``, ``ddq_dv``, ``ddq_dtau``, ``dlambda_dq``, ``dlambda_dv``,
  ``dlambda_dtau``.

``contact_ours({plain...}, {contact rows...})`` (the C++ ``out``) flattens its matrices
row-major in that order, each 6d contact's rows of the second group turned from
Pinocchio's [v; w] (force: [f; n]) to kanegen's [w; v] ([n; f]). The Python calls are
:mod:`sim.bench.contacts`' (the generator never imports the tools: names only here).
"""

from __future__ import annotations

from codegen.emit.function_spec import Pinocchio

_ARGS = "g_contact_models, g_contact_datas"
_DYNAMICS = f"pinocchio::constraintDynamics(model, data, s.q[k], s.qd[k], s.tau[k], {_ARGS})"
#: The Baumgarte Kd (1/s) of the corrected counterpart's constraint models (Kp = 0).
BAUMGARTE_KD = 10.0

CONTACT_JACOBIAN = Pinocchio(
    "getFrameJacobian", "contact_jacobian(model, data, s.q[k])", "g_contact_jacobian",
    "contact_ours({}, {g_contact_jacobian})", constraint_rows=(True,),
    note="pin.computeJointJacobians + getFrameJacobian(LOCAL) per contact")
CONTACT_DRIFT = Pinocchio(
    "getFrameClassicalAcceleration", "contact_drift(model, data, s.q[k], s.qd[k])",
    "g_contact_drift", "contact_ours({}, {g_contact_drift})", constraint_rows=(True,),
    note="pin.forwardKinematics(q, v, 0) + getFrame(Classical)Acceleration per contact")
CONTACT_DYNAMICS = Pinocchio(
    "constraintDynamics", _DYNAMICS, "data.ddq", "contact_ours({data.ddq}, {data.lambda_c})",
    constraint_rows=(False, True), note="pin.constraintDynamics (RigidConstraintModel, LOCAL)")
CONTACT_DYNAMICS_CORRECTED = Pinocchio(
    "constraintDynamics", "pinocchio::constraintDynamics(model, data, s.q[k], s.qd[k], "
    "s.tau[k], g_corrected_models, g_corrected_datas)", "data.ddq",
    "contact_ours({data.ddq}, {data.lambda_c})", constraint_rows=(False, True),
    note=f"pin.constraintDynamics, Baumgarte Kp = 0, Kd = {BAUMGARTE_KD:g}",
    baumgarte_kd=BAUMGARTE_KD)
IMPULSE_DYNAMICS = Pinocchio(
    "impulseDynamics", f"pinocchio::impulseDynamics(model, data, s.q[k], s.qd[k], {_ARGS}, "
    "0.0, g_proximal)", "data.dq_after", "contact_ours({data.dq_after}, {data.impulse_c})",
    constraint_rows=(False, True), note="pin.impulseDynamics (restitution 0)")
#: For ``contact_dynamics_derivatives(q, qd, tau)`` -> (dqdd/dq, dqdd/dv, dqdd/dtau,
#: dlam/dq, dlam/dv, dlam/dtau), derivatives with respect to q on its tangent.
CONTACT_DYNAMICS_DERIVATIVES = Pinocchio(
    "computeConstraintDynamicsDerivatives",
    f"{_DYNAMICS}; pinocchio::computeConstraintDynamicsDerivatives(model, data, {_ARGS})",
    "data.ddq_dq", "contact_ours({data.ddq_dq, data.ddq_dv, data.ddq_dtau}, "
    "{data.dlambda_dq, data.dlambda_dv, data.dlambda_dtau})",
    constraint_rows=(False, False, False, True, True, True),
    note="pin.constraintDynamics + computeConstraintDynamicsDerivatives")
