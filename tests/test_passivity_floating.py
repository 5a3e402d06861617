"""``passivity_torque`` on a floating base: τ = M q̈_r + C(q, v) v_r + G (+ the joints'
friction) by one recursive pass from the free flyer, C the Christoffel matrix, against
Pinocchio (``crba``, ``computeCoriolisMatrix``, ``computeGeneralizedGravity``) to 1e-9 on
random floating trees and on the generated floating packages (solo12, talos_reduced; C and
numpy); at v_r = v, q̈_r = a it is inverse dynamics (``rnea``)."""

from __future__ import annotations

import importlib

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from conftest import FLOATING_SHIPPED
from random_robots import random_tree
from test_floating_dynamics import floating, random_state
from tolerances import assert_close

from codegen.loaders import load_robot, shipped_path
from codegen.passivity import passivity_terms
from codegen.symbols import vector
from sim.pinocchio_model import pinocchio_model


def pinocchio_passivity(model, q, v, v_r, a_r) -> np.ndarray:
    """M a_r + C(q, v) v_r + G from Pinocchio."""
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    coriolis = pin.computeCoriolisMatrix(model, data, q, v)
    gravity = pin.computeGeneralizedGravity(model, data, q)
    return mass @ a_r + coriolis @ v_r + gravity


def lambdified(robot):
    q, qd = vector("q", robot.nq), vector("qd", robot.nv)
    qd_r, qdd_r = vector("qd_r", robot.nv), vector("qdd_r", robot.nv)
    definitions, tau = passivity_terms(robot, q, qd, qd_r, qdd_r)
    assert len(tau) == robot.nv
    params = [p.symbol for p in robot.runtime_parameters]
    values = [p.value for p in robot.runtime_parameters]
    f = sp.lambdify([q, qd, qd_r, qdd_r, params], tau, modules="numpy",
                    cse=lambda e: (definitions, e))
    return lambda *args: np.asarray(f(*args, values), dtype=float).ravel()


@pytest.mark.parametrize("seed", [3, 11])
def test_random_floating_trees_match_pinocchio(seed):
    robot = floating(random_tree(seed, 3), seed)
    f, reference = lambdified(robot), pinocchio_model(robot)
    rng = np.random.default_rng(seed)
    for _ in range(2):
        q, v, a = random_state(robot, rng)
        v_r, a_r = rng.uniform(-2, 2, (2, robot.nv))
        assert_close(f(q, v, v_r, a_r), pinocchio_passivity(reference, q, v, v_r, a_r), 1e-9,
                     f"floating tree {seed}")
        data = reference.createData()
        assert_close(f(q, v, v, a), pin.rnea(reference, data, q, v, a), 1e-9,
                     "v_r = v, a_r = a: inverse dynamics")


@pytest.mark.parametrize("backend", ["c", "numpy"])
@pytest.mark.parametrize("name", FLOATING_SHIPPED)
def test_generated_floating_packages_match_pinocchio(name, backend):
    pkg = importlib.import_module(f"generated.{name}")
    module = pkg if backend == "c" else pkg.PACKAGE.numpy
    robot = load_robot(name)
    reference = pin.buildModelFromUrdf(str(shipped_path(name)), pin.JointModelFreeFlyer())
    rng = np.random.default_rng(29)
    states = [random_state(robot, rng) for _ in range(3)]
    q, v, a = (np.array(x) for x in zip(*states, strict=True))
    v_r, a_r = rng.uniform(-2, 2, (2, *v.shape))
    batch = np.asarray(module.passivity_torque(q, v, v_r, a_r))
    for k in range(len(q)):
        expected = pinocchio_passivity(reference, q[k], v[k], v_r[k], a_r[k])
        assert_close(batch[k], expected, 1e-9, f"{name} {backend}")
        data = reference.createData()
        assert_close(np.asarray(module.passivity_torque(q[k], v[k], v[k], a[k])),
                     pin.rnea(reference, data, q[k], v[k], a[k]), 1e-9,
                     f"{name} {backend} inverse dynamics")
