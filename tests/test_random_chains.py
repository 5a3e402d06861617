"""Random serial chains (1-7 joints, prismatic included): both derivations are right."""

from __future__ import annotations

import numpy as np
from conftest import evaluate
from hypothesis import HealthCheck, given, settings
from physics_checks import check_physics
from random_robots import chains, random_robot
from test_kane import check_against_numeric
from test_pinocchio import check_against_pinocchio

from codegen import recursive
from codegen.kane import derive


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains)
def test_random_chain(chain):
    seed, dof = chain
    robot = random_robot(seed, dof)
    model = derive(robot)
    f = model.lambdify(["M", "C", "G", "h", "tau"], ["q", "qd", "qdd", "p"])
    rng = np.random.default_rng(seed)
    check_against_numeric(model, f, model.robot, rng, states=2)
    check_against_pinocchio(model, f, None, rng, states=2)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, dof))
    p = np.zeros(0)
    check_physics(lambda q, qd, qdd: evaluate(model, f, q, qd, qdd, p),
                  model.robot.numeric(), q, qd, qdd)
    fast = recursive.derive(robot)
    g = fast.lambdify(["M", "C", "G", "h", "tau"], ["q", "qd", "qdd", "p"])
    check_against_numeric(fast, g, fast.robot, rng, states=2)
    check_physics(lambda q, qd, qdd: evaluate(fast, g, q, qd, qdd, p),
                  fast.robot.numeric(), q, qd, qdd)


def test_seven_joint_chain_with_prismatic_joints():
    """The hardest case hypothesis may not draw: 7 joints, about a third prismatic."""
    test_random_chain.hypothesis.inner_test((12345, 7))
