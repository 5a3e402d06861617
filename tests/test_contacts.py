"""Rigid contacts on a floating base against Pinocchio's constraint dynamics, to 1e-9.

``contact_jacobian``, ``contact_drift`` and ``contact_dynamics`` (:mod:`codegen.contacts`)
against ``pin.RigidConstraintModel(CONTACT_3D / CONTACT_6D, ..., LOCAL)`` with
``initConstraintDynamics`` + ``constraintDynamics`` (``data.ddq``, ``data.lambda_c``) and
``getFrameJacobian(LOCAL)``; a 6d contact's rows and λ are Pinocchio's with the halves
swapped ([ω; v], [n; f]). Checked on the checked-in ``generated/solo12`` (four point
feet; C and numpy, batched), ``generated/talos_reduced`` (two 6d soles; numpy, batched)
and a random floating tree with a 6d contact on its base body and a point contact on a
link (generated into a temporary folder, C and numpy), at random states with unit
quaternions; J q̈ + J̇v = 0 for the computed q̈. Then the declarations' errors.
"""

from __future__ import annotations

import importlib
import sys
import types
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from generation import GENERATED, import_generated
from random_robots import random_tree
from test_floating_dynamics import floating, random_state
from test_floating_kinematics import _pose
from tolerances import assert_close

from codegen.emit import generate
from codegen.loaders import RobotSpecError, load_robot, robot_from_dict, shipped_path
from codegen.robot import Frame, Robot
from sim.pinocchio_model import add_robot_frames, pinocchio_model

Matrix = sp.ImmutableMatrix
LOCAL = pin.ReferenceFrame.LOCAL
TYPES = {"point": pin.ContactType.CONTACT_3D, "6d": pin.ContactType.CONTACT_6D}


def _swap6(x: np.ndarray) -> np.ndarray:
    """Pinocchio's [linear; angular] (first axis) as [angular; linear]."""
    return np.concatenate([x[3:6], x[:3]])


class Reference:
    """Pinocchio's constraint dynamics of ``contacts`` ((frame id, type) pairs)."""

    def __init__(self, model, contacts):
        self.model, self.contacts = model, contacts
        self.models = pin.StdVec_RigidConstraintModel()
        self.datas = pin.StdVec_RigidConstraintData()
        for frame_id, kind in contacts:
            frame = model.frames[frame_id]
            cmodel = pin.RigidConstraintModel(TYPES[kind], model, frame.parentJoint,
                                              frame.placement, LOCAL)
            self.models.append(cmodel)
            self.datas.append(cmodel.createData())
        self.data = model.createData()
        pin.initConstraintDynamics(model, self.data, self.models, self.datas)

    def __call__(self, q, v, tau) -> dict:
        """J, γ, q̈ and λ in kanegen's row order."""
        model = self.model
        qdd = pin.constraintDynamics(model, self.data, q, v, tau, self.models,
                                     self.datas).copy()
        lam_c = self.data.lambda_c.copy()
        data = model.createData()
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q)
        rows, drift, lam, k = [], [], [], 0
        for frame_id, kind in self.contacts:
            jac = pin.getFrameJacobian(model, data, frame_id, LOCAL)
            if kind == "point":
                rows.append(jac[:3])
                drift.append(pin.getFrameClassicalAcceleration(model, data, frame_id,
                                                               LOCAL).linear)
                lam.append(lam_c[k:k + 3])
                k += 3
            else:
                rows.append(_swap6(jac))
                drift.append(_swap6(pin.getFrameAcceleration(model, data, frame_id,
                                                             LOCAL).vector))
                lam.append(_swap6(lam_c[k:k + 6]))
                k += 6
        return {"J": np.vstack(rows), "gamma": np.concatenate(drift), "qdd": qdd,
                "lam": np.concatenate(lam)}


def states(robot: Robot, seed: int, count: int = 3):
    rng = np.random.default_rng(seed)
    q, v, _ = (np.array(x) for x in zip(*(random_state(robot, rng) for _ in range(count)),
                                         strict=True))
    return q, v, rng.uniform(-3, 3, size=(count, robot.nv))


def check(modules: dict, reference: Reference, robot: Robot, seed: int, what: str) -> None:
    """Every module's three functions, batched and at one state, against ``reference``."""
    q, v, tau = states(robot, seed)
    refs = [reference(*s) for s in zip(q, v, tau, strict=True)]
    ref = {k: np.array([r[k] for r in refs]) for k in refs[0]}
    m = robot.contact_rows
    assert ref["J"].shape == (len(q), m, robot.nv)
    for backend, f in modules.items():
        def close(ours, expected, name, backend=backend):
            assert_close(np.asarray(ours), expected, 1e-9, f"{what} {backend} {name}")

        close(f.contact_jacobian(q), ref["J"], "J")
        close(f.contact_drift(q, v), ref["gamma"], "Jdot v")
        qdd, lam = f.contact_dynamics(q, v, tau)
        close(qdd, ref["qdd"], "qdd (constraintDynamics)")
        close(lam, ref["lam"], "lambda (lambda_c)")
        qdd0, lam0 = f.contact_dynamics(q[0], v[0], tau[0])
        close(qdd0, ref["qdd"][0], "qdd one state")
        close(lam0, ref["lam"][0], "lambda one state")
        held = np.einsum("kij,kj->ki", np.asarray(f.contact_jacobian(q)), np.asarray(qdd))
        held += np.asarray(f.contact_drift(q, v))
        assert np.abs(held).max() < 1e-9 * max(1.0, np.abs(ref["gamma"]).max()), \
            f"{what} {backend}: J qdd + Jdot v = {np.abs(held).max()}"
        # M qdd + h = tau + J^T lam: the sign of lambda (the force on the robot)
        residual = (np.einsum("kij,kj->ki", np.asarray(f.mass_matrix(q)), np.asarray(qdd))
                    + np.asarray(f.nonlinear_effects(q, v)) - tau
                    - np.einsum("kji,kj->ki", ref["J"], np.asarray(lam)))
        assert np.abs(residual).max() < 1e-8 * max(1.0, np.abs(tau).max()), what


def shipped_reference(name: str) -> tuple[Robot, Reference]:
    robot = load_robot(name)
    model = pin.buildModelFromUrdf(str(shipped_path(name)), pin.JointModelFreeFlyer())
    return robot, Reference(model, [(model.getFrameId(f), kind) for f, kind in robot.contacts])


def test_shipped_solo12_four_point_feet():
    import generated.solo12 as pkg
    from generated.solo12 import solo12_numpy

    robot, reference = shipped_reference("solo12")
    assert robot.contacts == tuple((f, "point") for f in ("FL_FOOT", "FR_FOOT", "HL_FOOT",
                                                          "HR_FOOT"))
    check({"c": pkg, "numpy": solo12_numpy}, reference, robot, 1, "solo12")


def numpy_only(name: str):
    """The numpy module of ``generated/<name>`` without its package's ``__init__`` (which
    compiles the C: talos_reduced's takes a minute or more from a cold cache)."""
    package = types.ModuleType(f"_numpy_of_{name}")
    package.__path__ = [str(GENERATED / name)]
    sys.modules[package.__name__] = package
    return importlib.import_module(f"{package.__name__}.{name}_numpy")


def test_shipped_talos_reduced_two_6d_soles():
    """numpy only (see :func:`numpy_only`); the C is the same program as solo12's."""
    robot, reference = shipped_reference("talos_reduced")
    assert robot.contacts == (("left_sole_link", "6d"), ("right_sole_link", "6d"))
    check({"numpy": numpy_only("talos_reduced")}, reference, robot, 2, "talos_reduced")


def random_contact_tree() -> Robot:
    """A random floating tree: a 6d contact on a frame of the base body (an offset) and a
    point contact on a frame of link 2, three joints from the base (λ = −1, 0, 1, −1: a
    link nearer the base could not hold a point with the base held, S singular)."""
    robot = floating(random_tree(20261227, 4), 6)
    assert robot.support(2) == (0, 1, 2)
    rng = np.random.default_rng(31)
    link = 2
    frames = (Frame("pad", -1, _pose(rng)),
              Frame("toe", link, Matrix(robot.joints[link].link.home) * _pose(rng)))
    return replace(robot, frames=frames, contacts=(("toe", "point"), ("pad", "6d")),
                   name="floating_contacts")


def test_generated_random_floating_tree_contacts(tmp_path):
    robot = random_contact_tree()
    generate(robot, tmp_path)
    pkg = import_generated(tmp_path, robot.name)
    numpy_module = import_generated(tmp_path, f"{robot.name}.{robot.name}_numpy")
    model = pinocchio_model(robot)
    ids = add_robot_frames(model, robot)
    reference = Reference(model, [(ids[f], kind) for f, kind in robot.contacts])
    check({"c": pkg, "numpy": numpy_module}, reference, robot, 3, "random tree")


def test_fixed_base_robots_have_no_contact_functions():
    from codegen.emit.function_set import family

    assert not family("contacts").applies(load_robot("panda"))
    assert family("contacts").applies(load_robot("solo12"))


def _floating_toml(**extra) -> dict:
    import tomllib

    data = tomllib.loads(shipped_path("puma560").read_text())
    data["base"] = {"type": "floating", "link": {
        "name": "torso", "mass": 2.0, "com": [0.1, 0, 0],
        "inertia": [[0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3]]}}
    data["frame"] = [{"name": "hand", "link": data["joints"][-1]["link"]["name"]},
                     {"name": "imu", "link": "torso"}]
    data.update(extra)
    return data


def test_poe_toml_contacts():
    robot = robot_from_dict(_floating_toml(contact=[{"frame": "hand", "type": "6d"},
                                                    {"frame": "imu", "type": "point"}]),
                            "f.toml")
    assert robot.contacts == (("hand", "6d"), ("imu", "point"))
    assert robot.contact_rows == 9


@pytest.mark.parametrize(("contacts", "message"), [
    ([{"frame": "foot", "type": "point"}], r"f\.toml: contact\[0\]\.frame: no frame on "
                                           r"request 'foot'; add it as a \[\[frame\]\]"),
    ([{"frame": "hand", "type": "3d"}], r"contact\[0\]\.type: contact type '3d' is not one "
                                        r"of point, 6d"),
    ([{"frame": "hand", "type": "point"}, {"frame": "hand", "type": "6d"}],
     r"contact\[1\]\.frame: duplicate contact on frame 'hand'"),
    ([{"frame": "hand"}], r"contact\[0\]\.type: missing required key"),
    ({"frame": "hand"}, r"contact: expected \[\[contact\]\] tables"),
])
def test_contact_errors_are_one_line(contacts, message):
    with pytest.raises(RobotSpecError, match=message) as info:
        robot_from_dict(_floating_toml(contact=contacts), "f.toml")
    assert "\n" not in str(info.value)


def test_contacts_need_a_floating_base():
    data = _floating_toml(contact=[{"frame": "hand", "type": "point"}])
    del data["base"]
    data["frame"] = data["frame"][:1]
    with pytest.raises(RobotSpecError, match="contacts need a floating base"):
        robot_from_dict(data, "f.toml")


def test_urdf_contact_option_adds_its_frame():
    """``--contact FRAME[=type]`` (``load_robot(contacts=...)``): the frame on request is
    asked for when no ``--frame`` names it; a wrong type is one line."""
    robot = load_robot(shipped_path("solo12"), frames=["FL_FOOT"],
                       contacts=["FL_FOOT", "base_link=6d"])
    assert [f.name for f in robot.frames] == ["FL_FOOT", "base_link"]
    assert robot.contacts == (("FL_FOOT", "point"), ("base_link", "6d"))
    with pytest.raises(RobotSpecError, match=r"--contact FL_FOOT=6D: contact type '6D'"):
        load_robot(shipped_path("solo12"), contacts=["FL_FOOT=6D"])


@pytest.mark.parametrize(("argv", "expect"), [
    (["--urdf", "SOLO", "--floating", "--contact", "FL_FOOT=3d"],
     "--contact FL_FOOT=3d: contact type '3d' is not one of point, 6d"),
    (["--urdf", "SOLO", "--floating", "--contact", "FL_FOOT", "--contact", "FL_FOOT=6d"],
     "duplicate contact on frame 'FL_FOOT'"),
    (["--urdf", "SOLO", "--contact", "nolink"], "--contact nolink: no link 'nolink'"),
    (["planar2", "--contact", "tool"], "--contact needs --urdf FILE"),
])
def test_cli_contact_errors(tmp_path, argv, expect):
    from test_frames_on_request import run

    argv = [str(shipped_path("solo12")) if a == "SOLO" else a for a in argv]
    result = run("generate", *argv, "--out", str(tmp_path), "--no-compile", "--no-casadi")
    assert result.returncode != 0
    assert len(result.stderr.strip().splitlines()) == 1 or "Usage" in result.stderr, \
        result.stderr
    assert expect in result.stderr, result.stderr
    assert not any(tmp_path.iterdir())
