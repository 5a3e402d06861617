"""Kinematics on a floating base against Pinocchio's free-flyer, to 1e-9 relative.

A frame's pose in the world is the base pose (p, R(quat)) composed with its pose in the
base frame; its Jacobians have nv columns in v's order (the free-flyer's six first),
rows [ω; v] (Pinocchio's rows swapped), in ``WORLD``, ``LOCAL`` and
``LOCAL_WORLD_ALIGNED``; J̇q̇ is ``getFrameClassicalAcceleration(..., LOCAL_WORLD_ALIGNED)``
after ``forwardKinematics(q, v, 0)``, the base's motion included. Checked:

- the checked-in ``generated/solo12`` (C and numpy, batched): its four feet against
  ``pin.buildModelFromUrdf(solo12.urdf, JointModelFreeFlyer())``'s frames, and its tool
  frame (the last link's COM frame) on :func:`sim.pinocchio_model.pinocchio_model`;
- frames of the base body itself (link −1): solo12's ``--frame base_link``, and a frame
  with an offset on a random floating tree;
- a random floating tree with frames on the base and on a link, generated (C and numpy,
  batched);
- a non-unit quaternion is taken as the rotation it names.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from generation import import_generated
from random_robots import random_tree
from test_floating_dynamics import floating, random_state
from tolerances import assert_close

from codegen.emit import generate
from codegen.kinematics import FRAMES, frame_kinematics
from codegen.loaders import load_robot, shipped_path
from codegen.robot import Frame, Robot
from codegen.symbols import trig_definitions, vector
from sim.pinocchio_model import add_frame, add_robot_frames, joint_numbers, pinocchio_model

Matrix = sp.ImmutableMatrix
PIN_FRAMES = {"world": pin.ReferenceFrame.WORLD, "local": pin.ReferenceFrame.LOCAL,
              "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED}
FEET = ("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT")


def swapped(rows: np.ndarray) -> np.ndarray:
    """Pinocchio's [v; ω] rows as [ω; v]."""
    return np.concatenate([rows[3:], rows[:3]])


def reference(model, frame_id: int, q, v) -> dict:
    """Pinocchio's pose, three Jacobians and classical acceleration (a = 0) of a frame, by
    our function names (no suffix)."""
    data = model.createData()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    out = {"forward_kinematics": data.oMf[frame_id].homogeneous.copy()}
    acc = swapped(pin.getFrameClassicalAcceleration(
        model, data, frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).vector)
    pin.computeJointJacobians(model, data, q)
    for name, rf in PIN_FRAMES.items():
        out[f"jacobian_{name}"] = swapped(np.asarray(
            pin.getFrameJacobian(model, data, frame_id, rf)))
    out["jacobian_dot_qd"] = acc
    return out


def references(model, frame_id: int, q, v) -> dict:
    """:func:`reference` at each of a batch of states, stacked."""
    rows = [reference(model, frame_id, a, b) for a, b in zip(q, v, strict=True)]
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def states(robot: Robot, seed: int, count: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    drawn = [random_state(robot, rng) for _ in range(count)]
    return np.array([s[0] for s in drawn]), np.array([s[1] for s in drawn])


def check_package(modules, suffix: str, ref: dict, q, v, what: str) -> None:
    """Each backend's five functions of one frame (``suffix``: ``""`` or ``_<frame>``),
    batched, against the stacked references."""
    for backend, module in modules.items():
        for name, expected in ref.items():
            args = (q, v) if name == "jacobian_dot_qd" else (q,)
            ours = np.asarray(getattr(module, name + suffix)(*args))
            assert_close(ours, expected, 1e-9, f"{what} {backend} {name}{suffix}")


def evaluate(robot: Robot, frame: Frame, q: np.ndarray, v: np.ndarray) -> dict:
    """The derivation's five outputs of ``frame`` at one state (lambdified SymPy)."""
    qs, vs = vector("q", robot.nq), vector("qd", robot.nv)
    kin = frame_kinematics(robot, qs, vs, link=frame.link, home=frame.home)
    definitions = [*trig_definitions(robot.resolved(), qs[7:], first=7), *kin.definitions]
    outputs = [list(kin.pose), *(list(kin.jacobians[f]) for f in FRAMES), list(kin.bias)]
    f = sp.lambdify([list(qs), list(vs)], outputs, modules="numpy",
                    cse=lambda e: (definitions, e))
    values = [np.array(x, dtype=float) for x in f(q, v)]
    return {"forward_kinematics": values[0].reshape(4, 4),
            **{f"jacobian_{name}": values[1 + k].reshape(6, robot.nv)
               for k, name in enumerate(FRAMES)},
            "jacobian_dot_qd": values[-1]}


@pytest.fixture(scope="module")
def solo12():
    import generated.solo12 as pkg
    from generated.solo12 import solo12_numpy

    return load_robot("solo12"), {"c": pkg, "numpy": solo12_numpy}


def test_shipped_solo12_feet_agree_with_pinocchios_urdf_parser(solo12):
    robot, modules = solo12
    assert [f.name for f in robot.frames] == list(FEET)
    model = pin.buildModelFromUrdf(str(shipped_path("solo12")), pin.JointModelFreeFlyer())
    q, v = states(robot, 21)
    for foot in FEET:
        check_package(modules, f"_{foot}", references(model, model.getFrameId(foot), q, v),
                      q, v, "solo12")


def test_shipped_solo12_tool_frame_agrees_with_pinocchio(solo12):
    """Without a tip, the tool frame is the last link's COM frame (HR_LOWER_LEG's)."""
    robot, modules = solo12
    model = pinocchio_model(robot)
    joints, _ = joint_numbers(robot)
    home = np.array(robot.joints[-1].link.home.evalf(17), dtype=float)
    frame_id = add_frame(model, joints, "tool", robot.dof - 1, home)
    q, v = states(robot, 22)
    check_package(modules, "", references(model, frame_id, q, v), q, v, "solo12 tool")


def test_solo12_base_link_frame_agrees_with_pinocchio():
    """``--frame base_link`` on a floating robot: the base body's frame (link −1)."""
    robot = load_robot(shipped_path("solo12"), floating=True, frames=["base_link", "FL_FOOT"])
    assert [(f.name, f.link) for f in robot.frames] == [("base_link", -1), ("FL_FOOT", 2)]
    model = pin.buildModelFromUrdf(str(shipped_path("solo12")), pin.JointModelFreeFlyer())
    q, v = states(robot, 23, count=2)
    for frame in robot.frames:
        for a, b in zip(q, v, strict=True):
            ours, ref = evaluate(robot, frame, a, b), reference(
                model, model.getFrameId(frame.name), a, b)
            for name in ref:
                assert_close(ours[name], ref[name], 1e-9, f"solo12 {frame.name} {name}")


def test_a_fixed_base_still_refuses_a_frame_on_its_base():
    with pytest.raises(Exception, match="no link 'base_link' moving with a joint"):
        load_robot(shipped_path("solo12"), floating=False, frames=["base_link"])


def _pose(rng: np.random.Generator) -> Matrix:
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rotation *= np.sign(np.linalg.det(rotation))
    home = np.eye(4)
    home[:3, :3], home[:3, 3] = rotation, rng.uniform(-0.3, 0.3, 3)
    return Matrix(4, 4, [sp.Float(x, 17) for x in home.ravel()])


def random_floating_tree() -> Robot:
    """A random floating tree with an IMU on the base body (an offset) and a frame on a
    link, in the base frame at home."""
    robot = floating(random_tree(20261226, 4), 5)
    rng = np.random.default_rng(26)
    link = robot.dof - 1
    on_link = Matrix(robot.joints[link].link.home) * _pose(rng)
    frames = (Frame("imu", -1, _pose(rng)), Frame("tip", link, on_link))
    return replace(robot, frames=frames, name="floating_frames")


def test_random_floating_tree_frames_agree_with_pinocchio():
    """The derivation of both frames, at one state each (the generated package below)."""
    robot = random_floating_tree()
    model = pinocchio_model(robot)
    ids = add_robot_frames(model, robot)
    q, v = states(robot, 27, count=2)
    for frame in robot.frames:
        for a, b in zip(q, v, strict=True):
            ours, ref = evaluate(robot, frame, a, b), reference(model, ids[frame.name], a, b)
            for name in ref:
                assert_close(ours[name], ref[name], 1e-9, f"random {frame.name} {name}")


def test_generated_random_floating_tree_frames_agree_with_pinocchio(tmp_path):
    robot = random_floating_tree()
    generate(robot, tmp_path)
    pkg = import_generated(tmp_path, robot.name)
    modules = {"c": pkg, "numpy": import_generated(tmp_path,
                                                   f"{robot.name}.{robot.name}_numpy")}
    model = pinocchio_model(robot)
    ids = add_robot_frames(model, robot)
    q, v = states(robot, 28)
    for frame in robot.frames:
        check_package(modules, f"_{frame.name}", references(model, ids[frame.name], q, v),
                      q, v, "random tree")
    shape = np.asarray(pkg.jacobian_world_imu(q)).shape
    assert shape == (len(q), 6, robot.nv)


def test_a_non_unit_quaternion_is_normalised(solo12):
    robot, modules = solo12
    q, v = states(robot, 29)
    scaled = q.copy()
    scaled[:, 3:7] *= 3.7
    for backend, module in modules.items():
        for name in ("forward_kinematics_FL_FOOT", "jacobian_world_FL_FOOT",
                     "jacobian_local_world_aligned_FL_FOOT"):
            fn = getattr(module, name)
            assert_close(fn(scaled), fn(q), 1e-12, f"{backend} {name}")
        assert_close(module.jacobian_dot_qd_FL_FOOT(scaled, v),
                     module.jacobian_dot_qd_FL_FOOT(q, v), 1e-12, f"{backend} Jdot qd")


def test_poe_toml_frame_on_the_floating_base_link():
    """A POE TOML ``[[frame]]`` whose link is the ``[base.link]``'s: link −1, in the base
    frame at home, against Pinocchio."""
    import tomllib

    from codegen.loaders import robot_from_dict

    data = tomllib.loads(shipped_path("puma560").read_text())
    data["base"] = {"type": "floating", "link": {
        "name": "torso", "mass": 2.0, "com": [0.1, 0, 0],
        "inertia": [[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3]]}}
    data["frame"] = [{"name": "imu", "link": "torso", "position": [0.1, 0.2, 0.3],
                      "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}]
    robot = robot_from_dict(data, "puma_floating.toml")
    assert [(f.name, f.link) for f in robot.frames] == [("imu", -1)]
    model = pinocchio_model(robot)
    ids = add_robot_frames(model, robot)
    q, v = states(robot, 30, count=1)
    ours, ref = evaluate(robot, robot.frames[0], q[0], v[0]), reference(model, ids["imu"],
                                                                         q[0], v[0])
    for name in ref:
        assert_close(ours[name], ref[name], 1e-9, f"puma imu {name}")
