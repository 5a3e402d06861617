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

Floating base (:attr:`Robot.floating`): the root joint is Pinocchio's
``JointModelFreeFlyer`` (joint id 1, named ``root_joint`` as Pinocchio's URDF parser names
it, placement identity: its frame is the base frame) carrying the base link's inertia
(:func:`base_numbers`); every joint is added as above with its parent's id shifted by one
(a root joint's parent is the free-flyer), so joint i is Pinocchio joint i + 2 and
velocity index i + 6, configuration index i + 7 (:mod:`codegen.joints.free_flyer`).

:func:`model_numbers` gives those numbers as one flat array, the input of the C++
timing loop (``sim/bench/templates/pinocchio_loop.cpp.j2``), which builds the same model
with the same calls, the free-flyer root included; :func:`contact_numbers` adds a floating
robot's contact frames (for its constraint models); :func:`pinocchio_model` builds it from
Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from codegen.joints import JointKind
from codegen.robot import CONTACT_ROWS, Robot

#: Doubles per joint in :meth:`JointNumbers.flat`: the kind's ``pinocchio_code``, rotation,
#: translation, mass, com, inertia (matrices row-major), parent (λ(i), −1: the base).
JOINT_FIELDS = 1 + 9 + 3 + 1 + 3 + 9 + 1
#: Doubles of a floating base in :func:`model_numbers`: mass, com, inertia (row-major).
BASE_FIELDS = 1 + 3 + 9
#: Doubles per contact in :func:`contact_numbers`: rows, link, rotation, translation.
CONTACT_FIELDS = 1 + 1 + 9 + 3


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


def base_numbers(robot: Robot, overrides=None) -> tuple[float, np.ndarray, np.ndarray]:
    """The floating base link's mass, COM and inertia about the COM, both in the base
    frame (the free-flyer joint's frame): the arguments of its ``pin.Inertia``."""
    if robot.base is None:
        raise ValueError(f"{robot.name} has a fixed base: it has no base link")
    subs = _values(robot, overrides)
    rot = _num(robot.base.rotation, subs)
    return (float(_num(robot.base.mass, subs)), _num(robot.base.com, subs).ravel(),
            rot @ _num(robot.base.inertia, subs) @ rot.T)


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
    returns its frame id. On a floating base (the model has one joint more than
    ``joints``: the free-flyer) the link's Pinocchio joint is ``link + 2``, and link −1
    (the base body) is the free-flyer's, whose frame is the base frame."""
    import pinocchio as pin

    shift = model.njoints - 1 - len(joints)   # 1 with a free-flyer root, else 0
    placement = frame_placement(joints, link, home)
    return model.addFrame(pin.Frame(name, link + 1 + shift, pin.SE3(placement[:3, :3],
                                                            placement[:3, 3]),
                                    pin.FrameType.OP_FRAME))


def frame_placement(joints: list[JointNumbers], link: int, home: np.ndarray) -> np.ndarray:
    """4×4 placement in its Pinocchio joint's frame of a frame on link ``link`` (−1: the
    base body) whose pose in the base frame at q = 0 is ``home``."""
    home = np.asarray(home, dtype=float)
    return home if link < 0 else np.linalg.solve(home_placements(joints)[link], home)


def add_robot_frames(model, robot: Robot, overrides=None) -> dict[str, int]:
    """Add the frames on request of ``robot`` (``Robot.frames``) to its
    :func:`pinocchio_model` ``model`` with :func:`add_frame`; their ids by name."""
    joints, _ = joint_numbers(robot, overrides)
    subs = _values(robot, overrides)
    return {f.name: add_frame(model, joints, f.name, f.link, _num(f.home, subs))
            for f in robot.frames}


def contact_numbers(robot: Robot, overrides=None) -> np.ndarray:
    """The C++ loop's contacts (:attr:`Robot.contacts`, declaration order) as float64:
    ``[count, then per contact: rows (3: a point, 6: 6d), link (0-based, −1: the base
    body), rotation (row-major), translation]`` (:data:`CONTACT_FIELDS` each), the
    contact frame's placement in its link's Pinocchio joint frame (:func:`add_frame`'s)."""
    joints, _ = joint_numbers(robot, overrides)
    subs = _values(robot, overrides)
    frames = {f.name: f for f in robot.frames}
    numbers = [float(len(robot.contacts))]
    for name, kind in robot.contacts:
        frame = frames[name]
        placement = frame_placement(joints, frame.link, _num(frame.home, subs))
        numbers += [float(CONTACT_ROWS[kind]), float(frame.link),
                    *placement[:3, :3].ravel(), *placement[:3, 3]]
    return np.array(numbers)


def model_numbers(robot: Robot, overrides=None) -> np.ndarray:
    """The C++ loop's model as float64: ``[n, gravity (3), joint 1 (JOINT_FIELDS), ...]``
    on a fixed base; on a floating base ``[−(n + 1), gravity (3), base (BASE_FIELDS),
    joint 1, ...]``, the base its link's mass, COM and inertia about the COM in the base
    frame (:func:`base_numbers`), carried by a ``JointModelFreeFlyer`` root joint on which
    the joints whose parent is −1 are mounted (a negative first number: the flag)."""
    joints, gravity = joint_numbers(robot, overrides)
    if not robot.floating:
        return np.concatenate([[float(len(joints))], gravity, *(j.flat() for j in joints)])
    mass, com, inertia = base_numbers(robot, overrides)
    return np.concatenate([[-float(len(joints) + 1)], gravity, [mass], com, inertia.ravel(),
                           *(j.flat() for j in joints)])


def pinocchio_model(robot: Robot, overrides=None):
    """A ``pin.Model`` of ``robot`` at the given parameter values (a floating robot's with
    the free-flyer root joint, see the module docstring)."""
    import pinocchio as pin

    joints, gravity = joint_numbers(robot, overrides)
    model = pin.Model()
    shift = 0
    if robot.floating:
        root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
        model.appendBodyToJoint(root, pin.Inertia(*base_numbers(robot, overrides)),
                                pin.SE3.Identity())
        shift = 1
    for j in joints:
        joint_model = getattr(pin, f"JointModel{j.kind.pinocchio_joint}")()
        index = model.addJoint(j.parent + 1 + shift, joint_model,
                               pin.SE3(j.rotation, j.translation), j.name)
        model.appendBodyToJoint(index, pin.Inertia(j.mass, j.com, j.inertia),
                                pin.SE3.Identity())
    model.gravity.linear = gravity
    subs = _values(robot, overrides)
    model.armature = np.array([0.0] * (6 * shift)
                              + [float(_num(j.armature, subs)) for j in robot.joints])
    return model
