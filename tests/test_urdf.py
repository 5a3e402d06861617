"""URDF import: ur5 and panda, and random URDF chains, agree with Pinocchio's own URDF
parser; the stripped shipped copies equal example-robot-data's files; bad URDFs give
clear errors naming the joint or link."""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import importlib.util
import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner
from conftest import evaluate
from pinocchio_reference import dynamics
from random_robots import random_inertia
from tolerances import assert_close

from codegen.kane import derive
from codegen.loaders import SHIPPED, load_robot, shipped_path, shipped_robots
from codegen.loaders.urdf import (
    URDFError,
    URDFWarning,
    load_urdf,
    robot_from_urdf,
    rpy_matrix,
    strip_urdf,
)
from sim import numeric

#: The shipped URDF robots on a fixed base (the floating ones: tests/test_floating_*.py).
SHIPPED_URDF = {name: spec for name, spec in SHIPPED.items()
                if spec.file.endswith(".urdf") and not spec.floating}
shipped_urdf_path = shipped_path
load_shipped_urdf = load_robot
UPSTREAM = {"ur5": "ur_description/urdf/ur5_robot.urdf",
            "panda": "panda_description/urdf/panda.urdf",
            "solo12": "solo_description/robots/solo12.urdf",
            "talos_reduced": "talos_data/robots/talos_reduced.urdf"}
NAMES = ("M", "C", "G", "h", "tau")


def upstream_path(name: str) -> Path:
    """example-robot-data's installed URDF file of a shipped robot."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install -e '.[test]')")
    for file in dist.files or ():
        if file.as_posix().endswith("robots/" + UPSTREAM[name]):
            return Path(dist.locate_file(file))
    pytest.skip(f"example-robot-data has no {UPSTREAM[name]}")


# --------------------------------------------------------------------------- Pinocchio side
def pin_state(model: pin.Model, names, q, qd):
    """Pinocchio's configuration and velocity for our joint order (continuous: cos, sin)."""
    q_pin, v_pin = np.zeros(model.nq), np.zeros(model.nv)
    for k, name in enumerate(names):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            q_pin[joint.idx_q:joint.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
        else:
            q_pin[joint.idx_q] = q[k]
        v_pin[joint.idx_v] = qd[k]
    return q_pin, v_pin


def pin_dynamics(model: pin.Model, names, q, qd, qdd) -> dict[str, np.ndarray]:
    """M, C, G, h, τ, q̈ = aba(τ) from Pinocchio, in our joint order."""
    order = [model.joints[model.getJointId(n)].idx_v for n in names]
    assert sorted(order) == list(range(model.nv)), "the Pinocchio model has other joints"
    q_pin, v_pin = pin_state(model, names, q, qd)
    a_pin = np.zeros(model.nv)
    a_pin[order] = qdd
    out = dynamics(model, q_pin, v_pin, a_pin)
    index = np.ix_(order, order)
    return {k: v[index] if v.ndim == 2 else v[order] for k, v in out.items()}


@functools.cache
def pinocchio_of(name: str) -> pin.Model:
    """Pinocchio's model of example-robot-data's URDF, or of the shipped file for a robot
    that is no upstream copy (panda_calibrated); the shipped robot's locked joints (the
    pandas' and baxter's fingers) locked at 0."""
    path = upstream_path(name) if name in UPSTREAM else shipped_path(name)
    model = pin.buildModelFromUrdf(str(path))
    if SHIPPED_URDF[name].lock:
        locked = [model.getJointId(j) for j in SHIPPED_URDF[name].lock]
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    return model


@functools.cache
def derived(name: str):
    model = derive(load_robot(name))
    return model, model.lambdify(list(NAMES), ["q", "qd", "qdd", "p"])


def compare(model, f, pin_model, rng, states: int, tolerance: float = 1e-9) -> None:
    """The symbolic model (lambdify) equals Pinocchio on M, C, G, h, τ and q̈."""
    robot = model.robot
    names = [j.name for j in robot.joints]
    p = np.array([p.value for p in robot.runtime_parameters])
    for _ in range(states):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        ours = evaluate(model, f, q, qd, qdd, p)
        ref = pin_dynamics(pin_model, names, q, qd, qdd)
        for key in NAMES:
            assert_close(ours[key], ref[key], tolerance, f"{robot.name} {key}")
        qdd_ours = np.linalg.solve(ours["M"], ours["tau"] - ours["h"])
        assert_close(qdd_ours, ref["qdd"], tolerance, f"{robot.name} forward dynamics")


# --------------------------------------------------------------------------- shipped robots
@pytest.mark.parametrize("name", sorted(SHIPPED_URDF))
def test_shipped_urdf_robot_is_listed_and_loads(name):
    assert name in shipped_robots()
    robot = load_robot(name)
    assert robot.name == name
    assert robot.dof == {"ur5": 6, "panda": 7, "panda_calibrated": 7, "allegro_hand": 16,
                         "baxter": 15}[name]
    assert Path(robot.source) == shipped_urdf_path(name)
    assert load_robot(shipped_urdf_path(name)) == robot


@pytest.mark.parametrize("name", sorted(UPSTREAM))
def test_stripped_copy_is_made_from_example_robot_data(name):
    """codegen/robots/<name>.urdf is strip_urdf of the upstream file, byte for byte, and
    gives the same robot as the upstream file."""
    upstream = upstream_path(name)
    shipped = shipped_urdf_path(name)
    origin = shipped.read_text(encoding="utf-8").splitlines()[1][5:-4]
    assert strip_urdf(upstream.read_text(encoding="utf-8"), origin) == shipped.read_text(
        encoding="utf-8")
    spec = SHIPPED[name]
    robot = load_urdf(upstream, tip=spec.tip, name=name, lock=spec.lock,
                      description=spec.description, joint_dynamics=spec.joint_dynamics,
                      floating=spec.floating or None)
    shipped_robot = load_shipped_urdf(name)
    assert replace(robot, frames=shipped_robot.frames,
                   contacts=shipped_robot.contacts) == shipped_robot


@pytest.mark.parametrize("name", sorted(SHIPPED_URDF))
def test_shipped_urdf_robot_agrees_with_pinocchio_urdf_parser(name):
    model, f = derived(name)
    compare(model, f, pinocchio_of(name), np.random.default_rng(2024), states=50)


@pytest.mark.parametrize("name", sorted(SHIPPED_URDF))
def test_numeric_path_agrees_with_pinocchio_urdf_parser(name):
    robot = load_robot(name)
    numeric_robot = robot.numeric()
    names = [j.name for j in robot.joints]
    rng = np.random.default_rng(99)
    for _ in range(10):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        ref = pin_dynamics(pinocchio_of(name), names, q, qd, qdd)
        tau = ref["tau"]
        checks = {
            "M": numeric.mass_matrix(numeric_robot, q),
            "C": numeric.coriolis_matrix(numeric_robot, q, qd),
            "G": numeric.gravity(numeric_robot, q),
            "tau": numeric.inverse_dynamics(numeric_robot, q, qd, qdd),
            "qdd": numeric.forward_dynamics(numeric_robot, q, qd, tau),
        }
        for key, value in checks.items():
            assert_close(value, ref[key], 1e-9, f"{name} numeric {key}")


@pytest.mark.parametrize("name", sorted(SHIPPED_URDF))
def test_generated_package_agrees_with_pinocchio_at_1000_states(name):
    if not (Path(__file__).parents[1] / "generated" / name / "manifest.json").is_file():
        pytest.skip(f"generated/{name} does not exist yet; run `kanegen generate {name}`")
    try:
        package = importlib.import_module(f"generated.{name}")
    except ImportError as exc:  # stale folder, or no extension
        pytest.skip(f"generated/{name} cannot be imported: {exc}")
    robot = load_robot(name)
    names = [j.name for j in robot.joints]
    rng = np.random.default_rng(1000)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, 1000, robot.dof))
    refs = [pin_dynamics(pinocchio_of(name), names, *s) for s in zip(q, qd, qdd, strict=True)]
    tau = np.array([r["tau"] for r in refs])
    ours = {
        "M": package.mass_matrix(q),
        "C": package.coriolis_matrix(q, qd),
        "G": package.gravity(q),
        "tau": package.inverse_dynamics(q, qd, qdd),
        "qdd": package.forward_dynamics(q, qd, tau),
    }
    # q̈ where cond(M) > 100 by its residual τ − (M q̈ + h) with Pinocchio's M and h: the
    # loader takes angles within 1e-9 of a multiple of π/2 as exact (baxter's
    # 1.57079632679 is π/2 − 4.9e-12), so M and h differ from the parser's by ~1e-12
    # relative, which cond(M) (up to ~1e3 on baxter) amplifies in q̈ itself (3.3e-9 at
    # state 42; the numeric path agrees with ours there to 4e-13).
    for key, value in ours.items():
        for k in range(len(refs)):
            if key == "qdd" and np.linalg.cond(refs[k]["M"]) > 100:
                residual = refs[k]["M"] @ value[k] + refs[k]["h"]
                assert_close(residual, tau[k], 1e-9, f"{name} generated qdd state {k}")
                continue
            assert_close(value[k], refs[k][key], 1e-9, f"{name} generated {key} state {k}")


def test_panda_fingers_are_locked_into_the_hand():
    """The locked fingers' 2 × 15 g count: link 7's body is link 7 + hand + fingers."""
    robot = load_robot("panda")
    assert [j.name for j in robot.joints] == [f"panda_joint{i}" for i in range(1, 8)]
    assert float(robot.joints[-1].link.mass) == pytest.approx(0.735522 + 0.73 + 2 * 0.015)


def test_ur5_keeps_exact_zeros_and_limits():
    """UR5 writes π/2 as 1.57079632679: taken as exact, so the frames stay sparse."""
    robot = load_robot("ur5")
    rotation = robot.joints[1].link.rotation
    assert rotation.tolist() == [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]
    assert robot.joints[0].limits == (-6.28318530718, 6.28318530718)
    assert [str(e) for e in robot.gravity] == ["0", "0", "-g"]
    spec = SHIPPED_URDF["ur5"]
    exact = load_urdf(shipped_urdf_path("ur5"), tip=spec.tip, angle_tolerance=0.0)
    assert exact.joints[1].link.rotation[0, 0] != 0
    assert_close(exact.numeric().homes, robot.numeric().homes, 1e-11, "snapped frames")


def test_rpy_matrix_is_urdf_convention_with_exact_quarter_turns():
    rng = np.random.default_rng(5)
    for _ in range(20):
        rpy = rng.uniform(-np.pi, np.pi, 3)
        assert_close(rpy_matrix(rpy), pin.rpy.rpyToMatrix(*rpy), 1e-15, "rpy")
    quarter = rpy_matrix([math.pi / 2, -1.57079632679, math.pi])
    assert set(np.unique(quarter)) <= {-1.0, 0.0, 1.0}


# --------------------------------------------------------------------------- random chains
def _origin(xyz, rpy) -> str:
    return f'<origin xyz="{" ".join(map(repr, xyz))}" rpy="{" ".join(map(repr, rpy))}"/>'


def _inertial(rng, mass=None) -> str:
    mass = float(rng.uniform(0.2, 3.0)) if mass is None else mass
    inertia = random_inertia(rng) * (mass > 0)
    ixx, ixy, ixz, iyy, iyz, izz = (repr(float(inertia[i, j])) for i, j in
                                    ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
    return (f"<inertial><mass value=\"{mass!r}\"/>{_origin(*_pose(rng))}"
            f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" '
            f'izz="{izz}"/></inertial>')


def _pose(rng):
    xyz = rng.uniform(-0.4, 0.4, 3)
    if rng.random() < 0.4:   # quarter turns, as real URDFs have
        rpy = rng.integers(-2, 3, 3) * (math.pi / 2)
    else:
        rpy = rng.uniform(-math.pi, math.pi, 3)
    return xyz.tolist(), [float(a) for a in rpy]


def random_urdf(seed: int, moving: int) -> tuple[str, str]:
    """A random chain with fixed joints in between, fixed side links, prismatic and
    continuous joints, unnormalized axes, rotated inertials, massless moving links
    carried by a massive fixed child. Returns (URDF text, tip link)."""
    rng = np.random.default_rng(seed)
    parts = [f'<robot name="random{seed}">', f'<link name="base">{_inertial(rng)}</link>']
    parent = "base"

    def joint(name, kind, child, axis=None, limit=True):
        text = f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
        text += f'<child link="{child}"/>{_origin(*_pose(rng))}'
        if axis is not None:
            text += f'<axis xyz="{" ".join(map(repr, axis))}"/>'
        if limit and kind in ("revolute", "prismatic"):
            text += '<limit lower="-2" upper="2" effort="1" velocity="1"/>'
        return text + "</joint>"

    for i in range(moving):
        if rng.random() < 0.5:   # a fixed joint and an intermediate link before the joint
            massless = rng.random() < 0.5
            parts.append(f'<link name="mid{i}">{"" if massless else _inertial(rng)}</link>')
            parts.append(joint(f"fix{i}", "fixed", f"mid{i}"))
            parent = f"mid{i}"
        kind = rng.choice(["revolute", "revolute", "continuous", "prismatic"])
        axis = rng.normal(size=3) * rng.uniform(0.5, 3.0)
        if rng.random() < 0.4:
            axis = np.eye(3)[rng.integers(3)] * rng.choice([1.0, -1.0, 2.0])
        massless_moving = i > 0 and rng.random() < 0.2
        parts.append(f'<link name="l{i}">{_inertial(rng, 0.0 if massless_moving else None)}'
                     "</link>")
        parts.append(joint(f"j{i}", kind, f"l{i}", axis.tolist()))
        parent = f"l{i}"
        if massless_moving or rng.random() < 0.4:   # a fixed link carried by l{i}
            parts.append(f'<link name="side{i}">{_inertial(rng)}</link>')
            parts.append(joint(f"side_fix{i}", "fixed", f"side{i}"))
            parent = f"l{i}"
    tip = f"l{moving - 1}"
    if rng.random() < 0.5:
        parts.append('<link name="tool"/>')
        parts.append(joint("tool_fix", "fixed", "tool"))
        tip = "tool"
    parts.append("</robot>")
    return "\n".join(parts), tip


@pytest.mark.parametrize("seed", range(12))
def test_random_urdf_chain_agrees_with_pinocchio_urdf_parser(seed):
    moving = 1 + seed % 5
    text, tip = random_urdf(seed, moving)
    robot = robot_from_urdf(text, f"<random{seed}.urdf>", tip=tip)
    assert robot.dof == moving
    model = derive(robot)
    f = model.lambdify(list(NAMES), ["q", "qd", "qdd", "p"])
    pin_model = pin.buildModelFromXML(text)
    pin_model.gravity.linear = np.array([0.0, 0.0, -9.81])
    rng = np.random.default_rng(seed)
    compare(model, f, pin_model, rng, states=4)
    numeric_robot = robot.numeric()
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, moving))
    ref = pin_dynamics(pin_model, [j.name for j in robot.joints], q, qd, qdd)
    assert_close(numeric.mass_matrix(numeric_robot, q), ref["M"], 1e-9, "numeric M")
    assert_close(numeric.inverse_dynamics(numeric_robot, q, qd, qdd), ref["tau"], 1e-9,
                 "numeric tau")


def test_dropped_branch_warns_and_does_not_count():
    text, tip = random_urdf(3, 3)
    branch = ('<link name="arm2"><inertial><mass value="5"/><inertia ixx="1" iyy="1" izz="1"/>'
              '</inertial></link><joint name="branch" type="revolute"><parent link="l0"/>'
              '<child link="arm2"/><axis xyz="0 0 1"/></joint>')
    with pytest.warns(URDFWarning, match="branch"):
        branched = robot_from_urdf(text.replace("</robot>", branch + "</robot>"), tip=tip)
    assert branched == robot_from_urdf(text, tip=tip)


def test_locked_joint_is_a_fixed_joint():
    text, tip = random_urdf(4, 4)
    locked = robot_from_urdf(text, tip=tip, lock=["j1"])
    fixed = robot_from_urdf(text.replace('name="j1" type="revolute"', 'name="j1" type="fixed"')
                            .replace('name="j1" type="continuous"', 'name="j1" type="fixed"')
                            .replace('name="j1" type="prismatic"', 'name="j1" type="fixed"'),
                            tip=tip)
    assert locked.dof == 3 and locked == fixed


def test_default_tip_is_the_single_leaf_body():
    text, tip = random_urdf(6, 2)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert robot_from_urdf(text).joints == robot_from_urdf(text, tip=tip).joints


def test_cli_generates_an_importable_package_from_a_urdf(tmp_path):
    from codegen.cli import main

    text, tip = random_urdf(1, 2)
    path = tmp_path / "two.urdf"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    result = CliRunner().invoke(main, ["generate", "--urdf", str(path), "--tip", tip, "--name",
                                       "twolink", "--out", str(out), "--no-casadi",
                                       "--no-compile"])
    assert result.exit_code == 0, result.output
    for file in ("__init__.py", "twolink.c", "twolink.h", "twolink_numpy.py", "manifest.json"):
        assert (out / "twolink" / file).is_file()
    numpy_module = importlib.util.spec_from_file_location("twolink_numpy",
                                                          out / "twolink" / "twolink_numpy.py")
    module = importlib.util.module_from_spec(numpy_module)
    numpy_module.loader.exec_module(module)
    q = np.array([0.3, -0.2])
    robot = robot_from_urdf(text, tip=tip)
    assert_close(module.mass_matrix(q), numeric.mass_matrix(robot.numeric(), q), 1e-12, "M")
    bad = CliRunner().invoke(main, ["generate", "--tip", "x"])
    assert bad.exit_code != 0 and "--urdf" in bad.output


# --------------------------------------------------------------------------- bad URDFs
INERTIAL = '<inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1"/></inertial>'


def two_link(joint2: str = 'type="revolute"', link2: str = INERTIAL, extra: str = "",
             axis: str = '<axis xyz="0 0 1"/>') -> str:
    return f"""<robot name="bad">
      <link name="base"/>
      <link name="a">{INERTIAL}</link>
      <link name="b">{link2}</link>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <axis xyz="1 0 0"/></joint>
      <joint name="j2" {joint2}><parent link="a"/><child link="b"/>{axis}</joint>
      {extra}
    </robot>"""


BAD = {
    "mimic": (two_link(axis='<axis xyz="0 0 1"/><mimic joint="j1"/>'), "joint 'j2'", "mimic"),
    "floating": (two_link('type="floating"'), "joint 'j2'", "floating"),
    "planar": (two_link('type="planar"'), "joint 'j2'", "planar"),
    "unknown type": (two_link('type="ball"'), "joint 'j2'", "not a URDF joint type"),
    "zero axis": (two_link(axis='<axis xyz="0 0 0"/>'), "joint 'j2'", "zero"),
    "bad number": (two_link(axis='<axis xyz="0 zero 1"/>'), "joint 'j2'", "not 3 numbers"),
    "missing inertial": (two_link(link2=""), "link 'b'", "moves no mass"),
    "negative mass": (two_link(link2=INERTIAL.replace('"1"/>', '"-2"/>', 1)), "link 'b'",
                      "negative"),
    "zero total mass": (two_link(link2=INERTIAL.replace('value="1"', 'value="0"')), "link 'b'",
                        "total mass 0"),
    "massless subtree": (two_link(link2="", extra='<link name="c"/><joint name="j3" '
                                  'type="revolute"><parent link="b"/><child link="c"/>'
                                  '<axis xyz="0 1 0"/></joint>'), "link 'b'", "moves no mass"),
    "closed loop": (two_link(extra='<joint name="loop" type="fixed"><parent link="base"/>'
                                   '<child link="b"/></joint>'), "link 'b'", "two parents"),
    "undefined link": (two_link(extra='<joint name="j3" type="fixed"><parent link="b"/>'
                                      '<child link="ghost"/></joint>'), "joint 'j3'", "ghost"),
    "duplicate link": (two_link(extra=f'<link name="a">{INERTIAL}</link>'), "link 'a'",
                       "defined twice"),
    "several roots": (two_link(extra='<link name="island"/>'), "root links", "island"),
    "invalid xml": ("<robot name='bad'><link name='a'></robot>", "invalid XML", "mismatched"),
    "not a robot": ("<model/>", "root element", "<robot>"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_urdf_gives_a_clear_error(case):
    text, where, problem = BAD[case]
    with pytest.raises(URDFError) as info:
        robot_from_urdf(text, "bad.urdf")
    message = str(info.value)
    assert message.startswith("bad.urdf: "), message
    assert where in message and problem in message, message


def test_massless_links_and_point_masses_are_taken_as_the_urdf_spec_has_them():
    """A massless moving link with mass beyond it (the virtual link of a two-axis joint)
    is kept with one warning, and a zero inertia tensor is a point mass; M is positive
    definite and equals Pinocchio's."""
    def inertial(mass: float, moment: float, z: float = 0.0) -> str:
        return (f'<inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/><inertia '
                f'ixx="{moment}" ixy="0" ixz="0" iyy="{moment}" iyz="0" izz="{moment}"/>'
                '</inertial>')

    def joint(name: str, parent: str, child: str, axis: str, z: float) -> str:
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child '
                f'link="{child}"/><origin xyz="0 0 {z}"/><axis xyz="{axis}"/><limit '
                'lower="-3" upper="3" effort="10" velocity="1"/></joint>')

    text = ('<robot name="shoulder"><link name="base"/>'
            f'<link name="a">{inertial(1, 0.1, 0.2)}</link><link name="b"/>'
            f'<link name="c">{inertial(2, 0, 0.3)}</link>'
            + joint("j1", "base", "a", "1 0 0", 0) + joint("j2", "a", "b", "0 0 1", 0.4)
            + joint("j3", "b", "c", "0 1 0", 0) + "</robot>")
    with pytest.warns(URDFWarning, match="link 'b' .* is massless"):
        robot = robot_from_urdf(text, "virtual.urdf")
    assert [float(j.link.mass) for j in robot.joints] == [1.0, 0.0, 2.0]
    model = pin.buildModelFromXML(text)
    numbers = robot.numeric()
    q = np.array([0.3, -0.5, 0.8])
    mass = numeric.crba(numbers, q)
    expected = pin.crba(model, model.createData(), q)
    assert_close(mass, np.triu(expected) + np.triu(expected, 1).T, 1e-12, "M")
    assert np.linalg.eigvalsh(mass).min() > 0


def test_an_inertia_beyond_the_triangle_inequality_is_kept_with_a_warning():
    """No rigid body has it, but Pinocchio's parser takes it (MuJoCo's refuses it): kept
    as the file gives it, with one warning naming the link and the moments."""
    text = two_link(link2=INERTIAL.replace('izz="1"', 'izz="5"'))
    with pytest.warns(URDFWarning, match=r"link 'b' .*<inertial> violates the triangle "
                                         r"inequality \(principal moment 5 exceeds"):
        robot = robot_from_urdf(text, "bad.urdf")
    assert float(robot.joints[1].link.inertia[2, 2]) == 5.0


def test_several_leaves_without_tip_keep_the_tree():
    """A branching URDF without ``tip`` is the tree (once an error listing the leaves, "b, c"),
    and with ``tip`` the chain to it, the other branch dropped with a warning."""
    text = two_link(extra=f'<link name="c">{INERTIAL}</link><joint name="j3" type="revolute">'
                          '<parent link="a"/><child link="c"/><axis xyz="0 1 0"/></joint>')
    tree = robot_from_urdf(text, "tree.urdf")
    assert [j.name for j in tree.joints] == ["j1", "j2", "j3"]
    assert tree.parents == (-1, 0, 0) and tree.tool is None
    with pytest.warns(URDFWarning, match="j3"):
        chain = robot_from_urdf(text, "tree.urdf", tip="b")
    assert chain.joints == tree.joints[:2] and chain.parents == ()


def test_bad_options_give_clear_errors(tmp_path):
    with pytest.raises(URDFError, match=r"tip 'nowhere'.*not a link"):
        robot_from_urdf(two_link(), "bad.urdf", tip="nowhere")
    with pytest.raises(URDFError, match=r"tip 'base'.*no moving joint"):
        robot_from_urdf(two_link(), "bad.urdf", tip="base")
    with pytest.raises(URDFError, match=r"joint 'j9'.*cannot be locked"):
        robot_from_urdf(two_link(), "bad.urdf", lock=["j9"])
    with pytest.raises(URDFError, match="not a valid robot name"):
        robot_from_urdf(two_link(), "bad.urdf", name="Bad-Name")
    with pytest.raises(URDFError, match="file not found"):
        load_urdf(tmp_path / "absent.urdf")
    # a mimic joint can be locked away
    assert robot_from_urdf(BAD["mimic"][0], lock=["j2"]).dof == 1
