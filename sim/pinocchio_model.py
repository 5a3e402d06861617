"""Build a Pinocchio model from a robot description through Pinocchio's own API.

Independent of kanegen's kinematics: each joint becomes Pinocchio's fastest joint type,
its kind's joint about its frame's z axis (``pinocchio_joint``: ``JointModelRZ``,
``JointModelPZ``), its frame placed on the joint axis at home and turned so that z is
the axis (keeping the parent's x where it can: no turn when the axes agree); each link a
``pin.Inertia`` expressed in its joint's frame. This is the model Pinocchio's URDF
parser builds from a URDF whose joint axes are z.

Trees: joint i is added on its parent λ(i)'s joint (Pinocchio joint id λ(i) + 1, the
universe 0 for the base), its placement in that parent joint's frame; a prismatic
joint's frame sits at its parent joint frame's origin. The robot's depth-first joint
order is Pinocchio's, so joint i is Pinocchio joint i + 1 and velocity index i.

:func:`model_numbers` gives those numbers as one flat array, the input of the C++
timing loop (``sim/bench/templates/pinocchio_loop.cpp.j2``), which builds the same model
with the same calls; :func:`pinocchio_model` builds it from Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from codegen.joints import JointKind
from codegen.robot import Robot

#: Doubles per joint in :meth:`JointNumbers.flat`: the kind's ``pinocchio_code``, rotation,
#: translation, mass, com, inertia (matrices row-major), parent (λ(i), −1: the base).
JOINT_FIELDS = 1 + 9 + 3 + 1 + 3 + 9 + 1


@dataclass(frozen=True)
class JointNumbers:
    """One joint of the Pinocchio model: its placement in its parent joint's frame
    (``rotation``, ``translation``), its kind (moving about the local z axis), its link's
    mass, ``com`` and ``inertia`` (about the COM) in the joint's frame, and ``parent``, the
    index λ(i) of the joint it is mounted on (−1: the base)."""

    name: str
    kind: JointKind
    rotation: np.ndarray
    translation: np.ndarray
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    parent: int

    def flat(self) -> np.ndarray:
        return np.concatenate([[float(self.kind.pinocchio_code)], self.rotation.ravel(),
                               self.translation, [self.mass], self.com, self.inertia.ravel(),
                               [float(self.parent)]])


def axis_frame(frame: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """An orthonormal frame whose z is the unit ``axis``, its x the parent ``frame``'s x
    (or y, if x is nearly along the axis) made orthogonal to it: ``frame`` itself when
    its z is the axis. Gram-Schmidt, well conditioned for any axis."""
    x = frame[:, 0] if abs(frame[:, 0] @ axis) < 0.9 else frame[:, 1]
    x = x - (x @ axis) * axis
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(axis, x), axis])


def _values(robot: Robot, overrides=None) -> dict:
    return {p.symbol: sp.Float(v, 17) for p, v in
            zip(robot.parameters, robot.values(overrides).values(), strict=True)}


def _num(expr, subs) -> np.ndarray:
    return np.array(sp.sympify(expr).xreplace(subs).evalf(17), dtype=float)


def joint_numbers(robot: Robot, overrides=None) -> tuple[list[JointNumbers], np.ndarray]:
    """The joints of the Pinocchio model of ``robot`` and the gravity vector."""
    subs = _values(robot, overrides)
    joints, origins, frames = [], [], []      # each joint frame's origin and orientation
    for joint, parent in zip(robot.joints, robot.parent_array, strict=True):
        previous, frame = (origins[parent], frames[parent]) if parent >= 0 else (
            np.zeros(3), np.eye(3))
        axis = _num(joint.axis, subs).ravel()
        origin = _num(joint.point, subs).ravel() if joint.kind.has_point else previous
        oriented = axis_frame(frame, axis)
        link = joint.link
        rot = _num(link.rotation, subs)
        inertia = rot @ _num(link.inertia, subs) @ rot.T          # about the COM, base axes
        joints.append(JointNumbers(
            name=joint.name, kind=joint.kind, rotation=frame.T @ oriented,
            translation=frame.T @ (origin - previous), mass=float(_num(link.mass, subs)),
            com=oriented.T @ (_num(link.com, subs).ravel() - origin),
            inertia=oriented.T @ inertia @ oriented, parent=parent))
        origins.append(origin)
        frames.append(oriented)
    return joints, _num(robot.gravity, subs).ravel()


def home_placements(joints: list[JointNumbers]) -> np.ndarray:
    """(n, 4, 4) each joint frame's pose in the base frame at q = 0: the product of the
    placements from the base along the joint's support."""
    homes: list[np.ndarray] = []
    for j in joints:
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = j.rotation, j.translation
        homes.append((homes[j.parent] if j.parent >= 0 else np.eye(4)) @ step)
    return np.array(homes)


def add_frame(model, joints: list[JointNumbers], name: str, link: int,
              home: np.ndarray) -> int:
    """Add the operational frame ``name`` rigidly attached to link ``link`` (0-based) of
    :func:`pinocchio_model`'s ``model``, with 4×4 pose ``home`` in the base frame at q = 0;
    returns its frame id."""
    import pinocchio as pin

    placement = np.linalg.solve(home_placements(joints)[link], home)
    return model.addFrame(pin.Frame(name, link + 1, pin.SE3(placement[:3, :3],
                                                            placement[:3, 3]),
                                    pin.FrameType.OP_FRAME))


def add_robot_frames(model, robot: Robot, overrides=None) -> dict[str, int]:
    """Add the frames on request of ``robot`` (``Robot.frames``) to its
    :func:`pinocchio_model` ``model`` with :func:`add_frame`; their ids by name."""
    joints, _ = joint_numbers(robot, overrides)
    subs = _values(robot, overrides)
    return {f.name: add_frame(model, joints, f.name, f.link, _num(f.home, subs))
            for f in robot.frames}


def model_numbers(robot: Robot, overrides=None) -> np.ndarray:
    """``[n, gravity (3), joint 1 (JOINT_FIELDS), ...]`` as float64, for the C++ loop."""
    joints, gravity = joint_numbers(robot, overrides)
    return np.concatenate([[float(len(joints))], gravity, *(j.flat() for j in joints)])


def pinocchio_model(robot: Robot, overrides=None):
    """A ``pin.Model`` of ``robot`` at the given parameter values."""
    import pinocchio as pin

    joints, gravity = joint_numbers(robot, overrides)
    model = pin.Model()
    for j in joints:
        joint_model = getattr(pin, f"JointModel{j.kind.pinocchio_joint}")()
        index = model.addJoint(j.parent + 1, joint_model, pin.SE3(j.rotation, j.translation),
                               j.name)
        model.appendBodyToJoint(index, pin.Inertia(j.mass, j.com, j.inertia),
                                pin.SE3.Identity())
    model.gravity.linear = gravity
    subs = _values(robot, overrides)
    model.armature = np.array([float(_num(j.armature, subs)) for j in robot.joints])
    return model
