"""Build a Pinocchio model from a robot description through Pinocchio's own API.

Independent of kanegen's kinematics: each joint becomes a Pinocchio joint placed at
a point of its axis with the base orientation (so joint frames at home are pure
translations), each link a ``pin.Inertia`` expressed in that joint frame.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import sympy as sp

from codegen.robot import Robot


def _values(robot: Robot, overrides=None) -> dict:
    return {p.symbol: sp.Float(v, 17) for p, v in
            zip(robot.parameters, robot.values(overrides).values(), strict=True)}


def _num(expr, subs) -> np.ndarray:
    return np.array(sp.sympify(expr).xreplace(subs).evalf(17), dtype=float)


def pinocchio_model(robot: Robot, overrides=None) -> pin.Model:
    """A ``pin.Model`` of ``robot`` at the given parameter values."""
    subs = _values(robot, overrides)
    model = pin.Model()
    parent, previous = 0, np.zeros(3)
    for joint in robot.joints:
        axis = _num(joint.axis, subs).ravel()
        if joint.type == "revolute":
            origin = _num(joint.point, subs).ravel()
            joint_model = pin.JointModelRevoluteUnaligned(*axis)
        else:
            origin = previous
            joint_model = pin.JointModelPrismaticUnaligned(*axis)
        placement = pin.SE3(np.eye(3), origin - previous)
        parent = model.addJoint(parent, joint_model, placement, joint.name)
        link = joint.link
        rot = _num(link.rotation, subs)
        inertia = rot @ _num(link.inertia, subs) @ rot.T
        com = _num(link.com, subs).ravel() - origin
        model.appendBodyToJoint(
            parent, pin.Inertia(float(_num(link.mass, subs)), com, inertia),
            pin.SE3.Identity())
        previous = origin
    model.gravity.linear = _num(robot.gravity, subs).ravel()
    return model


def dynamics(model: pin.Model, q, qd, qdd) -> dict[str, np.ndarray]:
    """M, C, G, h, τ and q̈ = aba(q, q̇, τ) from Pinocchio at one state."""
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    tau = pin.rnea(model, data, q, qd, qdd).copy()
    return {
        "M": mass,
        "C": pin.computeCoriolisMatrix(model, data, q, qd).copy(),
        "G": pin.computeGeneralizedGravity(model, data, q).copy(),
        "h": pin.nonLinearEffects(model, data, q, qd).copy(),
        "tau": tau,
        "qdd": pin.aba(model, data, q, qd, tau).copy(),
    }
