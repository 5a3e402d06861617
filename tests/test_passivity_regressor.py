"""The passivity (Slotine–Li) regressor (issue 32, item 1): Y_r(q, q̇, q̇_r, q̈_r) π =
M q̈_r + C(q, q̇) q̇_r + G + τ_f(q̇), with π and the columns of the joint-torque regressor.

- Every shipped fixed-base package: Y_r · standard_parameters() equals its own
  ``passivity_torque`` and the numeric path's M q̈_r + C q̇_r + G + τ_f to 1e-10,
  Y_r1 · base_parameters(π) the same, Y_r1 is Y_r's base columns, and at q̇_r = q̇,
  q̈_r = q̈ Y_r is the joint-torque ``regressor``.
- Random chains and trees (revolute and prismatic joints): the symbolic Y_r against
  the independent column-by-column reference of :mod:`sim.bench.cases` (numeric M,
  Christoffel C, G of the arm with one link's one parameter).
- A generated chain with friction (sgn, tanh) and armature: C, numpy, CasADi (its C and
  its ``casadi.Function``) agree, batched.
- A floating base has none (one clear error from the derivation).
"""

from __future__ import annotations

import functools
import importlib

import numpy as np
import pytest
import sympy as sp
from conftest import SHIPPED
from generation import import_generated
from hypothesis import HealthCheck, given, settings
from random_robots import chains, random_robot, random_tree, trees
from regressor_cases import friction_chain
from tolerances import assert_close

from codegen.emit import generate
from codegen.loaders import load_robot
from codegen.regressor import derive_passivity_regressor, standard_parameters
from sim.bench.cases import passivity_reference, passivity_regressor_reference


def draws(n: int, count: int, seed: int = 3) -> np.ndarray:
    """(4, count, n): q, q̇, q̇_r, q̈_r in [−2, 2]."""
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (4, count, n))


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_package(name):
    pkg = importlib.import_module(f"generated.{name}")
    q, qd, qd_r, qdd_r = draws(pkg.DOF, 4)
    pi = pkg.standard_parameters()
    y = pkg.passivity_regressor(q, qd, qd_r, qdd_r)
    assert y.shape == (4, pkg.DOF, len(pi))
    tau = pkg.passivity_torque(q, qd, qd_r, qdd_r)
    assert_close(y @ pi, tau, 1e-10, f"{name}: Y_r pi = passivity_torque")
    robot = load_robot(name).numeric()
    for k in range(len(q)):
        assert_close(y[k] @ pi, passivity_reference(robot, q[k], qd[k], qd_r[k], qdd_r[k]),
                     1e-10, f"{name}: Y_r pi = M qdd_r + C qd_r + G + tau_f")
    base = pkg.base_passivity_regressor(q, qd, qd_r, qdd_r)
    assert_close(base @ pkg.base_parameters(pi), tau, 1e-10, f"{name}: Y_r1 pi_b")
    columns = [c["name"] for c in _columns(pkg, "base_passivity_regressor")]
    names = [c["name"] for c in _columns(pkg, "passivity_regressor")]
    assert_close(base, y[:, :, [names.index(c) for c in columns]], 1e-14, "Y_r1 ⊂ Y_r")
    assert columns == [c["name"] for c in _columns(pkg, "base_regressor")]
    # q̇_r = q̇, q̈_r = q̈: the joint-torque regressor
    assert_close(pkg.passivity_regressor(q, qd, qd, qdd_r), pkg.regressor(q, qd, qdd_r), 1e-12,
                 f"{name}: Y_r(q, qd, qd, qdd) = Y(q, qd, qdd)")


def _columns(pkg, function: str) -> list[dict]:
    """The manifest's column names of ``function``'s output, as ``{"name": ...}``."""
    entry = next(f for f in pkg.PACKAGE.manifest.functions if f.name == function)
    doc = entry.output.doc
    return [{"name": part.split(": ", 1)[1]} for part in doc.split(": ", 1)[1].split(", ")]


@functools.cache
def _symbolic(robot):
    """(f(q, q̇, q̇_r, q̈_r) → Y_r, π) of ``robot`` at its default parameters."""
    reg = derive_passivity_regressor(robot)
    values = {p.symbol: sp.Float(p.value, 17) for p in robot.parameters}
    pi = np.array([float(sp.sympify(x).xreplace(values)) for x in standard_parameters(robot)])
    f = sp.lambdify([reg.q, reg.qd, reg.qd_r, reg.qdd_r, reg.params], list(reg.Y),
                    cse=lambda e: (list(reg.definitions), e))
    p = [x.value for x in robot.runtime_parameters]
    n = robot.dof
    return (lambda *x: np.array([float(v) for v in f(*x, p)]).reshape(n, -1)), pi


def check_against_reference(robot, seed: int) -> None:
    y_of, pi = _symbolic(robot)
    numeric = robot.numeric()
    for q, qd, qd_r, qdd_r in np.moveaxis(draws(robot.dof, 2, seed), 1, 0):
        y = y_of(q, qd, qd_r, qdd_r)
        assert_close(y, passivity_regressor_reference(robot, numeric, q, qd, qd_r, qdd_r),
                     1e-10, f"{robot.name}: Y_r column by column")
        assert_close(y @ pi, passivity_reference(numeric, q, qd, qd_r, qdd_r), 1e-10,
                     f"{robot.name}: Y_r pi")


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains)
def test_random_chain(chain):
    seed, dof = chain
    check_against_reference(random_robot(seed, dof), seed % 1000)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees)
def test_random_tree(tree):
    seed, dof = tree
    check_against_reference(random_tree(seed, min(dof, 5)), seed % 1000)


def test_friction_and_armature_columns():
    """Viscous, sgn and tanh Coulomb, offset (of the actual q̇) and armature (q̈_r)."""
    check_against_reference(friction_chain(), 11)


@pytest.fixture(scope="module")
def friction_package(tmp_path_factory):
    robot = friction_chain(seed=5)
    root = tmp_path_factory.mktemp("passivity_regressor")
    generate(robot, root)
    return robot, import_generated(root, robot.name)


def test_backends_agree(friction_package):
    robot, package = friction_package
    y_of, pi = _symbolic(robot)
    q, qd, qd_r, qdd_r = draws(robot.dof, 3, seed=9)
    expected = np.array([y_of(*s) for s in zip(q, qd, qd_r, qdd_r, strict=True)])
    assert_close(package.standard_parameters(), pi, 1e-14, "standard_parameters")
    backends = {"c": package.passivity_regressor,
                "numpy": package.PACKAGE.numpy.passivity_regressor,
                "casadi_c": package.PACKAGE.casadi_c.passivity_regressor}
    for backend, f in backends.items():
        assert_close(f(q, qd, qd_r, qdd_r), expected, 1e-12, backend)
    fn = package.PACKAGE.casadi_functions["passivity_regressor"]
    p = [x.value for x in robot.runtime_parameters]
    args = (q[0], qd[0], qd_r[0], qdd_r[0], *([p] if p else []))
    assert_close(np.array(fn(*args)).reshape(robot.dof, -1), expected[0], 1e-12, "casadi")
    tau = package.passivity_torque(q, qd, qd_r, qdd_r)
    assert_close(package.base_passivity_regressor(q, qd, qd_r, qdd_r)
                 @ package.base_parameters(package.standard_parameters()), tau, 1e-10,
                 "Y_r1 pi_b = passivity_torque")


def test_floating_base_has_none():
    pkg = importlib.import_module("generated.solo12")
    assert "passivity_regressor" not in pkg.PACKAGE.manifest.function_names
    with pytest.raises(ValueError, match="fixed base's only"):
        derive_passivity_regressor(load_robot("solo12"))
