"""Pinocchio, built independently from the same description, agrees to 1e-9."""

from __future__ import annotations

import numpy as np
from conftest import evaluate, evaluator_of, model_of
from pinocchio_reference import dynamics, pinocchio_model
from tolerances import assert_close


def check_against_pinocchio(model, f, overrides, rng, states=5) -> None:
    robot = model.robot
    pin_model = pinocchio_model(robot, overrides)
    values = robot.values(overrides)
    p = np.array([values[p.name] for p in robot.runtime_parameters])
    for _ in range(states):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        ours = evaluate(model, f, q, qd, qdd, p)
        ref = dynamics(pin_model, q, qd, qdd)
        for name in ("M", "C", "G", "h", "tau"):
            assert_close(ours[name], ref[name], 1e-9, f"{robot.name} {name}")


def test_shipped_robots_agree_with_pinocchio(shipped, rng):
    model = model_of(shipped)
    check_against_pinocchio(model, evaluator_of(shipped), None, rng)


def test_planar2_with_other_runtime_parameters_agrees_with_pinocchio(rng):
    model = model_of("planar2")
    overrides = {p.name: p.value * rng.uniform(0.5, 2.0) for p in model.robot.runtime_parameters}
    check_against_pinocchio(model, evaluator_of("planar2"), overrides, rng)
