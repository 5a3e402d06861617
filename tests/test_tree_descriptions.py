"""Kinematic trees in the descriptions (issue 29.1): a TOML joint's ``parent`` key, a URDF
kept whole in Pinocchio's depth-first joint order, fixed joints merged on every branch,
frames on any branch, the tree's graph checks, and the staged tree URDFs.

Every reference is Pinocchio's own URDF parser on the same file (``buildModelFromUrdf``
without a root joint: a fixed base), evaluated at its neutral configuration q = 0.
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from descriptions import INERTIAL, base_document, dumps
from example_robot_data import upstream
from random_robots import random_inertia
from tolerances import assert_close

from codegen.loaders import SHIPPED, load_robot, shipped_path, shipped_robots
from codegen.loaders.frames import FrameRequest
from codegen.loaders.urdf import URDFError, URDFWarning, load_urdf, robot_from_urdf, strip_urdf
from codegen.validation import RobotSpecError

TREES = Path(__file__).parents[1] / "codegen" / "robots"   # the shipped trees
#: example-robot-data URDFs (robots/...) → the moving joints locked to load them: the mimic
#: joints Pinocchio keeps as joints of their own, kanegen only when locked.
UPSTREAM = {
    "allegro_hand_description/urdf/allegro_right_hand.urdf": (),
    "baxter_description/urdf/baxter.urdf": ("l_gripper_r_finger_joint",
                                            "r_gripper_r_finger_joint"),
    "solo_description/robots/solo12.urdf": (),
    "talos_data/robots/talos_reduced.urdf": (),
    "ur_description/urdf/ur5_robot.urdf": (),
    "panda_description/urdf/panda.urdf": ("panda_finger_joint2",),
}
JOINTS = {"allegro_right_hand": 16, "baxter": 17, "solo12": 12, "talos_reduced": 32,
          "ur5_robot": 6, "panda": 8}
#: The shipped trees (codegen/robots/) and the upstream file each is stripped from.
STAGED = {"allegro_hand.urdf": "allegro_hand_description/urdf/allegro_right_hand.urdf",
          "baxter.urdf": "baxter_description/urdf/baxter.urdf"}


def pinocchio_model(path: Path | None, lock=(), text: str | None = None) -> pin.Model:
    """Pinocchio's fixed-base model of a URDF, the joints ``lock`` held at 0."""
    model = pin.buildModelFromXML(text) if text is not None \
        else pin.buildModelFromUrdf(str(path))
    if lock:
        model = pin.buildReducedModel(model, [model.getJointId(n) for n in lock],
                                      pin.neutral(model))
    return model


#: Against Pinocchio: the loader takes rpy angles within 1e-9 rad of a multiple of π/2 as
#: exact (``angle_tolerance``), Pinocchio does not.
TOLERANCE = 1e-9


def assert_matches_pinocchio(robot, model: pin.Model) -> None:
    """Joint order, parents, screws, link poses and inertias at q = 0 equal Pinocchio's."""
    assert [j.name for j in robot.joints] == list(model.names[1:])
    assert robot.parent_array == tuple(p - 1 for p in model.parents[1:])
    assert model.nv == robot.dof   # one velocity per joint: Pinocchio's index is ours
    data = model.createData()
    jacobian = pin.computeJointJacobians(model, data, pin.neutral(model))  # world, [v; ω]
    numeric = robot.numeric()
    for i, joint in enumerate(robot.joints):
        pin_joint, placement = model.joints[i + 1], data.oMi[i + 1]
        screw = jacobian[:, pin_joint.idx_v]
        assert_close(numeric.screws[i], np.r_[screw[3:], screw[:3]], TOLERANCE, f"{joint.name} ξ")
        inertia = model.inertias[i + 1]
        assert_close(numeric.homes[i][:3, :3], placement.rotation, TOLERANCE, f"{joint.name} R")
        assert_close(numeric.homes[i][:3, 3], placement.act(inertia.lever), TOLERANCE,
                     f"{joint.name} COM")
        assert_close(numeric.inertias[i], np.diag(np.r_[np.zeros(3), [inertia.mass] * 3])
                     + np.pad(inertia.inertia, (0, 3)), TOLERANCE, f"{joint.name} inertia")
    assert_close(sum(float(j.link.mass) for j in robot.joints), pin.computeTotalMass(model),
                 TOLERANCE, "total mass")


# --------------------------------------------------------------------------- URDF order
@pytest.mark.parametrize("relative", sorted(UPSTREAM))
def test_urdf_tree_is_pinocchios(relative):
    """The whole tree of each URDF, in Pinocchio's order with its parents, screws, poses
    and inertias at q = 0 (fixed joints merged on every branch)."""
    path, lock = upstream(relative), UPSTREAM[relative]
    robot = load_urdf(path, lock=lock, name="tree")
    assert robot.dof == JOINTS[path.stem]
    assert_matches_pinocchio(robot, pinocchio_model(path, lock))
    assert (robot.parents == ()) == robot.is_chain       # a chain keeps parents empty
    assert (robot.tool is None) == (not robot.is_chain)  # a chain's tool: its one leaf


def test_locked_tree_is_pinocchios_reduced_model():
    path = upstream(STAGED["baxter.urdf"])
    lock = ("head_pan", "l_gripper_l_finger_joint", "l_gripper_r_finger_joint", "left_e0",
            "r_gripper_l_finger_joint", "r_gripper_r_finger_joint")
    robot = load_urdf(path, lock=lock)
    assert robot.dof == 13
    assert_matches_pinocchio(robot, pinocchio_model(path, lock))


def random_tree(seed: int) -> str:
    """A random tree URDF: moving (revolute, continuous, prismatic) and fixed joints listed
    in random order and named against the visiting order, offsets, rotations, general
    axes, full inertias."""
    rng = np.random.default_rng(seed)

    def numbers(values) -> str:
        return " ".join(map(repr, map(float, values)))

    def inertial() -> str:
        tensor, mass = random_inertia(rng).tolist(), numbers([rng.uniform(0.5, 3)])
        return (f'<inertial><origin xyz="{numbers(rng.normal(size=3) * 0.1)}" rpy="'
                f'{numbers(rng.uniform(-3, 3, 3))}"/><mass value="{mass}"/>'
                f'<inertia ixx="{tensor[0][0]!r}" ixy="{tensor[0][1]!r}" ixz="{tensor[0][2]!r}" '
                f'iyy="{tensor[1][1]!r}" iyz="{tensor[1][2]!r}" izz="{tensor[2][2]!r}"/>'
                '</inertial>')

    links, joints = ['<link name="root"/>'], []
    for k in range(12):
        parent = "root" if k == 0 or rng.random() < 0.15 else f"l{rng.integers(0, k)}"
        kind = "fixed" if k and rng.random() < 0.3 else \
            ("revolute", "prismatic", "continuous")[rng.integers(0, 3)]
        links.append(f'<link name="l{k}">{inertial()}</link>')
        joints.append(
            f'<joint name="{"zyxwvutsrqpo"[k]}{rng.integers(0, 99)}" type="{kind}">'
            f'<parent link="{parent}"/><child link="l{k}"/><origin xyz="'
            f'{numbers(rng.normal(size=3))}" rpy="{numbers(rng.uniform(-3, 3, 3))}"/>'
            f'<axis xyz="{numbers(rng.normal(size=3))}"/>'
            '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')
    parts = links + [joints[i] for i in rng.permutation(len(joints))]
    return '<robot name="random_tree">' + "".join(parts) + "</robot>"


@pytest.mark.parametrize("seed", range(6))
def test_random_tree_is_pinocchios(seed):
    text = random_tree(seed)
    robot = robot_from_urdf(text, f"<random{seed}>")
    assert_matches_pinocchio(robot, pinocchio_model(None, text=text))


def test_fixed_joints_merge_on_a_side_branch():
    """Fixed links on two branches and a moving joint mounted through a fixed link: merged
    into their moving link (Pinocchio's inertias, total mass); λ skips the fixed link."""
    def heavy(mass: float, xyz: str) -> str:
        return (f'<inertial><origin xyz="{xyz}" rpy="0.3 0.2 0.1"/><mass value="{mass}"/>'
                '<inertia ixx="0.2" ixy="0.01" ixz="0" iyy="0.3" iyz="0" izz="0.4"/>'
                '</inertial>')

    def joint(name, kind, parent, child, xyz="0.1 0 0.2", axis="0 0 1"):
        return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child '
                f'link="{child}"/><origin xyz="{xyz}" rpy="0.5 0 0.2"/><axis xyz="{axis}"/>'
                '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')

    text = ('<robot name="side"><link name="base"/>'
            + "".join(f'<link name="{n}">{heavy(m, x)}</link>' for n, m, x in (
                ("a", 1, "0 0 0.1"), ("b", 2, "0.1 0 0"), ("c", 1.5, "0 0.1 0"),
                ("b_mount", 0.5, "0 0 0.05"), ("b_sensor", 0.25, "0.02 0 0"),
                ("c_tip", 0.75, "0 0 0.2"), ("d", 1.25, "0 0.05 0")))
            + joint("j1", "revolute", "base", "a") + joint("j2", "revolute", "a", "b", axis="0 1 0")
            + joint("j3", "prismatic", "a", "c", axis="1 0 0")
            + joint("mount", "fixed", "b", "b_mount") + joint("sensor", "fixed", "b_mount",
                                                              "b_sensor", "0 0.1 0")
            + joint("tip", "fixed", "c", "c_tip", "0 0 0.3")
            + joint("j4", "revolute", "b_mount", "d", axis="1 0 0")
            + "</robot>")
    links = ["a", "b", "c", "b_mount", "b_sensor", "c_tip", "d"]
    robot = robot_from_urdf(text, "side.urdf", frames=_requests(links))
    assert robot.parents == (-1, 0, 1, 0)       # j1, j2, j4 (on b through b_mount), j3
    model = pinocchio_model(None, text=text)
    assert_matches_pinocchio(robot, model)
    assert_close(sum(float(j.link.mass) for j in robot.joints), 7.25, 1e-12, "total mass")
    assert_frames_are_pinocchios(robot, model, links)


# --------------------------------------------------------------------------- frames
def frame_name(link: str) -> str:
    return link.replace(".", "_")


def _requests(links) -> list[FrameRequest]:
    """A frame at the origin of each URDF link, named after it."""
    return [FrameRequest(frame_name(n), n, sp.ImmutableMatrix(sp.eye(4)), f"--frame {n}")
            for n in links]


def assert_frames_are_pinocchios(robot, model: pin.Model, links) -> None:
    """Each frame's joint and pose at q = 0 are Pinocchio's of the URDF link it names."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    frames = {f.name: f for f in robot.frames}
    for link in links:
        frame = frames[frame_name(link)]
        pin_id = model.getFrameId(link, pin.FrameType.BODY)
        assert frame.link == model.frames[pin_id].parentJoint - 1, link
        assert_close(np.array(frame.home, dtype=float), data.oMf[pin_id].homogeneous, TOLERANCE,
                     f"frame {link}")


@pytest.mark.parametrize("name", sorted(STAGED))
def test_frames_on_every_branch(name):
    """A frame of every link moved by a joint or fixed to one (fingertips, grippers)."""
    path = TREES / name
    lock = UPSTREAM[STAGED[name]]
    plain = load_urdf(path, lock=lock)
    on_base = {n for n in _link_names(path) if n not in _moved(plain, path)}
    links = sorted(_moved(plain, path))
    robot = load_urdf(path, lock=lock, frames=_requests(links))
    assert_frames_are_pinocchios(robot, pinocchio_model(path, lock), links)
    with pytest.raises(URDFError, match="moving with a joint"):
        load_urdf(path, lock=lock, frames=_requests(sorted(on_base)[:1]))


def _link_names(path: Path) -> list[str]:
    import xml.etree.ElementTree as ET

    return [e.get("name") for e in ET.parse(path).getroot().findall("link")]


def _moved(robot, path: Path) -> set[str]:
    """The links rigidly attached to a moving link (not to the base)."""
    import xml.etree.ElementTree as ET

    parent = {j.find("child").get("link"): (j.find("parent").get("link"), j.get("type"),
                                             j.get("name"))
              for j in ET.parse(path).getroot().findall("joint")}
    moving = {j.link.name for j in robot.joints}
    out = set()
    for link in _link_names(path):
        walk = link
        while walk not in moving and walk in parent:
            walk = parent[walk][0]
        if walk in moving:
            out.add(link)
    return out


# --------------------------------------------------------------------------- --tip, staged
def test_tip_still_cuts_one_chain():
    path = TREES / "allegro_hand.urdf"
    with pytest.warns(URDFWarning, match="dropped the subtrees"):
        chain = load_urdf(path, tip="link_7.0_tip")
    assert [j.name for j in chain.joints] == [f"joint_{k}.0" for k in range(4, 8)]
    assert chain.parents == () and chain.tool is not None
    tree = load_urdf(path)
    assert chain.joints == tree.joints[8:12]


@pytest.mark.parametrize("name", sorted(STAGED))
def test_staged_tree_is_stripped_from_example_robot_data(name):
    """codegen/robots/<name> is strip_urdf of the upstream file, byte for byte, and loads
    to the same robot; counts: allegro 16 joints, baxter 19 (15 without its 4 fingers)."""
    staged, source = TREES / name, upstream(STAGED[name])
    origin = staged.read_text(encoding="utf-8").splitlines()[1][5:-4]
    assert strip_urdf(source.read_text(encoding="utf-8"), origin) == staged.read_text(
        encoding="utf-8")
    lock = UPSTREAM[STAGED[name]]
    assert load_urdf(staged, lock=lock) == load_urdf(source, lock=lock)
    assert_matches_pinocchio(load_urdf(staged, lock=lock), pinocchio_model(staged, lock))


def test_baxter_arms_without_grippers():
    fingers = ("l_gripper_l_finger_joint", "l_gripper_r_finger_joint",
               "r_gripper_l_finger_joint", "r_gripper_r_finger_joint")
    robot = load_urdf(TREES / "baxter.urdf", lock=fingers)
    assert robot.dof == 15 and robot.joints[0].name == "head_pan"
    assert robot.parents == (-1, -1, *range(1, 7), -1, *range(8, 14))
    assert_matches_pinocchio(robot, pinocchio_model(TREES / "baxter.urdf", fingers))


# --------------------------------------------------------------------------- graph checks
ARM = (f'<link name="base"/><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>'
       '<joint name="j1" type="revolute"><parent link="base"/><child link="a"/></joint>'
       '<joint name="j2" type="revolute"><parent link="a"/><child link="b"/></joint>')
HOSTILE = {
    "two roots": (f'<link name="island">{INERTIAL}</link><link name="c">{INERTIAL}</link>'
                  '<joint name="j3" type="revolute"><parent link="island"/><child link="c"/>'
                  '</joint>', "robot", "several root links base, island"),
    "cycle": (f'<link name="c">{INERTIAL}</link><link name="d">{INERTIAL}</link>'
              '<joint name="jc" type="revolute"><parent link="d"/><child link="c"/></joint>'
              '<joint name="jd" type="revolute"><parent link="c"/><child link="d"/></joint>',
              "link 'c'", "is not connected to the root link 'base': joints jc, jd form a "
                          "closed loop; remove one of them"),
    "two parents": ('<joint name="j3" type="revolute"><parent link="base"/><child link="b"/>'
                    '</joint>', "link 'b'", "has two parents (joints 'j2' and 'j3')"),
    "disconnected link": (f'<link name="lone">{INERTIAL}</link>', "robot",
                          "several root links base, lone: a robot is one tree"),
    # a floating root joint of a massless root loads floating (test_floating_loaders)
    "floating joint of a massive root": (
        f'<link name="ground">{INERTIAL}</link><joint name="free" type="floating"><parent '
        'link="ground"/><child link="base"/></joint>', "joint 'free'",
        "a floating joint is supported only as the one joint of a massless root link"),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_tree_gives_one_line(case, tmp_path):
    extra, where, problem = HOSTILE[case]
    path = tmp_path / "hostile.urdf"
    path.write_text(f'<robot name="hostile">{ARM}{extra}</robot>', encoding="utf-8")
    with pytest.raises(URDFError) as info:
        load_urdf(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {where}: ") and problem in message, message
    assert "\n" not in message


def test_a_ring_without_root_names_its_joints():
    ring = ('<robot name="ring"><link name="a"/><link name="b"/>'
            '<joint name="ab" type="revolute"><parent link="a"/><child link="b"/></joint>'
            '<joint name="ba" type="revolute"><parent link="b"/><child link="a"/></joint>'
            '</robot>')
    with pytest.raises(URDFError, match=r"^ring\.urdf: joint 'ba': no root link .*joints ba, "
                                        r"ab form a closed loop"):
        robot_from_urdf(ring, "ring.urdf")


# --------------------------------------------------------------------------- TOML parent
def tree_document() -> dict:
    """base_document with a third joint mounted on the first joint's link (a branch)."""
    doc = base_document()
    third = copy.deepcopy(doc["joints"][1])
    third["name"], third["link"]["name"] = "side", "side_link"
    third["parent"] = doc["joints"][0]["link"]["name"]
    doc["joints"].append(third)
    return doc


def load_doc(tmp_path: Path, doc: dict):
    path = tmp_path / "tree.toml"
    path.write_text(dumps(doc), encoding="utf-8")
    return load_robot(path), path


def test_toml_parent_makes_a_tree(tmp_path):
    """``parent`` mounts a joint on an earlier link; a [[frame]] on the side branch moves
    with the side joint, at the pose given (base frame at home)."""
    doc = tree_document()
    doc["frame"] = [{"name": "side_tip", "link": "side_link", "position": [0, 0, 0.25]}]
    robot, _ = load_doc(tmp_path, doc)
    assert robot.parents == (-1, 0, 0) and robot.support(2) == (0, 2)
    assert robot.children(0) == (1, 2)
    (frame,) = robot.frames
    assert frame.link == 2 and [float(x) for x in frame.home[:3, 3]] == [0, 0, 0.25]
    doc = tree_document()
    doc["joints"][1]["parent"] = "base"
    assert load_doc(tmp_path, doc)[0].parents == (-1, -1, 0)


def test_toml_default_parent_is_the_previous_link(tmp_path):
    """Naming each previous link (and "base" first) is the chain: parents stay empty."""
    doc = base_document()
    plain, _ = load_doc(tmp_path, doc)
    doc["joints"][0]["parent"] = "base"
    doc["joints"][1]["parent"] = doc["joints"][0]["link"]["name"]
    explicit, _ = load_doc(tmp_path, doc)
    assert plain.parents == () and explicit == plain


#: The shipped trees and the joints on their base (allegro: the four fingers; baxter: the
#: head pan and the two arms; solo12: the four legs; talos_reduced: the two legs and the
#: torso, which carries the arms and the head).
SHIPPED_TREES = {"allegro_hand": (0, 4, 8, 12), "baxter": (0, 1, 8), "solo12": (0, 3, 6, 9),
                 "talos_reduced": (0, 6, 12)}


@pytest.mark.parametrize("name", shipped_robots())
def test_shipped_robots_stay_chains(name):
    """Every shipped robot but the trees is a chain with parents empty; a shipped URDF
    loaded without its tip (its locks kept) is the same chain of joints: the tree has no
    other branch. The trees branch at the base."""
    robot = load_robot(name)
    if name in SHIPPED_TREES:
        assert robot.children(-1) == SHIPPED_TREES[name] and not robot.is_chain
        return
    assert robot.parents == () and robot.is_chain
    spec = SHIPPED[name]
    if spec.tip is not None:
        whole = load_urdf(shipped_path(name), lock=spec.lock,
                          joint_dynamics=spec.joint_dynamics)
        assert whole.joints == robot.joints and whole.parents == ()


TOML_ERRORS = {
    "unknown link": (2, "elbow_link", "joint 'side': no link 'elbow_link'; name the link of "
                                      "an earlier joint or the base (base, link1, link2)"),
    "later joint": (1, "side_link", "joint 'slider': link 'side_link' is moved by the later "
                                    "joint joints[2] 'side'; list joints parents first (move "
                                    "joints[2] before this one)"),
    "own link": (2, "side_link", "joint 'side': names the joint's own link 'side_link'; name "
                                 "the link it is mounted on (an earlier joint's, or 'base')"),
    "not a name": (2, 3, "joint 'side': expected a link name, got 3"),
}


@pytest.mark.parametrize("case", sorted(TOML_ERRORS))
def test_toml_parent_errors_are_one_line(case, tmp_path):
    index, value, problem = TOML_ERRORS[case]
    doc = tree_document()
    doc["joints"][index]["parent"] = value
    path = tmp_path / "tree.toml"
    path.write_text(dumps(doc), encoding="utf-8")
    with pytest.raises(RobotSpecError) as info:
        load_robot(path)
    assert str(info.value) == f"{path}: joints[{index}].parent: {problem}"


def test_toml_base_named_twice_is_an_error(tmp_path):
    doc = tree_document()
    doc["joints"][1]["link"]["name"] = "base"
    doc["joints"][2]["parent"] = "base"
    with pytest.raises(RobotSpecError, match=r"joints\[2\]\.parent: joint 'side': 'base' "
                                             r"names both the base and the link of joints\[1\]"):
        load_doc(tmp_path, doc)


def test_urdf_based_toml_keeps_the_tree(tmp_path):
    """A URDF-based TOML over a tree: drive terms and link values by name on any branch,
    the parents as the URDF's."""
    (tmp_path / "allegro_hand.urdf").write_bytes((TREES / "allegro_hand.urdf").read_bytes())
    path = tmp_path / "hand.toml"
    path.write_text('name = "hand"\nurdf = "allegro_hand.urdf"\n'
                    '[joints."joint_13.0"]\narmature = 0.01\n'
                    '[links."link_14.0"]\nmass = 0.5\n', encoding="utf-8")
    robot = load_robot(path)
    plain = load_urdf(TREES / "allegro_hand.urdf")
    assert robot.parents == plain.parents != ()
    changed = {j.name: j for j in robot.joints}
    assert float(changed["joint_13.0"].armature) == 0.01
    assert float(changed["joint_14.0"].link.mass) == 0.5
    assert [j.name for j in robot.joints] == [j.name for j in plain.joints]
