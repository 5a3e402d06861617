"""The solo12 squat by multiple shooting (:mod:`sim.squat_ocp`, :mod:`sim.contact_step`,
examples/solo12_squat.py) on a short horizon: N = 8 intervals over T = 1 s.

- The step's Jacobian of each generated-derivative build equals CasADi's AD of the SX of
  ``contact_dynamics`` to 1e-8 at a random state, and central differences to 1e-6; so
  does the whole NLP's constraint Jacobian at a random point (the compiled build's
  assembled from its blocks).
- The example's solve with the compiled build converges; its dynamics defect, recomputed
  here with Pinocchio (``constraintDynamics``, ``integrate``, ``difference`` on the
  shipped URDF), is below 1e-8; the base follows its reference within 1 mm at the knots;
  the torques stay within their bound.
- The contact forces: positive normal components inside the friction cone (μ = 0.6, the
  constraint's), Newton's law Σ f = m (c̈ − g) at every
  knot with c̈ Pinocchio's (``centerOfMass`` with q̈) to 1e-8 relative, and the mean
  total normal force over the squat within 2 % of m g.
- Bad input gives one-line errors.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_contacts import shipped_reference

from sim.contact_set import ContactSet
from sim.contact_step import step_jacobians
from sim.squat_ocp import SquatProblem, build_squat_nlp, solve_squat
from sim.standing import standing_configuration

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "solo12_squat.py"
INTERVALS = 8
G = 9.81


def _example():
    spec = importlib.util.spec_from_file_location("solo12_squat", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def solo():
    import generated.solo12 as package

    return package


@pytest.fixture(scope="module")
def example():
    return _example()


@pytest.fixture(scope="module")
def reference():
    return shipped_reference("solo12")[1]


@pytest.fixture(scope="module")
def solution(example):
    return example.run(intervals=INTERVALS, builds=("generated-c",))[0]


def test_step_jacobians_agree_with_casadi_ad_and_differences(solo, example):
    rng = np.random.default_rng(7)
    contacts = ContactSet.of(solo)
    q_nominal = standing_configuration(solo, contacts, np.asarray(example.SRDF_STANDING))
    x, u = rng.normal(0, 0.1, 36), rng.normal(0, 0.5, 12)
    jacobians = step_jacobians(solo, contacts.frames, q_nominal, 1.0 / INTERVALS, x, u)
    ad = jacobians["casadi-ad"]
    assert ad.shape == (48, 48) and np.abs(ad[36:]).max() > 1.0    # x⁺ and world forces
    for build in ("generated-c", "generated-casadi"):
        assert np.abs(jacobians[build] - ad).max() < 1e-8, build
    assert np.abs(jacobians["central-differences"] - ad).max() < 1e-6


def test_constraint_jacobians_agree_with_casadi_ad(solo, example):
    problem = SquatProblem(example.SRDF_STANDING, intervals=INTERVALS)
    rng = np.random.default_rng(11)
    w = np.concatenate([rng.normal(0, 0.1, 36 * INTERVALS), rng.normal(0, 0.5, 12 * INTERVALS)])
    ad = build_squat_nlp(solo, problem, "casadi-ad").constraint_jacobian()(w).full()
    assert ad.shape == (52 * INTERVALS, 48 * INTERVALS)     # defects, then 16 pyramid rows
    assert np.count_nonzero(ad) > 8 * 36 * 36          # the steps' blocks, not only −1
    for build in ("generated-c", "generated-casadi"):
        nlp = build_squat_nlp(solo, problem, build)
        assert np.abs(nlp.constraint_jacobian()(w).full() - ad).max() < 1e-8, build


def test_short_squat_converges_on_the_dynamics(solution, reference):
    """IPOPT ends at its tolerance or, as the example accepts, where L-BFGS stalls at its
    acceptable level (1e-6; which of the two depends on the last bits of the compiled C),
    with the dynamics met to 1e-8 and Newton's law on the base as Pinocchio computes it."""
    assert solution.acceptable, solution.status
    assert solution.defect < 1e-8
    model, data = reference.model, reference.data
    dt = solution.t[1] - solution.t[0]
    worst = 0.0
    for k in range(INTERVALS):
        tau = np.concatenate([np.zeros(6), solution.u[k]])
        qdd = pin.constraintDynamics(model, data, solution.q[k], solution.v[k], tau,
                                     reference.models, reference.datas)
        v_next = solution.v[k] + dt * qdd
        q_next = pin.integrate(model, solution.q[k], dt * v_next)
        worst = max(worst, np.abs(solution.v[k + 1] - v_next).max(),
                    np.abs(pin.difference(model, q_next, solution.q[k + 1])).max())
    assert worst < 1e-8
    assert solution.height_error < 1e-3
    assert abs(solution.z_ref.min() - (solution.z_ref[0] - 0.1)) < 1e-12   # 10 cm at T/2
    assert np.abs(solution.u).max() <= 2.7 + 1e-6


def test_contact_forces_hold_the_robot(solution, reference, solo):
    assert np.all(solution.normal_forces > 0)
    assert solution.friction_ratio.max() <= 0.6 + 1e-6      # the pyramids, inside the cone
    model, data = reference.model, reference.data
    mass = pin.computeTotalMass(model)
    contacts = ContactSet.of(solo)
    world = contacts.world_forces(solution.q[:-1], solution.lam).sum(axis=-2)   # (N, 3)
    for k in range(INTERVALS):
        tau = np.concatenate([np.zeros(6), solution.u[k]])
        qdd = pin.constraintDynamics(model, data, solution.q[k], solution.v[k], tau,
                                     reference.models, reference.datas)
        pin.centerOfMass(model, data, solution.q[k], solution.v[k], qdd)
        newton = mass * (data.acom[0] + [0.0, 0.0, G])
        assert np.abs(world[k] - newton).max() < 1e-8 * mass * G, k
    assert abs(world[:, 2].mean() - mass * G) < 0.02 * mass * G


def test_example_plots(solution, example, tmp_path):
    path = tmp_path / "squat.png"
    example.plot(solution, path)
    assert path.stat().st_size > 10_000


def test_bad_input_is_one_line(solo):
    with pytest.raises(ValueError, match="unknown build 'fast'; known: generated-c"):
        solve_squat(solo, SquatProblem((0.0,) * 12, intervals=4), "fast")
    with pytest.raises(ValueError, match="joint_angles must have 12 entries"):
        solve_squat(solo, SquatProblem((0.0,) * 11, intervals=4))
    with pytest.raises(ValueError, match="friction must be positive or None"):
        SquatProblem((0.0,) * 12, friction=0.0)
    with pytest.raises(ValueError, match="intervals must be an integer ≥ 2"):
        SquatProblem((0.0,) * 12, intervals=1)
    with pytest.raises(ValueError, match="horizon must be positive"):
        SquatProblem((0.0,) * 12, horizon=-1.0)
