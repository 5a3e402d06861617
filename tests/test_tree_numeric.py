"""The numeric path on kinematic trees against Pinocchio, built independently with each
joint on its parent's joint (:mod:`sim.pinocchio_model`), to 1e-9 relative.

Random trees (:func:`random_robots.random_tree`: branching, several joints on the base,
prismatic joints, general axes, full inertias, random gravity) and hand-built ones (a
Y-shaped 3-joint tree, two 3-joint arms on a base): M (Kane's and the CRBA) with its
structural zeros between branches exactly 0, C, G, h, τ (Kane's and the RNEA), q̈ (solve,
the ABA and the branch-sparse LTDL, :mod:`sim.ltdl`), frames on every link (pose, the
three Jacobians, J̇q̇ and the classical acceleration), Ṁ − 2C skew. Pinocchio's Motion
is [v; ω], ours [ω; v] (:func:`test_kinematics.ours_order`). Chains are trees: the same
checks hold there.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from physics_checks import check_physics
from pinocchio_reference import dynamics
from random_robots import chains, random_robot, random_tree, trees
from test_kinematics import PIN_FRAMES, ours_order, pinocchio_reference
from tolerances import assert_close

from codegen.kinematics import FRAMES
from codegen.loaders.poe_toml import robot_from_dict
from codegen.robot import Robot
from sim import numeric
from sim.bench.synthetic import random_rotation
from sim.kinematics import forward_kinematics, jacobian, jacobian_dot_qd, pinocchio_tool_model
from sim.ltdl import ltdl, ltdl_solve
from sim.pinocchio_model import add_frame, add_robot_frames, joint_numbers, pinocchio_model


def related(robot: Robot) -> np.ndarray:
    """(n, n) whether joints i and j are on one branch (one supports the other)."""
    n = robot.dof
    out = np.zeros((n, n), dtype=bool)
    for i in range(n):
        out[i, list(robot.support(i))] = True
    return out | out.T


def numeric_state(robot: Robot, q, qd, qdd) -> dict[str, np.ndarray]:
    """M (CRBA), C, G, h, τ (Kane's) of the numeric path: :func:`check_physics`'s input."""
    nr = robot.numeric()
    return {"M": numeric.crba(nr, q), "C": numeric.coriolis_matrix(nr, q, qd),
            "G": numeric.gravity(nr, q), "h": numeric.nonlinear_effects(nr, q, qd),
            "tau": numeric.inverse_dynamics(nr, q, qd, qdd)}


def check_dynamics(robot: Robot, rng, states: int = 2) -> None:
    nr, model = robot.numeric(), pinocchio_model(robot)
    apart = ~related(robot)
    for _ in range(states):
        q, qd, qdd, tau = rng.uniform(-np.pi, np.pi, size=(4, robot.dof))
        ref = dynamics(model, q, qd, qdd)
        kane_m, crba_m = numeric.mass_matrix(nr, q), numeric.crba(nr, q)
        for name, mass in (("Kane", kane_m), ("CRBA", crba_m), ("Pinocchio", ref["M"])):
            assert not mass[apart].any(), f"{robot.name} {name} M between branches not 0"
        assert_close(kane_m, ref["M"], 1e-9, f"{robot.name} M")
        assert_close(crba_m, ref["M"], 1e-9, f"{robot.name} crba")
        assert_close(numeric.coriolis_matrix(nr, q, qd), ref["C"], 1e-9, f"{robot.name} C")
        assert_close(numeric.gravity(nr, q), ref["G"], 1e-9, f"{robot.name} G")
        assert_close(numeric.nonlinear_effects(nr, q, qd), ref["h"], 1e-9, f"{robot.name} h")
        assert_close(numeric.inverse_dynamics(nr, q, qd, qdd), ref["tau"], 1e-9,
                     f"{robot.name} tau")
        assert_close(numeric.rnea(nr, q, qd, qdd), ref["tau"], 1e-9, f"{robot.name} rnea")
        qdd_ref = pin.aba(model, model.createData(), q, qd, tau)
        assert_close(numeric.forward_dynamics(nr, q, qd, tau), qdd_ref, 1e-9, f"{robot.name} qdd")
        assert_close(numeric.aba(nr, q, qd, tau), qdd_ref, 1e-9, f"{robot.name} aba")
        lower, d = ltdl(crba_m, robot.parent_array)
        assert_close(lower.T @ np.diag(d) @ lower, crba_m, 1e-12, f"{robot.name} M = LᵀDL")
        assert not np.tril(lower, -1)[~related(robot)].any(), f"{robot.name} L fills in"
        assert_close(ltdl_solve(lower, d, robot.parent_array,
                                tau - numeric.nonlinear_effects(nr, q, qd)), qdd_ref, 1e-9,
                     f"{robot.name} qdd by LTDL")
    check_physics(lambda q, qd, qdd: numeric_state(robot, q, qd, qdd), nr, q, qd, qdd)


def random_pose(rng) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = random_rotation(rng), rng.uniform(-0.5, 0.5, 3)
    return pose


def check_frames(robot: Robot, rng) -> None:
    """A frame at each link's COM and one at a random pose on it, against Pinocchio's frame
    on that joint: pose, Jacobians (world, local, local-world-aligned), J̇q̇ and the
    classical acceleration J q̈ + J̇q̇ (local-world-aligned)."""
    nr, model = robot.numeric(), pinocchio_model(robot)
    joints, _ = joint_numbers(robot)
    frames = [(link, home) for link in range(robot.dof)
              for home in (nr.homes[link], random_pose(rng))]
    ids = [add_frame(model, joints, f"f{k}", link, home)
           for k, (link, home) in enumerate(frames)]
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
    assert_close(numeric.link_poses(nr, q),
                 np.array([forward_kinematics(nr, q, link) for link in range(robot.dof)]),
                 1e-15, "link poses = COM frames")
    data = model.createData()
    pin.forwardKinematics(model, data, q, qd, qdd)
    for (link, home), frame_id in zip(frames, ids, strict=True):
        what = f"{robot.name} frame on link {link}"
        pose, jac, bias = pinocchio_reference(model, frame_id, q, qd)
        assert_close(forward_kinematics(nr, q, link, home), pose, 1e-9, f"{what} pose")
        for name in FRAMES:
            ours = jacobian(nr, q, name, link, home)
            assert_close(ours, jac[name], 1e-9, f"{what} J {name}")
            off = [j for j in range(robot.dof) if j not in robot.support(link)]
            assert not ours[:, off].any(), f"{what} J {name}: a column off its support"
        assert_close(jacobian_dot_qd(nr, q, qd, link, home), bias, 1e-9, f"{what} Jdot qd")
        pin.forwardKinematics(model, data, q, qd, qdd)
        classical = pin.getFrameClassicalAcceleration(model, data, frame_id,
                                                      PIN_FRAMES["local_world_aligned"])
        assert_close(jacobian(nr, q, "local_world_aligned", link, home) @ qdd
                     + jacobian_dot_qd(nr, q, qd, link, home), ours_order(classical.vector),
                     1e-9, f"{what} classical acceleration")


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees)
def test_random_trees_agree_with_pinocchio(tree):
    seed, dof = tree
    robot = random_tree(seed, dof)
    rng = np.random.default_rng(seed)
    check_dynamics(robot, rng)
    check_frames(robot, rng)


def link(name: str, mass: float, com, moments, rotation=None) -> dict:
    return {"name": name, "mass": mass, "com": com, "inertia": np.diag(moments).tolist(),
            "rotation": rotation if rotation is not None else np.eye(3).tolist()}


def y_tree() -> Robot:
    """A trunk about z, two branches on it: a revolute one about x and a prismatic one along
    (0, 0.6, 0.8); a tool frame on the prismatic (last) link, a frame on request on the
    revolute branch's link."""
    turned = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    doc = {"name": "y_tree", "gravity": [0.0, 0.0, -9.81], "joints": [
        {"name": "trunk", "type": "revolute", "axis": [0, 0, 1], "point": [0, 0, 0],
         "link": link("trunk_link", 3.0, [0.02, 0.0, 0.3], [0.1, 0.12, 0.05])},
        {"name": "left", "type": "revolute", "axis": [1, 0, 0], "point": [0.2, 0, 0.6],
         "link": link("left_link", 1.5, [0.4, 0.05, 0.6], [0.01, 0.02, 0.025], turned)},
        {"name": "right", "type": "prismatic", "axis": [0, 0.6, 0.8],
         "link": link("right_link", 1.0, [-0.3, 0.1, 0.7], [0.02, 0.01, 0.02])}],
        "tool": {"position": [-0.3, 0.2, 0.9], "rotation": turned},
        "frame": [{"name": "left_hand", "link": "left_link", "position": [0.6, 0.0, 0.62],
                   "rotation": turned}]}
    return replace(robot_from_dict(doc, "<y_tree>"), parents=(-1, 0, 0))


def arm(side: str) -> list[dict]:
    """A 3-joint arm (z, then two y joints) standing at x = −0.3 (``left``) or 0.3."""
    x = -0.3 if side == "left" else 0.3
    return [
        {"name": f"base_{side}", "type": "revolute", "axis": [0, 0, 1], "point": [x, 0, 0],
         "link": link(f"shoulder_{side}", 4.0, [x, 0.01, 0.15], [0.05, 0.05, 0.02])},
        {"name": f"lift_{side}", "type": "revolute", "axis": [0, 1, 0], "point": [x, 0, 0.3],
         "link": link(f"upper_{side}", 2.0, [x + 0.2, 0, 0.3], [0.005, 0.03, 0.03])},
        {"name": f"elbow_{side}", "type": "revolute", "axis": [0, 1, 0], "point": [x + 0.4, 0, 0.3],
         "link": link(f"fore_{side}", 1.0, [x + 0.6, 0, 0.28], [0.002, 0.015, 0.015])}]


def two_arms() -> Robot:
    doc = {"name": "two_arms", "gravity": [0.0, 0.0, -9.81], "joints": arm("left") + arm("right")}
    return replace(robot_from_dict(doc, "<two arms>"), parents=(-1, 0, 1, -1, 3, 4))


@pytest.mark.parametrize("build", [y_tree, two_arms])
def test_hand_built_trees_agree_with_pinocchio(build, rng):
    robot = build()
    check_dynamics(robot, rng, states=3)
    check_frames(robot, rng)


def test_tool_and_requested_frames_of_a_tree(rng):
    robot = y_tree()
    model, frame_id = pinocchio_tool_model(robot)
    nr = robot.numeric()
    q, qd = rng.uniform(-np.pi, np.pi, size=(2, robot.dof))
    pose, jac, bias = pinocchio_reference(model, frame_id, q, qd)
    assert_close(forward_kinematics(nr, q), pose, 1e-9, "tool pose")
    for name in FRAMES:
        assert_close(jacobian(nr, q, name), jac[name], 1e-9, f"tool J {name}")
    assert not jacobian(nr, q, "world")[:, 1].any(), "the other branch moves the tool"
    assert_close(jacobian_dot_qd(nr, q, qd), bias, 1e-9, "tool Jdot qd")
    (frame,) = robot.frames
    ids = add_robot_frames(model, robot)
    home = np.array(frame.home.evalf(17), dtype=float)
    pose, jac, bias = pinocchio_reference(model, ids["left_hand"], q, qd)
    assert frame.link == 1
    assert_close(forward_kinematics(nr, q, frame.link, home), pose, 1e-9, "left hand pose")
    for name in FRAMES:
        assert_close(jacobian(nr, q, name, frame.link, home), jac[name], 1e-9,
                     f"left hand J {name}")
    assert_close(jacobian_dot_qd(nr, q, qd, frame.link, home), bias, 1e-9, "left hand J̇q̇")


def test_two_arms_on_a_base_are_two_independent_arms(rng):
    """M = diag(M_left, M_right), τ and the hand poses those of each arm alone."""
    robot = two_arms()
    alone = [robot_from_dict({"name": f"arm_{side}", "gravity": [0.0, 0.0, -9.81],
                              "joints": arm(side)}, "<arm>").numeric()
             for side in ("left", "right")]
    nr = robot.numeric()
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, 6))
    halves = (slice(0, 3), slice(3, 6))
    mass = numeric.crba(nr, q)
    assert not mass[:3, 3:].any() and not mass[3:, :3].any()
    tau = numeric.rnea(nr, q, qd, qdd)
    for part, half in zip(alone, halves, strict=True):
        assert_close(mass[half, half], numeric.mass_matrix(part, q[half]), 1e-12, "M block")
        assert_close(tau[half], numeric.inverse_dynamics(part, q[half], qd[half], qdd[half]),
                     1e-12, "tau of one arm")
    assert_close(forward_kinematics(nr, q, 2), forward_kinematics(alone[0], q[:3]), 1e-15,
                 "left hand")


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains)
def test_chains_are_trees(chain):
    """A chain with its parent array written out gives bit for bit the chain's numbers; the
    tree algorithms (CRBA, ABA) agree with Kane's path on it, and Pinocchio with both."""
    seed, dof = chain
    robot = random_robot(seed, dof)
    explicit = replace(robot, parents=tuple(range(-1, dof - 1))).numeric()
    nr = robot.numeric()
    rng = np.random.default_rng(seed)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, dof))
    for f, args in ((numeric.mass_matrix, (q,)), (numeric.coriolis_matrix, (q, qd)),
                    (numeric.inverse_dynamics, (q, qd, qdd)), (numeric.rnea, (q, qd, qdd)),
                    (forward_kinematics, (q,)), (jacobian, (q,)),
                    (jacobian_dot_qd, (q, qd))):
        assert np.array_equal(f(nr, *args), f(explicit, *args)), f.__name__
    assert_close(numeric.crba(nr, q), numeric.mass_matrix(nr, q), 1e-12, "crba")
    assert_close(numeric.aba(nr, q, qd, qdd), numeric.forward_dynamics(nr, q, qd, qdd), 1e-9,
                 "aba")
    check_dynamics(robot, rng, states=1)


@pytest.mark.parametrize("seed", range(40))
def test_random_tree_is_a_valid_depth_first_tree(seed):
    """λ(i) < i, every subtree a contiguous range of joints, a branch somewhere; inertias
    positive definite with the triangle inequality; gravity of random direction."""
    dof = 2 + seed % 7
    robot = random_tree(seed, dof)
    parents = robot.parent_array
    assert len(parents) == dof and all(-1 <= p < i for i, p in enumerate(parents))
    assert not robot.is_chain
    for i in range(dof):
        inside = [j for j in range(dof) if i in robot.support(j)]
        assert inside == list(range(i, i + len(inside))), f"subtree of {i} not contiguous"
    for inertia in robot.numeric().inertias:
        moments = np.linalg.eigvalsh(inertia[:3, :3])
        assert moments.min() > 0 and moments[2] <= moments[0] + moments[1]
        assert inertia[5, 5] > 0
    gravity = robot.numeric().gravity
    assert 1.0 <= np.linalg.norm(gravity) <= 15.0


def test_random_trees_branch_at_the_base_and_deep():
    shapes = [random_tree(seed, 6) for seed in range(20)]
    assert any(len(r.children(-1)) >= 3 for r in shapes)
    assert any(max(len(r.support(i)) for i in range(6)) >= 4 for r in shapes)
    assert any(j.type == "prismatic" for r in shapes for j in r.joints)
