"""Pinocchio's contact functions from Python: the bench's references and its ``pinocchio``
python-call rows of ``contact_jacobian``, ``contact_drift``, ``contact_dynamics``,
``contact_dynamics_corrected``, ``impulse_dynamics`` (and ``contact_dynamics_derivatives``
once generated).

The model is :func:`sim.pinocchio_model.pinocchio_model`'s with the robot's frames
(:func:`sim.pinocchio_model.add_robot_frames`); each declared contact
(:attr:`codegen.robot.Robot.contacts`) is a ``pin.RigidConstraintModel`` (``CONTACT_3D``
for a point, ``CONTACT_6D`` for a 6d contact) at its frame's joint with the frame's
placement, reference frame LOCAL, as ``tests/test_contacts.py`` builds them;
``initConstraintDynamics`` runs once, when the counterparts are built (the C++ loop's
are built the same way, :mod:`codegen.emit.contact_counterparts`). A counterpart with a
Baumgarte corrector (``Pinocchio.baumgarte_kd``) runs on copies of those models with
Kp = 0 and that Kd; :func:`baumgarte_correction` is the ``correction`` input that makes
``contact_dynamics_corrected`` its equal, −Kd J v.

A call (by the counterpart's algorithm, ``Pinocchio.python``) returns Pinocchio's outputs
as they are (a tuple); :func:`ours` turns them into the generated function's flat output:
the outputs concatenated row-major, each 6d contact's rows of those with contact rows
(``Pinocchio.constraint_rows``) turned from Pinocchio's [v; w] ([f; n] for a force) into
[w; v] ([n; f]).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from codegen.emit.contact_counterparts import BAUMGARTE_KD, CONTACT_JACOBIAN
from codegen.emit.function_spec import Pinocchio
from codegen.robot import CONTACT_ROWS, Robot


@dataclass
class PinocchioContacts:
    """A robot's Pinocchio model with its contact frames and constraint models."""

    model: Any
    data: Any
    frames: tuple[int, ...]            # the contact frames' ids, declaration order
    kinds: tuple[str, ...]             # "point" | "6d"
    constraint_models: Any             # pin.StdVec_RigidConstraintModel
    constraint_datas: Any
    corrected_models: Any              # the same with Kp = 0, Kd = BAUMGARTE_KD
    corrected_datas: Any


def pinocchio_contacts(robot: Robot) -> PinocchioContacts:
    """The constraint models of ``robot``'s contacts on its Pinocchio model (armature
    included), ``initConstraintDynamics`` done."""
    import pinocchio as pin

    from sim.pinocchio_model import add_robot_frames, pinocchio_model

    types = {"point": pin.ContactType.CONTACT_3D, "6d": pin.ContactType.CONTACT_6D}
    model = pinocchio_model(robot)
    ids = add_robot_frames(model, robot)
    models, datas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
    corrected, corrected_datas = (pin.StdVec_RigidConstraintModel(),
                                  pin.StdVec_RigidConstraintData())
    for name, kind in robot.contacts:
        frame = model.frames[ids[name]]
        for into, into_datas, kd in ((models, datas, 0.0),
                                     (corrected, corrected_datas, BAUMGARTE_KD)):
            constraint = pin.RigidConstraintModel(types[kind], model, frame.parentJoint,
                                                  frame.placement, pin.ReferenceFrame.LOCAL)
            constraint.m_baumgarte_parameters.Kp = 0.0
            constraint.m_baumgarte_parameters.Kd = kd
            into.append(constraint)
            into_datas.append(constraint.createData())
    data = model.createData()
    pin.initConstraintDynamics(model, data, models, datas)
    return PinocchioContacts(model, data, tuple(ids[name] for name, _ in robot.contacts),
                             tuple(kind for _, kind in robot.contacts), models, datas,
                             corrected, corrected_datas)


def baumgarte_correction(contacts: PinocchioContacts, q: np.ndarray,
                         v: np.ndarray) -> np.ndarray:
    """The ``correction`` input (states × m, kanegen's rows) equal to what Pinocchio's
    corrector with Kp = 0 and Kd = ``BAUMGARTE_KD`` prescribes: −Kd J(q) v, J the contacts'
    LOCAL rows (``getFrameJacobian``; a 6d contact's [w; v])."""
    jacobian = python_call(contacts, CONTACT_JACOBIAN)
    order = contact_order(contacts.kinds)
    return np.array([-BAUMGARTE_KD * (jacobian(qk)[0] @ vk)[order]
                     for qk, vk in zip(q, v, strict=True)])


def python_call(contacts: PinocchioContacts, counterpart: Pinocchio) -> Callable[..., tuple]:
    """``counterpart`` (by its algorithm, ``counterpart.python``) as ``f(*state inputs) ->
    tuple`` of its outputs in Pinocchio's layout."""
    import pinocchio as pin

    model, data = contacts.model, contacts.data
    models, datas = contacts.constraint_models, contacts.constraint_datas
    local = pin.ReferenceFrame.LOCAL
    rows = [(f, CONTACT_ROWS[kind]) for f, kind in zip(contacts.frames, contacts.kinds,
                                                       strict=True)]
    zero = np.zeros(model.nv)

    def jacobian(q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return (np.vstack([pin.getFrameJacobian(model, data, f, local)[:m] for f, m in rows]),)

    def drift(q, v):
        pin.forwardKinematics(model, data, q, v, zero)
        return (np.concatenate([
            pin.getFrameClassicalAcceleration(model, data, f, local).linear if m == 3
            else pin.getFrameAcceleration(model, data, f, local).vector for f, m in rows]),)

    def dynamics(q, v, tau):
        return pin.constraintDynamics(model, data, q, v, tau, models, datas), data.lambda_c

    def corrected(q, v, tau, correction):   # Pinocchio's corrector computes `correction`
        qdd = pin.constraintDynamics(model, data, q, v, tau, contacts.corrected_models,
                                     contacts.corrected_datas)
        return qdd, data.lambda_c

    def impulse(q, v):
        return pin.impulseDynamics(model, data, q, v, models, datas, 0.0), data.impulse_c

    def derivatives(q, v, tau):
        pin.constraintDynamics(model, data, q, v, tau, models, datas)
        return tuple(pin.computeConstraintDynamicsDerivatives(model, data, models, datas))

    calls = {"getFrameJacobian": jacobian, "getFrameClassicalAcceleration": drift,
             "constraintDynamics": corrected if counterpart.baumgarte_kd else dynamics,
             "impulseDynamics": impulse,
             "computeConstraintDynamicsDerivatives": derivatives}
    if counterpart.baumgarte_kd and counterpart.baumgarte_kd != BAUMGARTE_KD:
        raise ValueError(f"Pinocchio.baumgarte_kd = {counterpart.baumgarte_kd}: the bench's "
                         f"corrected models have Kd = {BAUMGARTE_KD}; use that")
    if counterpart.python not in calls:
        raise ValueError(f"no contact call for pin.{counterpart.python}; one of "
                         f"{', '.join(calls)}")
    return calls[counterpart.python]


def contact_order(kinds: Sequence[str]) -> np.ndarray:
    """The permutation of the m stacked contact rows from Pinocchio's to kanegen's: a
    point's 3 rows kept, a 6d contact's halves swapped."""
    order, start = [], 0
    for kind in kinds:
        m = CONTACT_ROWS[kind]
        order += list(range(start, start + m)) if m == 3 else [
            *range(start + 3, start + 6), *range(start, start + 3)]
        start += m
    return np.array(order, dtype=int)


def ours(kinds: Sequence[str], counterpart: Pinocchio, value: Sequence) -> np.ndarray:
    """Pinocchio's outputs ``value`` of ``counterpart`` as the generated function's flat
    output (copies, never views of Pinocchio's data)."""
    order = contact_order(kinds)
    parts = [np.asarray(v, dtype=float)[order] if contact else np.asarray(v, dtype=float)
             for v, contact in zip(value, counterpart.constraint_rows, strict=True)]
    return np.concatenate([p.ravel() for p in parts])
