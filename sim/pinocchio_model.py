"""Build a Pinocchio model from a robot description through Pinocchio's own API.

Independent of kanegen's kinematics: each joint becomes a Pinocchio joint placed at
a point of its axis with the base orientation (so joint frames at home are pure
translations), each link a ``pin.Inertia`` expressed in that joint frame.

:func:`model_numbers` gives those numbers as one flat array, the input of the C++
timing loop (``templates/cpp/pinocchio_loop.cpp.j2``), which builds the same model
with the same calls; :func:`pinocchio_model` builds it from Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from codegen.robot import Robot

#: Doubles per joint in :meth:`JointNumbers.flat`: type, axis, translation, mass, com, inertia.
JOINT_FIELDS = 1 + 3 + 3 + 1 + 3 + 9
REVOLUTE, PRISMATIC = 0.0, 1.0


@dataclass(frozen=True)
class JointNumbers:
    """One joint of the Pinocchio model, in its parent joint's frame.

    ``translation`` places the joint frame (base orientation) relative to the parent's;
    ``com`` and ``inertia`` (about the COM, base orientation) describe the link.
    """

    name: str
    prismatic: bool
    axis: np.ndarray
    translation: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray

    def flat(self) -> np.ndarray:
        kind = PRISMATIC if self.prismatic else REVOLUTE
        return np.concatenate([[kind], self.axis, self.translation, [self.mass], self.com,
                               self.inertia.ravel()])


def _values(robot: Robot, overrides=None) -> dict:
    return {p.symbol: sp.Float(v, 17) for p, v in
            zip(robot.parameters, robot.values(overrides).values(), strict=True)}


def _num(expr, subs) -> np.ndarray:
    return np.array(sp.sympify(expr).xreplace(subs).evalf(17), dtype=float)


def joint_numbers(robot: Robot, overrides=None) -> tuple[list[JointNumbers], np.ndarray]:
    """The joints of the Pinocchio model of ``robot`` and the gravity vector."""
    subs = _values(robot, overrides)
    joints, previous = [], np.zeros(3)
    for joint in robot.joints:
        axis = _num(joint.axis, subs).ravel()
        prismatic = joint.type != "revolute"
        origin = previous if prismatic else _num(joint.point, subs).ravel()
        link = joint.link
        rot = _num(link.rotation, subs)
        joints.append(JointNumbers(
            name=joint.name, prismatic=prismatic, axis=axis, translation=origin - previous,
            mass=float(_num(link.mass, subs)), com=_num(link.com, subs).ravel() - origin,
            inertia=rot @ _num(link.inertia, subs) @ rot.T))
        previous = origin
    return joints, _num(robot.gravity, subs).ravel()


def model_numbers(robot: Robot, overrides=None) -> np.ndarray:
    """``[n, gravity (3), joint 1 (JOINT_FIELDS), ...]`` as float64, for the C++ loop."""
    joints, gravity = joint_numbers(robot, overrides)
    return np.concatenate([[float(len(joints))], gravity, *(j.flat() for j in joints)])


def pinocchio_model(robot: Robot, overrides=None):
    """A ``pin.Model`` of ``robot`` at the given parameter values."""
    import pinocchio as pin

    joints, gravity = joint_numbers(robot, overrides)
    model = pin.Model()
    parent = 0
    for j in joints:
        joint_model = (pin.JointModelPrismaticUnaligned(*j.axis) if j.prismatic
                       else pin.JointModelRevoluteUnaligned(*j.axis))
        parent = model.addJoint(parent, joint_model, pin.SE3(np.eye(3), j.translation), j.name)
        model.appendBodyToJoint(parent, pin.Inertia(j.mass, j.com, j.inertia),
                                pin.SE3.Identity())
    model.gravity.linear = gravity
    return model
