"""Every serial arm of example-robot-data, and the arms of its trees by ``tip`` (issue 34,
item 1): each URDF, unmodified, is generated and its package agrees with Pinocchio's own
URDF parser on random states: M (crba), τ (rnea), q̈ (aba), the regressor
(``computeJointTorqueRegressor`` after the map to kanegen's parameters), Y₁ π_b = τ, and
b equals the rank of Pinocchio's stacked regressor.

The reference is ``pin.buildModelFromUrdf`` of the file (fixed base), the joints ``lock``
held at 0 by ``pin.buildReducedModel`` as the loader does; for an arm of a tree, the
document with the moving joints off the root → tip path removed with their subtrees
(``pin.buildModelFromXML``), which is what the loader drops. The URDF's ``<dynamics
damping friction>`` are kanegen's joint friction (τ_f = damping q̇ + friction sgn q̇);
Pinocchio's rnea and aba leave them out, so the reference adds them from Pinocchio's
``model.damping`` and ``model.friction``. q̈ is checked by its backward error in that
model (rnea(q, q̇, q̈) = τ) and against aba of the document with the rpy angles the loader
takes as multiples of π/2 written as such (``angle_tolerance``: 1.57079632679 is π/2 to
5e-12, which moves M by ~1e-11 and q̈ by cond(M) times that, up to 4e6 for tiago's arm).

The default run takes :data:`SAMPLE` (a 2-joint arm and xarm7, whose tilted axes once
stopped the base parameters); the others are skipped unless ``KANEGEN_ALL_ARMS=1``
(the project has no registered slow marker).
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data import upstream
from generation import import_generated
from tolerances import assert_close

from codegen.emit import generate
from codegen.emit.pipeline import FamilySkipped
from codegen.loaders.urdf import URDFError, URDFWarning, load_urdf
from codegen.regressor import (
    _INERTIA_INDEX,
    PINOCCHIO_ORDER,
    joint_term_columns,
    link_origins,
    rotation_map,
)
from codegen.validation import ANGLE_TOLERANCE

#: name → (robots/<relative URDF>, tip link or None for the whole chain, joints locked).
#: The serial arms are every example-robot-data URDF whose tree is one chain (ur3.urdf
#: has no links); panda's second finger is a <mimic> joint, which kanegen takes locked.
SERIAL = {
    "asr_twodof": ("asr_twodof_description/urdf/TwoDofs.urdf", None, ()),
    "borinot_arm": ("borinot_description/urdf/borinot_flying_arm_2.urdf", None, ()),
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", None, ()),
    "double_pendulum_continuous": (
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf", None, ()),
    "double_pendulum_simple": (
        "double_pendulum_description/urdf/double_pendulum_simple.urdf", None, ()),
    "finger_edu": ("finger_edu_description/robots/finger_edu.urdf", None, ()),
    "hextilt_arm": ("hextilt_description/urdf/hextilt_flying_arm_5.urdf", None, ()),
    "kinova": ("kinova_description/robots/kinova.urdf", None, ()),
    "so100": ("so_arm_description/urdf/so100.urdf", None, ()),
    "so101": ("so_arm_description/urdf/so101.urdf", None, ()),
    "talos_left_arm": ("talos_data/robots/talos_left_arm.urdf", None, ()),
    "ur3_robot": ("ur_description/urdf/ur3_robot.urdf", None, ()),
    "ur3_joint_limited": ("ur_description/urdf/ur3_joint_limited_robot.urdf", None, ()),
    "ur3_gripper": ("ur_description/urdf/ur3_gripper.urdf", None, ()),
    "ur5_robot": ("ur_description/urdf/ur5_robot.urdf", None, ()),
    "ur5_joint_limited": ("ur_description/urdf/ur5_joint_limited_robot.urdf", None, ()),
    "ur5_gripper": ("ur_description/urdf/ur5_gripper.urdf", None, ()),
    "ur10_robot": ("ur_description/urdf/ur10_robot.urdf", None, ()),
    "ur10_joint_limited": ("ur_description/urdf/ur10_joint_limited_robot.urdf", None, ()),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", None, ()),
    "z1": ("z1_description/urdf/z1.urdf", None, ()),
    "panda": ("panda_description/urdf/panda.urdf", None, ("panda_finger_joint2",)),
}
#: Arms cut by ``tip`` (the subtrees off the path are dropped): of trees, and panda's
#: seven joints without the fingers.
TREE_ARMS = {
    "panda_arm": ("panda_description/urdf/panda.urdf", "panda_hand", ()),
    "baxter_left": ("baxter_description/urdf/baxter.urdf", "left_gripper", ()),
    "baxter_right": ("baxter_description/urdf/baxter.urdf", "right_gripper", ()),
    "tiago_arm": ("tiago_description/robots/tiago.urdf", "arm_7_link", ()),
    "tiago_no_hand_arm": ("tiago_description/robots/tiago_no_hand.urdf", "arm_7_link", ()),
    "tiago_dual_left": ("tiago_description/robots/tiago_dual.urdf", "arm_left_7_link", ()),
    "tiago_dual_right": ("tiago_description/robots/tiago_dual.urdf", "arm_right_7_link", ()),
    "tiago_pro_left": ("tiago_pro_description/robots/tiago_pro.urdf", "arm_left_7_link", ()),
    "talos_left": ("talos_data/robots/talos_reduced.urdf", "arm_left_7_link", ()),
    "talos_right": ("talos_data/robots/talos_reduced.urdf", "arm_right_7_link", ()),
    "pr2_left": ("pr2_description/urdf/pr2.urdf", "l_wrist_roll_link", ()),
    "pr2_right": ("pr2_description/urdf/pr2.urdf", "r_wrist_roll_link", ()),
    "b1_z1": ("b1_description/urdf/b1-z1.urdf", "link06", ()),
    "anymal_kinova": ("anymal_b_simple_description/robots/anymal-kinova.urdf",
                      "j2s6s200_link_6", ()),
    "alex_left": ("alex_description/urdf/alex_nub_hands.urdf", "LeftGripperYawLink", ()),
    "alex_right": ("alex_description/urdf/alex_nub_hands.urdf", "RightGripperYawLink", ()),
    "alex_psyonic_left": ("alex_description/urdf/alex_psyonic_hands.urdf",
                          "LeftGripperYawLink", ()),
    "centauro_arm1": ("centauro_description/urdf/centauro.urdf", "arm1_6", ()),
    "centauro_arm2": ("centauro_description/urdf/centauro.urdf", "arm2_6", ()),
    "g1_left": ("g1_description/urdf/g1_29dof_rev_1_0.urdf", "left_wrist_yaw_link", ()),
    "g1_right": ("g1_description/urdf/g1_29dof_rev_1_0.urdf", "right_wrist_yaw_link", ()),
    "simple_humanoid_left": ("simple_humanoid_description/urdf/simple_humanoid.urdf",
                             "l_wrist", ()),
    "simple_humanoid_right": ("simple_humanoid_description/urdf/simple_humanoid.urdf",
                              "r_wrist", ()),
    "talos_full_left": ("talos_data/robots/talos_full_v2.urdf", "arm_left_7_link", ()),
    "talos_full_right": ("talos_data/robots/talos_full_v2.urdf", "arm_right_7_link", ()),
    "romeo_left": ("romeo_description/urdf/romeo_small.urdf", "l_wrist", ()),
    # a point mass (a zero inertia tensor) and massless virtual links between the joints
    # of three-axis shoulders and wrists: taken as the URDF specification has them
    "icub_left": ("icub_description/robots/icub_reduced.urdf", "l_hand", ()),
    "human_left": ("human_description/robots/human.urdf", "left_hand", ()),
    # an inertia beyond the triangle inequality (RShoulderYawLink): kept with a warning,
    # as Pinocchio's parser keeps it
    "romeo_right": ("romeo_description/urdf/romeo_small.urdf", "r_wrist", ()),
}
#: Arms the loader refuses, with one line naming the problem and the fix: an empty
#: document, a kept <mimic> joint (lock it).
REFUSED = {
    "ur3": ("ur_description/urdf/ur3.urdf", None, "robot: no <link> elements"),
    "panda_unlocked": ("panda_description/urdf/panda.urdf", None,
                       "joint 'panda_finger_joint2': <mimic> joints are not supported"),
}
ARMS = SERIAL | TREE_ARMS
#: The default run's arms: a fast one and the 7-joint arm of the issue.
SAMPLE = ("double_pendulum", "xarm7")
ALL = os.environ.get("KANEGEN_ALL_ARMS") == "1"
TOLERANCE = 1e-9
STATES = 3


def _case(name: str):
    if name in SAMPLE:
        return name
    return pytest.param(name, marks=pytest.mark.skipif(
        not ALL, reason="one of the many arms: KANEGEN_ALL_ARMS=1 runs them all"))


MOVING = ("revolute", "continuous", "prismatic")


def _prune(root: ET.Element, tip: str) -> None:
    """Remove the moving joints off the root → ``tip`` path and their subtrees (what the
    loader drops)."""
    joints = root.findall("joint")
    parent_joint = {j.find("child").get("link"): j for j in joints}
    path_joints, link = set(), tip
    while link in parent_joint:
        joint = parent_joint[link]
        path_joints.add(joint.get("name"))
        link = joint.find("parent").get("link")
    children: dict[str, list] = {}
    for j in joints:
        children.setdefault(j.find("parent").get("link"), []).append(j)
    dropped_links: set[str] = set()
    dropped_joints: set[str] = set()

    def drop(joint: ET.Element) -> None:
        if joint.get("name") in dropped_joints:
            return
        dropped_joints.add(joint.get("name"))
        root.remove(joint)
        link_name = joint.find("child").get("link")
        dropped_links.add(link_name)
        for j in children.get(link_name, ()):
            drop(j)

    for j in joints:
        if j.get("type") in MOVING and j.get("name") not in path_joints:
            drop(j)
    for element in root.findall("link"):
        if element.get("name") in dropped_links:
            root.remove(element)
    for element in root.findall("transmission"):   # may name removed joints
        root.remove(element)


def _snap_angles(root: ET.Element) -> None:
    """Every ``rpy`` angle within the loader's ``angle_tolerance`` of a multiple of π/2
    written as that multiple (the loader takes it as exact)."""
    for origin in root.iter("origin"):
        if origin.get("rpy") is None:
            continue
        angles = []
        for a in map(float, origin.get("rpy").split()):
            quarter = round(a / (np.pi / 2))
            near = abs(a - quarter * np.pi / 2) <= ANGLE_TOLERANCE
            angles.append(repr(quarter * np.pi / 2 if near else a))
        origin.set("rpy", " ".join(angles))


def reference_model(name: str, snapped: bool = False) -> pin.Model:
    """Pinocchio's model of arm ``name``: ``pin.buildModelFromUrdf`` of its file, or of the
    document cut to its tip, or (``snapped``) with the rpy angles the loader takes as
    multiples of π/2 written as such; its locked joints held at 0."""
    relative, tip, lock = ARMS[name]
    path = upstream(relative)
    if tip is None and not snapped:
        model = pin.buildModelFromUrdf(str(path))
    else:
        root = ET.parse(path).getroot()
        if tip is not None:
            _prune(root, tip)
        if snapped:
            _snap_angles(root)
        model = pin.buildModelFromXML(ET.tostring(root, encoding="unicode"))
    if lock:
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in lock],
                                      pin.neutral(model))
    return model


def pinocchio_q(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration of joint angles q (a continuous joint: cos, sin)."""
    out = np.zeros(model.nq)
    for joint in model.joints[1:]:
        angle = q[joint.idx_v]
        if joint.nq == 2:
            out[joint.idx_q:joint.idx_q + 2] = np.cos(angle), np.sin(angle)
        else:
            out[joint.idx_q] = angle
    return out


def shift_map(d: np.ndarray) -> np.ndarray:
    """S (10 × 10) with π' = S π: a link's ten parameters (m, h, I about the origin) about
    the origin moved by ``d`` (same axes): h' = h − m d,
    I' = I + (m|d|² − 2 h·d) 1 + h dᵀ + d hᵀ − m d dᵀ."""
    s = np.zeros((10, 10))
    for k in range(10):
        pi = np.zeros(10)
        pi[k] = 1.0
        m, h = pi[0], pi[1:4]
        inertia = np.zeros((3, 3))
        for col, (a, b) in enumerate(_INERTIA_INDEX):
            inertia[a, b] = inertia[b, a] = pi[4 + col]
        moved = (inertia + (m * d @ d - 2 * h @ d) * np.eye(3) + np.outer(h, d)
                 + np.outer(d, h) - m * np.outer(d, d))
        s[:, k] = [m, *(h - m * d), *(moved[a, b] for a, b in _INERTIA_INDEX)]
    return s


def parameter_map(robot, model: pin.Model) -> np.ndarray:
    """T (10n × 10n) with π_pin = T π for Pinocchio's URDF joint frames (their home poses
    from its forward kinematics): shift to the joint frame's origin, turn into its axes,
    Pinocchio's order."""
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    n = robot.dof
    t = np.zeros((10 * n, 10 * n))
    for i, origin in enumerate(link_origins(robot)):
        placement = data.oMi[i + 1]
        shift = shift_map(placement.translation - np.array(origin, dtype=float).ravel())
        t[10 * i:10 * i + 10, 10 * i:10 * i + 10] = \
            rotation_map(placement.rotation)[list(PINOCCHIO_ORDER)] @ shift
    return t


def friction(model: pin.Model, qd: np.ndarray) -> np.ndarray:
    return model.damping * qd + model.friction * np.sign(qd)


def joint_columns(robot, qd: np.ndarray, qdd: np.ndarray) -> list[np.ndarray]:
    """The drive-term columns of Y (q̇ᵢ, sgn q̇ᵢ, 1, q̈ᵢ) at one state."""
    out = []
    for i, term in joint_term_columns(robot):
        column = np.zeros(robot.dof)
        column[i] = {"Fv": qd[i], "Fc": np.sign(qd[i]), "off": 1.0, "Ia": qdd[i]}[term]
        out.append(column)
    return out


def pinocchio_rank(robot, model: pin.Model, states: int = 30, seed: int = 5) -> int:
    """Rank of [Pinocchio's regressor | drive-term columns] stacked over random states: an
    SVD of the column-normalized stack, counted above 1e-9 of the largest singular value
    (as tests/test_base_parameters.py)."""
    data = model.createData()
    rng = np.random.default_rng(seed)
    n = robot.dof
    blocks = []
    for _ in range(states):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, n), *rng.uniform(-3, 3, (2, n))
        rigid = pin.computeJointTorqueRegressor(model, data, pinocchio_q(model, q), qd, qdd)
        blocks.append(np.column_stack([rigid.copy(), *joint_columns(robot, qd, qdd)]))
    stack = np.vstack(blocks)
    norms = np.linalg.norm(stack, axis=0)
    live = norms > 1e-10 * norms.max()
    sigma = np.linalg.svd(stack[:, live] / norms[live], compute_uv=False)
    return int(np.sum(sigma > 1e-9 * sigma[0]))


@pytest.mark.parametrize("name", [_case(name) for name in ARMS])
def test_arm_generates_and_agrees_with_pinocchio(name, tmp_path):
    relative, tip, lock = ARMS[name]
    path = upstream(relative)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", URDFWarning)    # a tip's dropped subtrees
        warnings.simplefilter("error", FamilySkipped)   # every family generated
        robot = load_urdf(path, tip=tip, lock=lock, name=name)
        generate(robot, tmp_path, backends=())
        package = import_generated(tmp_path, name)
    model = reference_model(name)
    assert [j.name for j in robot.joints] == list(model.names[1:])
    assert model.nv == robot.dof
    data = model.createData()
    same = reference_model(name, snapped=True)
    same_data = same.createData()
    t = parameter_map(robot, model)
    rigid = 10 * robot.dof
    pi = np.asarray(package.standard_parameters(), dtype=float)
    pin_pi = np.concatenate([model.inertias[i + 1].toDynamicParameters()
                             for i in range(robot.dof)])
    # 1e-9: the loader takes rpy angles within 1e-9 rad of a multiple of π/2 as exact
    assert_close(t @ pi[:rigid], pin_pi, TOLERANCE, f"{name}: π_pin = T π")
    pi_b = np.asarray(package.base_parameters(pi), dtype=float)
    rng = np.random.default_rng(34)
    for k in range(STATES):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, robot.dof), *rng.uniform(-3, 3, (2, robot.dof))
        qp = pinocchio_q(model, q)
        what = f"{name} state {k}"
        mass = pin.crba(model, data, qp)
        mass = np.triu(mass) + np.triu(mass, 1).T
        assert_close(package.mass_matrix(q), mass, TOLERANCE, f"{what}: M")
        tau = pin.rnea(model, data, qp, qd, qdd).copy() + friction(model, qd)
        assert_close(package.inverse_dynamics(q, qd, qdd), tau, TOLERANCE, f"{what}: τ")
        # q̈: its backward error in the file's model, and against aba where both engines
        # take the same angles (the loader's snapped ones: the file's 1.57079632679 moves M
        # by ~1e-11, which cond(M), up to 4e6 for tiago's arm, carries into q̈)
        acceleration = package.forward_dynamics(q, qd, tau)
        assert_close(pin.rnea(model, data, qp, qd, acceleration) + friction(model, qd), tau,
                     TOLERANCE, f"{what}: τ(q̈)")
        assert_close(acceleration, pin.aba(same, same_data, qp, qd, tau - friction(same, qd)),
                     TOLERANCE, f"{what}: q̈")
        y = np.asarray(package.regressor(q, qd, qdd), dtype=float)
        y_pin = pin.computeJointTorqueRegressor(model, data, qp, qd, qdd).copy()
        assert_close(y[:, :rigid], y_pin @ t, TOLERANCE, f"{what}: Y")
        assert_close(y[:, rigid:], np.column_stack(joint_columns(robot, qd, qdd))
                     if y.shape[1] > rigid else y[:, rigid:], TOLERANCE, f"{what}: Y drive")
        assert_close(y @ pi, tau, TOLERANCE, f"{what}: Y π")
        assert_close(package.base_regressor(q, qd, qdd) @ pi_b, tau, TOLERANCE,
                     f"{what}: Y₁ π_b")
    assert len(pi_b) == pinocchio_rank(robot, model), name


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_refused_arm_gives_one_line(name):
    relative, tip, problem = REFUSED[name]
    path = upstream(relative)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", URDFWarning)
        with pytest.raises(URDFError) as info:
            load_urdf(path, tip=tip, name="arm")
    message = str(info.value)
    assert message.startswith(f"{path}: {problem}"), message
    assert "\n" not in message
