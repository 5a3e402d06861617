"""The regressor on a floating base: τ = Y(q, v, v̇) π with Pinocchio's free-flyer rows
[f; n] first and the base link's ten parameters first (in the base frame), to 1e-9
relative against Pinocchio: ``rnea`` (shipped solo12 and a random floating tree; the
derivation, and the generated C and numpy, batched), ``computeJointTorqueRegressor`` of
the free-flyer model through the documented map (the base's block is the reordering
alone), the base form Y₁ π_b = τ, and the base parameters' count against the rank of
Pinocchio's regressor stacked over random states."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from generation import import_generated
from random_robots import random_tree
from regressor_cases import analysed, friction_chain, shipped
from test_floating_dynamics import floating, random_state
from tolerances import assert_close

from codegen import dynamics
from codegen.emit import generate, pipeline
from codegen.emit.worker import Pending
from codegen.joint_terms import with_joint_terms
from codegen.loaders import shipped_path
from codegen.regressor import (
    LINK_PARAMETERS,
    parameter_names,
)
from sim.bench.cases import pinocchio_map
from sim.pinocchio_model import pinocchio_model

TREE = replace(floating(random_tree(20261226, 5), 4), name="floating_regressor_tree")


def robots():
    return {"solo12": shipped("solo12"), "tree": TREE,
            "puma": replace(floating(shipped("puma560"), 11), name="puma_floating")}


def states(robot, rng, count=3):
    return [random_state(robot, rng) for _ in range(count)]


@pytest.mark.parametrize("name", ["solo12", "tree", "puma"])
def test_regressor_times_parameters_is_rnea(name):
    """Y π = Pinocchio's rnea of the free-flyer model; a scaled quaternion gives the same Y."""
    robot = robots()[name]
    _, y_of, pi = analysed(robot)
    model = pinocchio_model(robot)
    data = model.createData()
    assert parameter_names(robot)[:10] == tuple(f"{robot.base.name}.{p}"
                                                for p in LINK_PARAMETERS)
    for q, v, a in states(robot, np.random.default_rng(1)):
        y = y_of(q, v, a)
        assert y.shape == (robot.nv, 10 * (robot.dof + 1))
        assert_close(y @ pi, pin.rnea(model, data, q, v, a), 1e-9, f"{name} Y pi = rnea")
        scaled = q.copy()
        scaled[3:7] *= 3.7
        assert_close(y_of(scaled, v, a), y, 1e-12, f"{name} Y with a scaled quaternion")


@pytest.mark.parametrize("name", ["solo12", "tree", "puma"])
def test_regressor_matches_pinocchio(name):
    """Y = Y_pin T (computeJointTorqueRegressor with a JointModelFreeFlyer root), and
    T π is Pinocchio's own parameters of its model, base first."""
    robot = robots()[name]
    _, y_of, pi = analysed(robot)
    model = pinocchio_model(robot)
    data = model.createData()
    t = pinocchio_map(robot)
    for q, v, a in states(robot, np.random.default_rng(2)):
        y_pin = pin.computeJointTorqueRegressor(model, data, q, v, a).copy()
        assert_close(y_of(q, v, a), y_pin @ t, 1e-9, f"{name} Y = Y_pin T")
    pin_pi = np.concatenate([model.inertias[i].toDynamicParameters()
                             for i in range(1, model.njoints)])
    assert_close(t @ pi, pin_pi, 1e-12, f"{name} pi_pin = T pi")


def test_floating_friction_and_armature():
    """The drive terms' columns (sgn and tanh Coulomb, viscous, offset, armature) in the
    joints' rows: Y π is the floating derivation's τ with its joint terms."""
    robot = floating(friction_chain(), 5)
    _, y_of, pi = analysed(robot)
    names = parameter_names(robot)
    assert len(names) == len(pi) > 10 * (robot.dof + 1)
    tau = with_joint_terms(dynamics.derive(robot)).lambdify(["tau"], ["q", "qd", "qdd"])
    for q, v, a in states(robot, np.random.default_rng(7)):
        expected = np.asarray(tau(q, v, a), dtype=float).ravel()
        assert_close(y_of(q, v, a) @ pi, expected, 1e-10, "Y pi = tau with drive terms")


def pinocchio_rank(model, rng, count=30) -> int:
    """Rank of Pinocchio's regressor stacked over ``count`` random states (SVD of the
    column-normalised stack, 1e-9 of the largest singular value)."""
    data = model.createData()
    rows = []
    for _ in range(count):
        q = pin.randomConfiguration(model, -np.pi * np.ones(model.nq),
                                    np.pi * np.ones(model.nq))
        v, a = rng.uniform(-3, 3, size=(2, model.nv))
        rows.append(pin.computeJointTorqueRegressor(model, data, q, v, a).copy())
    stack = np.vstack(rows)
    norms = np.linalg.norm(stack, axis=0)
    s = np.linalg.svd(stack[:, norms > 0] / norms[norms > 0], compute_uv=False)
    return int(np.sum(s > 1e-9 * s[0]))


def check_package(pkg, numpy_module, model, robot, rng, what):
    """Y π, Y₁ π_b against rnea, C and numpy, batched and one state."""
    data = model.createData()
    q, v, a = (np.array(x) for x in zip(*states(robot, rng), strict=True))
    tau = np.array([pin.rnea(model, data, *s) for s in zip(q, v, a, strict=True)])
    for backend, f in (("c", pkg), ("numpy", numpy_module)):
        pi = f.standard_parameters()
        y, y1 = f.regressor(q, v, a), f.base_regressor(q, v, a)
        assert y.shape == (len(q), robot.nv, len(pi))
        assert_close(np.einsum("bij,j->bi", y, pi), tau, 1e-9, f"{what} {backend} Y pi")
        assert_close(np.einsum("bij,j->bi", y1, f.base_parameters(pi)), tau, 1e-9,
                     f"{what} {backend} Y1 pi_b")
        assert_close(f.regressor(q[0], v[0], a[0]), y[0], 1e-14, f"{what} {backend} one")
    assert_close(pkg.regressor(q, v, a), numpy_module.regressor(q, v, a), 1e-12,
                 f"{what} C = numpy")
    return pkg.base_regressor(q, v, a).shape[-1]


def test_generated_solo12_regressor():
    """The checked-in generated/solo12 against Pinocchio's URDF parser's free-flyer model;
    its base parameters' count is the rank of Pinocchio's stacked regressor (94 of 130)."""
    import generated.solo12 as pkg
    from generated.solo12 import solo12_numpy

    robot = shipped("solo12")
    model = pin.buildModelFromUrdf(str(shipped_path("solo12")), pin.JointModelFreeFlyer())
    b = check_package(pkg, solo12_numpy, model, robot, np.random.default_rng(3), "solo12")
    assert len(pkg.standard_parameters()) == 130
    q, v, a = (np.array(x) for x in zip(*states(robot, np.random.default_rng(5)), strict=True))
    # CasADi's SX through its VM (its C is checked on the random floating tree below: the
    # 3.9 MB of solo12's CasADi C take gcc -O3 78 s, the suite's largest single build)
    function = pkg.PACKAGE.casadi_functions["regressor"]
    p = np.array(pkg.PACKAGE.manifest.param_defaults)
    vm = np.stack([np.array(function(q[k], v[k], a[k], p)) for k in range(len(q))])
    assert_close(vm, pkg.regressor(q, v, a), 1e-12, "solo12 CasADi = C")
    assert b == pinocchio_rank(model, np.random.default_rng(4)) == 94


def test_generated_floating_tree_regressor(tmp_path, monkeypatch):
    """A random floating tree's generated package (compiled C, numpy and CasADi's C), its
    regressor family built in the pipeline's worker process (as `kanegen generate` does;
    generated/solo12 was made so, and the up-to-date test makes it in-process)."""
    workers = []

    class Spy(Pending):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            workers.append(self.in_worker)

    monkeypatch.setattr(pipeline, "usable_cpus", lambda: 2)
    monkeypatch.setattr(pipeline, "Pending", Spy)
    generate(TREE, tmp_path, backends=("casadi",), parallel=True)   # C, numpy, CasADi
    assert workers == [True]
    pkg = import_generated(tmp_path, TREE.name)
    numpy_module = import_generated(tmp_path, f"{TREE.name}.{TREE.name}_numpy")
    model = pinocchio_model(TREE)
    b = check_package(pkg, numpy_module, model, TREE, np.random.default_rng(5), "tree")
    assert b == pinocchio_rank(model, np.random.default_rng(6))
    q, v, a = (np.array(x) for x in zip(*states(TREE, np.random.default_rng(7)), strict=True))
    for fname in ("regressor", "base_regressor"):   # CasADi's C on a floating base
        assert_close(getattr(pkg.PACKAGE.casadi_c, fname)(q, v, a),
                     getattr(pkg, fname)(q, v, a), 1e-12, f"tree CasADi's C {fname} = C")
