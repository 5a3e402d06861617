"""Generated dynamics of kinematic trees against Pinocchio (joints on their parent's joint,
:mod:`sim.pinocchio_model`), to 1e-9 relative.

Both derivations (the recursive one of the generated code, Kane's reference) on random
trees (:func:`random_robots.random_tree`: branching, several joints on the base,
prismatic joints, general axes, full inertias, random gravity); and whole generated
packages, compiled C and numpy, with derivatives: M, C, G, h, τ, q̈ (``aba``), ∂τ
(``computeRNEADerivatives``), ∂q̈ (``computeABADerivatives``), the tool frame's pose,
Jacobians and J̇q̇, the regressor and the base regressor. The tree's structure is checked
as a structure: M's and C's entries between branches are exact zeros of the derivation,
and forward dynamics' LTDL factors have no fill-in.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from conftest import evaluate
from generation import import_generated
from hypothesis import HealthCheck, given, settings
from physics_checks import check_physics
from pinocchio_reference import dynamics
from random_robots import random_tree, trees
from test_kinematics import pinocchio_reference
from test_pinocchio import check_against_pinocchio
from test_tree_numeric import related, two_arms, y_tree
from tolerances import assert_close

from codegen import kane, recursive
from codegen.emit import generate
from codegen.kinematics import FRAMES
from codegen.ldlt import ldlt_factors, ltdl_factors
from codegen.loaders import SHIPPED, load_robot, shipped_path
from codegen.model import Definitions
from sim.kinematics import pinocchio_tool_model
from sim.pinocchio_model import pinocchio_model


def check_structure(robot, model) -> None:
    """Entries of M and C between joints on different branches are exact zeros."""
    apart = ~related(robot)
    for name in ("M", "C"):
        matrix = getattr(model, name)
        for i, j in zip(*np.nonzero(apart), strict=True):
            assert matrix[i, j] == 0, f"{name}[{i}, {j}] between branches: {matrix[i, j]}"


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees)
def test_random_trees_both_derivations_agree_with_pinocchio(tree):
    seed, dof = tree
    robot = random_tree(seed, min(dof, 6))
    rng = np.random.default_rng(seed)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
    for derive in (recursive.derive, kane.derive):
        model = derive(robot)
        check_structure(model.robot, model)
        f = model.lambdify(["M", "C", "G", "h", "tau"], ["q", "qd", "qdd", "p"])
        check_against_pinocchio(model, f, None, rng, states=2)
        check_physics(lambda q, qd, qdd, m=model, f=f: evaluate(m, f, q, qd, qdd, np.zeros(0)),
                      model.robot.numeric(), q, qd, qdd)


def test_tree_factors_have_no_fill_in():
    """LTDL's L is zero wherever M is (between branches); a top-down LDLᵀ is not."""
    robot = y_tree()
    model = recursive.derive(robot)
    tree = ltdl_factors(model.M, robot.parent_array, Definitions(prefix="t"))
    dense = ldlt_factors(model.M, Definitions(prefix="d"))
    apart = ~related(robot)
    below = [(i, j) for i, j in zip(*np.nonzero(apart), strict=True) if j < i]
    assert below and all(tree.lower[i][j] == 0 for i, j in below)
    assert any(dense.lower[i][j] != 0 for i, j in below)


def pinocchio_derivatives(model, q, qd, qdd, tau):
    data = model.createData()
    dq, dv, _ = (np.array(x) for x in pin.computeRNEADerivatives(model, data, q, qd, qdd))
    pin.computeABADerivatives(model, data, q, qd, tau)
    minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    return dq, dv, np.array(data.ddq_dq), np.array(data.ddq_dv), minv


@pytest.fixture(scope="module", params=["random", "two_arms"])
def package(request, tmp_path_factory):
    """(robot, compiled package, numpy module) of a generated tree with derivatives."""
    if request.param == "random":
        robot = replace(random_tree(20261224, 6), name="random_tree_pkg")
    else:
        robot = replace(two_arms(), name="two_arms_pkg")
    root = tmp_path_factory.mktemp("trees")
    generate(robot, root, derivatives=True)
    pkg = import_generated(root, robot.name)
    return robot, pkg, import_generated(root, f"{robot.name}.{robot.name}_numpy")


def test_generated_tree_agrees_with_pinocchio(package):
    robot, pkg, numpy_module = package
    model = pinocchio_model(robot)
    tool_model, tool = pinocchio_tool_model(robot)
    rng = np.random.default_rng(7)
    n = robot.dof
    for _ in range(3):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, n))
        ref = dynamics(model, q, qd, qdd)
        tau = ref["tau"]
        dq, dv, aq, av, minv = pinocchio_derivatives(model, q, qd, qdd, tau)
        pose, jac, bias = pinocchio_reference(tool_model, tool, q, qd)
        for backend, f in (("c", pkg), ("numpy", numpy_module)):
            def close(ours, expected, what, backend=backend):
                assert_close(np.asarray(ours), expected, 1e-9, f"{robot.name} {backend} {what}")

            close(f.mass_matrix(q), ref["M"], "M")
            close(f.coriolis_matrix(q, qd), ref["C"], "C")
            close(f.gravity(q), ref["G"], "G")
            close(f.nonlinear_effects(q, qd), ref["h"], "h")
            close(f.inverse_dynamics(q, qd, qdd), tau, "tau")
            close(f.forward_dynamics(q, qd, tau), ref["qdd"], "qdd")
            ours_dq, ours_dv = f.inverse_dynamics_derivatives(q, qd, qdd)
            close(ours_dq, dq, "dtau/dq")
            close(ours_dv, dv, "dtau/dqd")
            ours_aq, ours_av, ours_minv = f.forward_dynamics_derivatives(q, qd, tau)
            close(ours_aq, aq, "dqdd/dq")
            close(ours_av, av, "dqdd/dqd")
            close(ours_minv, minv, "dqdd/dtau")
            close(f.forward_kinematics(q), pose, "tool pose")
            for frame, expected in jac.items():
                close(getattr(f, f"jacobian_{frame}")(q), expected, f"J {frame}")
            close(f.jacobian_dot_qd(q, qd), bias, "dJ qd")
            close(f.regressor(q, qd, qdd) @ f.standard_parameters(), tau, "Y pi")
            close(f.base_regressor(q, qd, qdd) @ f.base_parameters(f.standard_parameters()), tau,
                  "Y_b pi_b")


def test_generated_tree_matrices_keep_the_structural_zeros(package):
    """M, C and ∂τ/∂q of the generated code are exactly 0 between branches at any state."""
    robot, pkg, _ = package
    apart = ~related(robot)
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
    assert apart.any()
    for value in (pkg.mass_matrix(q), pkg.coriolis_matrix(q, qd),
                  pkg.inverse_dynamics_derivatives(q, qd, qdd)[0]):
        assert np.all(value[apart] == 0.0)



@pytest.mark.parametrize("name", ["allegro_hand", "baxter"])
def test_shipped_tree_frames_agree_with_pinocchio_urdf_frames(name, rng):
    """The fingertips' and grippers' frames (``--frame NAME=LINK`` of the shipped entry) of
    the generated package against Pinocchio's URDF parser (locked joints reduced): pose,
    the three Jacobians, J̇q̇."""
    import importlib

    pkg = importlib.import_module(f"generated.{name}")
    robot, spec = load_robot(name), SHIPPED[name]
    model = pin.buildModelFromUrdf(str(shipped_path(name)))
    if spec.lock:
        model = pin.buildReducedModel(model, [model.getJointId(j) for j in spec.lock],
                                      pin.neutral(model))
    assert [model.names[k] for k in range(1, model.njoints)] == [j.name for j in robot.joints]
    assert len(spec.frames) == len(robot.frames) >= 2
    for request, frame in zip(spec.frames, robot.frames, strict=True):
        frame_id = model.getFrameId(request.rpartition("=")[2])
        for _ in range(3):
            q, qd = rng.uniform(-np.pi, np.pi, size=(2, robot.dof))
            pose, jac, bias = pinocchio_reference(model, frame_id, q, qd)
            what = f"{name} {frame.name}"
            assert_close(getattr(pkg, f"forward_kinematics_{frame.name}")(q), pose, 1e-9,
                         f"{what} pose")
            for f in FRAMES:
                assert_close(getattr(pkg, f"jacobian_{f}_{frame.name}")(q), jac[f], 1e-9,
                             f"{what} J {f}")
            assert_close(getattr(pkg, f"jacobian_dot_qd_{frame.name}")(q, qd), bias, 1e-9,
                         f"{what} dJ qd")
