"""Floating bases in the descriptions: the TOML ``[base]`` table (POE and DH), the URDF
``floating`` option (``load_urdf``, the URDF-based TOML key, ``--floating``) and a URDF's
floating root joint, and :func:`sim.pinocchio_model.pinocchio_model` of a floating robot
against Pinocchio's own free-flyer URDF model (generalized quantities only: our joint
frames are turned so that z is the axis, Pinocchio's follow the URDF)."""

from __future__ import annotations

import copy
import re

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from click.testing import CliRunner
from descriptions import INERTIAL, base_document, dumps
from example_robot_data import upstream

from codegen.cli import main
from codegen.loaders import load_robot, robot_from_dict
from codegen.loaders.frames import cli_requests
from codegen.loaders.urdf import URDFError, load_urdf, robot_from_urdf
from codegen.validation import RobotSpecError
from sim.pinocchio_model import (
    BASE_FIELDS,
    JOINT_FIELDS,
    add_robot_frames,
    base_numbers,
    model_numbers,
    pinocchio_model,
)

SOLO = "solo_description/robots/solo12.urdf"
BASE_LINK = {"name": "trunk", "mass": "m_b", "com": [0.01, 0, "0.02"],
             "inertia": [[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.25]]}


def floating_document(**base) -> dict:
    doc = base_document()
    doc["parameters"]["m_b"] = {"value": 3.0, "runtime": True}
    doc["base"] = {"type": "floating", "link": copy.deepcopy(BASE_LINK), **base}
    return doc


def write_toml(tmp_path, doc: dict, name: str = "arm.toml"):
    path = tmp_path / name
    path.write_text(dumps(doc), encoding="utf-8")
    return path


def message_of(path, **options) -> str:
    with pytest.raises(RobotSpecError) as info:
        load_robot(path, **options)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message and len(message) < 400, message
    return message


def expect(path, key: str, *fragments: str, **options) -> str:
    message = message_of(path, **options)
    assert message.startswith(f"{path}: {key}: "), message
    for fragment in fragments:
        assert fragment in message, message
    return message


# --------------------------------------------------------------------------- TOML [base]
def test_poe_floating_base(tmp_path):
    doc = floating_document()
    doc["joints"][1]["parent"] = "trunk"   # the base link's name names the base
    robot = load_robot(write_toml(tmp_path, doc))
    assert robot.floating and (robot.nq, robot.nv, robot.dof) == (9, 8, 2)
    assert robot.base.name == "trunk" and robot.base.mass == sp.Symbol("m_b", real=True)
    assert robot.parents == (-1, -1)
    numeric = robot.numeric({"m_b": 4.0})
    assert np.allclose(numeric.base_home[:3, 3], [0.01, 0, 0.02])
    assert np.allclose(numeric.base_inertia, np.diag([0.1, 0.2, 0.25, 4, 4, 4]))
    assert robot.resolved().base.mass == sp.Symbol("m_b", real=True)   # runtime: kept


def test_fixed_base_table_is_the_default(tmp_path):
    plain = robot_from_dict(base_document())
    doc = base_document()
    doc["base"] = {"type": "fixed"}
    assert robot_from_dict(doc) == plain and not plain.floating
    doc["base"] = {}
    assert robot_from_dict(doc) == plain


def test_dh_floating_base(tmp_path):
    doc = {"name": "dh_float", "convention": "standard", "gravity": [0, 0, -9.81],
           "base": {"type": "floating", "link": {**BASE_LINK, "mass": 2.0}},
           "joints": [{"name": "j1", "type": "revolute", "a": 0.3, "alpha": 0, "d": 0,
                       "link": {"name": "l1", "mass": 1.0, "com": [-0.15, 0, 0],
                                "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]]}}]}
    robot = load_robot(write_toml(tmp_path, doc))
    assert robot.floating and robot.nq == 8 and robot.base.name == "trunk"
    doc["base"]["type"] = "hover"
    expect(write_toml(tmp_path, doc, "bad.toml"), "base.type", "'hover'", "floating")


def set_path(doc: dict, path: str, value) -> dict:
    *head, last = path.split(".")
    table = doc
    for part in head:
        table = table[part]
    if value is DELETE:
        del table[last]
    else:
        table[last] = value
    return doc


DELETE = object()
BAD_BASES = [   # (change, key, fragments)
    ("base", "floating", "base", "expected a table"),
    ("base.type", "hover", "base.type", "is not a base type", "\"floating\""),
    ("base.type", 1, "base.type", "is not a base type"),
    ("base.type", "fixed", "base.link", "a fixed base has no link", "type = \"floating\""),
    ("base.link", DELETE, "base.link", "needs its link", "[base.link]"),
    ("base.mass", 1.0, "base.mass", "unknown key", "link, type"),
    ("base.link", [1, 2], "base.link", "expected a table"),
    ("base.link.mass", DELETE, "base.link.mass", "missing required"),
    ("base.link.mass", -1.0, "base.link.mass", "mass"),
    ("base.link.mass", "m_x", "base.link.mass", "m_x"),
    ("base.link.com", [0, 0], "base.link.com", "expected a list of 3"),
    ("base.link.inertia", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "base.link.inertia", "inertia"),
    ("base.link.rotation", [[1, 0, 0], [0, 1, 0], [0, 0, -1]], "base.link.rotation",
     "rotation"),
    ("base.link.name", "link1", "joints[0].link.name", "link1"),   # the base's taken first
    ("base.link.name", "1x", "base.link.name", "link"),
    ("base.link.colour", "red", "base.link.colour", "unknown key"),
]


@pytest.mark.parametrize(("change", "value", "key", "fragments"),
                         [(c, v, k, f) for c, v, k, *f in BAD_BASES],
                         ids=[f"{c}={'(deleted)' if v is DELETE else repr(v)}"[:40]
                              for c, v, *_ in BAD_BASES])
def test_bad_base_tables(tmp_path, change, value, key, fragments):
    doc = set_path(floating_document(), change, value)
    expect(write_toml(tmp_path, doc), key, *fragments)


def test_floating_option_on_a_toml_file_names_the_table(tmp_path):
    expect(write_toml(tmp_path, base_document()), "floating", "URDF files only", "[base]",
           floating=True)


# --------------------------------------------------------------------------- URDF
def massless_urdf(floating_root: bool = False) -> str:
    links = '<link name="body"/><link name="a"/>'
    joints = ('<joint name="j1" type="revolute"><parent link="body"/><child link="a"/>'
              '<axis xyz="0 0 1"/></joint>')
    if floating_root:
        links += '<link name="world"/>'
        joints += ('<joint name="free" type="floating"><parent link="world"/>'
                   '<child link="body"/></joint>')
    return f'<robot name="ghost">{links}{joints}</robot>'


def world_floating(text: str, root: str, origin: str = "") -> str:
    """``text`` with a ``world`` link above ``root`` through a floating joint."""
    extra = (f'<link name="world"/><joint name="free" type="floating"><parent link="world"/>'
             f'<child link="{root}"/>{origin}</joint>')
    return re.sub(r"</robot>\s*$", extra + "</robot>", text)


def test_solo12_floating_base_is_pinocchios_root_body():
    path = upstream(SOLO)
    robot = load_urdf(path, floating=True)
    assert (robot.nq, robot.nv, robot.dof) == (19, 18, 12) and robot.base.name == "base_link"
    inertia = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer()).inertias[1]
    base = robot.numeric()
    assert np.isclose(float(robot.base.mass), inertia.mass, rtol=1e-12)
    assert np.allclose(base.base_home[:3, 3], inertia.lever, atol=1e-12)
    assert np.allclose(base.base_home[:3, :3], np.eye(3))
    assert np.allclose(base.base_inertia[:3, :3], inertia.inertia, atol=1e-12)
    fixed = load_urdf(path)
    assert not fixed.floating and fixed.joints == robot.joints   # joints as on a fixed base


def test_floating_root_joint_loads_floating(tmp_path):
    path = upstream(SOLO)
    text = path.read_text(encoding="utf-8")
    plain = load_urdf(path, floating=True)
    for origin in ("", '<origin xyz="0 0 0.3" rpy="0 0 0.5"/>'):   # the origin is dropped
        rooted = robot_from_urdf(world_floating(text, "base_link", origin), str(path))
        assert rooted == plain
    assert robot_from_urdf(world_floating(text, "base_link"), floating=True) == plain
    with pytest.raises(URDFError, match=r"joint 'free': is the floating joint .*floating=True"):
        robot_from_urdf(world_floating(text, "base_link"), floating=False)
    locked = robot_from_urdf(world_floating(text, "base_link"), lock=["free"])
    assert not locked.floating and locked.joints == plain.joints


def test_floating_joint_elsewhere_and_planar_are_errors():
    chain = ('<robot name="r"><link name="base">' + INERTIAL + '</link><link name="a">'
             + INERTIAL + '</link><joint name="j" type="TYPE"><parent link="base"/>'
             '<child link="a"/><axis xyz="0 0 1"/></joint></robot>')
    with pytest.raises(URDFError, match=r"joint 'j': a floating joint is supported only"):
        robot_from_urdf(chain.replace("TYPE", "floating"))   # the root has mass
    with pytest.raises(URDFError, match=r"joint 'j': planar joints are not supported"):
        robot_from_urdf(chain.replace("TYPE", "planar"), floating=True)


def test_massless_base_with_massive_links_is_allowed():
    text = (f'<robot name="r"><link name="body"/><link name="a">{INERTIAL}</link>'
            '<joint name="j1" type="revolute"><parent link="body"/><child link="a"/>'
            '<axis xyz="0 0 1"/></joint></robot>')
    robot = robot_from_urdf(text, floating=True)
    assert robot.floating and robot.base.mass == 0


def test_all_massless_floating_robot_is_one_line_error(tmp_path):
    for text in (massless_urdf(), massless_urdf(floating_root=True)):
        path = tmp_path / "ghost.urdf"
        path.write_text(text, encoding="utf-8")
        expect(path, "link 'body' (the floating base's body)", "total mass 0", floating=True)
    path.write_text(massless_urdf(), encoding="utf-8")
    result = CliRunner().invoke(main, ["generate", "--urdf", str(path), "--floating",
                                       "--no-compile", "--out", str(tmp_path / "out")])
    assert result.exit_code == 1 and "Traceback" not in result.output, result.output
    errors = [line for line in result.output.splitlines() if line.startswith("Error: ")]
    assert len(errors) == 1 and "total mass 0" in errors[0], result.output
    result = CliRunner().invoke(main, ["generate", "planar2", "--floating", "--no-compile"])
    assert result.exit_code == 2 and "--floating needs --urdf FILE" in result.output


def test_urdf_toml_floating_key(tmp_path):
    path = upstream(SOLO)
    doc = {"name": "solo_float", "urdf": str(path), "floating": True,
           "parameters": {"m_payload": {"value": 0.5, "runtime": True}},
           "links": {"base_link": {"mass": "1.16115091 + m_payload"}}}
    robot = load_robot(write_toml(tmp_path, doc))
    assert robot.floating and robot.nq == 19
    payload = sp.Symbol("m_payload", real=True)
    assert robot.base.mass.free_symbols == {payload}
    assert float(robot.base.mass - payload) == pytest.approx(1.16115091, rel=1e-15)
    assert robot.numeric().base_inertia[3, 3] == pytest.approx(1.66115091)
    doc["floating"] = "yes"
    expect(write_toml(tmp_path, doc, "bad.toml"), "floating", "expected true or false")
    del doc["floating"]   # fixed: the root is no moving link
    expect(write_toml(tmp_path, doc, "fixed.toml"), "links.base_link", "no moving link")


# --------------------------------------------------------------------------- Pinocchio
def random_state(model: pin.Model, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    q = np.r_[rng.uniform(-1, 1, 3), rng.normal(size=4), rng.uniform(-np.pi, np.pi,
                                                                     model.nq - 7)]
    q[3:7] /= np.linalg.norm(q[3:7])
    v, a = rng.normal(size=(2, model.nv))
    return q, v, a


def generalized(model: pin.Model, q, v, a) -> dict[str, np.ndarray]:
    data = model.createData()
    mass = pin.crba(model, data, q)
    return {"M": np.triu(mass) + np.triu(mass, 1).T,
            "rnea": pin.rnea(model, data, q, v, a).copy(),
            "G": pin.computeGeneralizedGravity(model, data, q).copy()}


def assert_relative(ours: np.ndarray, ref: np.ndarray, what: str) -> None:
    error = np.abs(ours - ref).max() / max(np.abs(ref).max(), 1e-300)
    assert error < 1e-9, f"{what}: relative error {error:.3g}"


def test_floating_solo12_model_agrees_with_pinocchios_urdf_model(rng):
    path = upstream(SOLO)
    robot = load_urdf(path, floating=True, frames=cli_requests(str(path), ["FL_FOOT"]))
    ours = pinocchio_model(robot)
    ref = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert (ours.nq, ours.nv) == (ref.nq, ref.nv) == (robot.nq, robot.nv)
    assert list(ours.names) == list(ref.names)   # universe, root_joint, the joints
    ids = add_robot_frames(ours, robot)
    ours_data, ref_data = ours.createData(), ref.createData()
    for _ in range(3):
        q, v, a = random_state(ref, rng)
        mine, theirs = generalized(ours, q, v, a), generalized(ref, q, v, a)
        for name in ("M", "rnea", "G"):
            assert_relative(mine[name], theirs[name], name)
        for model, data in ((ours, ours_data), (ref, ref_data)):
            pin.framesForwardKinematics(model, data, q)
        assert_relative(ours_data.oMf[ids["FL_FOOT"]].homogeneous,
                        ref_data.oMf[ref.getFrameId("FL_FOOT")].homogeneous, "FL_FOOT")
    numbers = model_numbers(robot)           # the C++ loop's: −(n + 1), g, the base, joints
    mass, com, inertia = base_numbers(robot)
    assert numbers[0] == -(robot.dof + 1)
    np.testing.assert_array_equal(numbers[4:17], np.concatenate([[mass], com, inertia.ravel()]))
    assert numbers.size == 4 + BASE_FIELDS + robot.dof * JOINT_FIELDS


def test_base_link_rotation_is_turned_into_the_base_frame(rng):
    """A base link with COM axes R and inertia I equals one with axes 1 and R I Rᵀ."""
    turned = floating_document()
    c, s = np.cos(0.3), np.sin(0.3)
    rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    turned["base"]["link"]["rotation"] = rotation.tolist()
    straight = floating_document()
    inertia = rotation @ np.diag([0.1, 0.2, 0.25]) @ rotation.T
    straight["base"]["link"]["inertia"] = inertia.tolist()
    models = [pinocchio_model(robot_from_dict(doc)) for doc in (turned, straight)]
    assert models[0].nq == 9 and models[0].armature.shape == (8,)
    q, v, a = random_state(models[0], rng)
    first, second = (generalized(m, q, v, a) for m in models)
    for name in ("M", "rnea", "G"):
        assert_relative(first[name], second[name], name)
