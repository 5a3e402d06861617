"""The joint-torque regressor (issue 15, item 1): τ = Y(q, q̇, q̈) π with π of the
description, against the numeric path's inverse dynamics (friction and armature
included) on every shipped robot and random chains, against Pinocchio's
``computeJointTorqueRegressor`` after the documented map, and every generated backend."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import SHIPPED
from generation import import_generated
from hypothesis import HealthCheck, given, settings
from random_robots import chains, random_robot
from regressor_cases import analysed, friction_chain, shipped
from tolerances import assert_close

from codegen.emit import generate
from codegen.regressor import (
    LINK_PARAMETERS,
    parameter_names,
    standard_parameters,
)
from sim import numeric
from sim.bench.cases import pinocchio_map
from sim.pinocchio_model import pinocchio_model

STATES = 3


def regressor_of(robot):
    """(Y(q, q̇, q̈) evaluator, π at the default parameter values) of ``robot``."""
    _, y_of, pi = analysed(robot)
    return y_of, pi


def states(rng, n, count=STATES):
    return [rng.uniform(-2, 2, size=(3, n)) for _ in range(count)]


def check_inverse_dynamics(robot, rng):
    y_of, pi = regressor_of(robot)
    nr = robot.numeric()
    for q, qd, qdd in states(rng, robot.dof):
        y = y_of(q, qd, qdd)
        assert y.shape == (robot.dof, len(parameter_names(robot)))
        assert_close(y @ pi, numeric.inverse_dynamics(nr, q, qd, qdd), 1e-10, robot.name)


@pytest.mark.parametrize("name", SHIPPED)
def test_regressor_times_parameters_is_inverse_dynamics(name, rng):
    check_inverse_dynamics(shipped(name), rng)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains)
def test_random_chain_regressor(chain):
    seed, dof = chain
    check_inverse_dynamics(random_robot(seed, dof), np.random.default_rng(seed))


def check_pinocchio(robot, rng):
    y_of, pi = regressor_of(robot)
    model = pinocchio_model(robot)
    data = model.createData()
    t = pinocchio_map(robot)
    rigid = 10 * robot.dof
    for q, qd, qdd in states(rng, robot.dof):
        y_pin = pin.computeJointTorqueRegressor(model, data, q, qd, qdd).copy()
        assert_close(y_of(q, qd, qdd)[:, :rigid], y_pin @ t, 1e-9, robot.name)
    # and the map carries π to Pinocchio's own parameters of its model
    pin_pi = np.concatenate([model.inertias[i + 1].toDynamicParameters()
                             for i in range(robot.dof)])
    assert_close(t @ pi[:rigid], pin_pi, 1e-12, "π_pin = T π")


@pytest.mark.parametrize("name", SHIPPED)
def test_regressor_matches_pinocchio(name, rng):
    check_pinocchio(shipped(name), rng)


@pytest.mark.parametrize("seed", [3, 11, 12345])
def test_random_chain_matches_pinocchio(seed):
    check_pinocchio(random_robot(seed, 6), np.random.default_rng(seed))


def test_parameter_names_and_layout():
    robot = shipped("puma560_friction")
    names = parameter_names(robot)
    n = robot.dof
    assert names[:10] == tuple(f"{robot.joints[0].link.name}.{p}" for p in LINK_PARAMETERS)
    terms = [x.split(".")[-1] for x in names[10 * n:]]
    assert terms.count("Ia") == n and terms.count("Fc") == n   # every PUMA joint has both
    assert len(names) == len(standard_parameters(robot))
    # the rigid panda: the ten per link only
    assert len(parameter_names(shipped("panda"))) == 70


@pytest.fixture(scope="module")
def packages(tmp_path_factory):
    root = tmp_path_factory.mktemp("regressor")
    out = {}
    for robot in (friction_chain(), random_robot(7, 3)):
        generate(robot, root)
        out[robot.name] = (robot, import_generated(root, robot.name))
    return out


@pytest.mark.parametrize("name", ["friction7", "random7"])
def test_generated_backends(packages, name, rng):
    """C, numpy and CasADi (function and its C) agree with the symbolic program, batched;
    the package's own Y · standard_parameters() and base_regressor · base_parameters(π)
    are its inverse_dynamics (a chain with sgn and tanh friction and armature; one
    without runtime parameters, whose standard_parameters takes no input)."""
    robot, package = packages[name]
    y_of, pi = regressor_of(robot)
    n = robot.dof
    q, qd, qdd = (rng.uniform(-2, 2, size=(4, n)) for _ in range(3))
    expected = np.array([y_of(*s) for s in zip(q, qd, qdd, strict=True)])
    nominal = package.standard_parameters()
    assert_close(nominal, pi, 1e-14, "standard_parameters")
    backends = {"c": package.regressor, "numpy": package.PACKAGE.numpy.regressor,
                "casadi_c": package.PACKAGE.casadi_c.regressor}
    for backend, f in backends.items():
        assert_close(f(q, qd, qdd), expected, 1e-12, backend)
    fn = package.PACKAGE.casadi_functions["regressor"]
    p = [x.value for x in robot.runtime_parameters]
    args = (q[0], qd[0], qdd[0], *([p] if p else []))
    assert_close(np.array(fn(*args)).reshape(n, -1), expected[0], 1e-12, "casadi")
    tau = package.inverse_dynamics(q, qd, qdd)
    assert_close(np.einsum("bij,j->bi", package.regressor(q, qd, qdd), nominal), tau, 1e-10,
                 "Y pi = inverse_dynamics")
    pi_b = package.base_parameters(nominal)
    assert_close(np.einsum("bij,j->bi", package.base_regressor(q, qd, qdd), pi_b), tau, 1e-10,
                 "Y1 pi_b = inverse_dynamics")


def test_friction_chain_regressor(rng):
    """sgn and tanh Coulomb columns, viscous, offset and armature on a random chain."""
    check_inverse_dynamics(friction_chain(), rng)
