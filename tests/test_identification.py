"""Identification on a small arm: the generated regressor against independent references,
base parameters, exact recovery, the consistent SDP, the identified description."""

from __future__ import annotations

import numpy as np
import pytest
from identification_support import measure, small_robot, torques, true_robot

from sim import numeric
from sim.identification import commands, estimation, pipeline, report
from sim.identification.base import base_parameters
from sim.identification.consistent import consistent_estimate
from sim.identification.data import Samples
from sim.identification.description import description_text, write_description


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("arm3")
    robot = small_robot(folder)
    model = commands.model_of(robot)
    return robot, model, base_parameters(model), folder


def states(count, n, seed=0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-1.5, 1.5, (count, n)), rng.standard_normal((count, n)),
            rng.standard_normal((count, n)))


def test_regressor_times_nominal_is_the_inverse_dynamics(arm):
    robot, model, _, _ = arm
    q, qd, qdd = states(8, robot.dof)
    expected = np.array([numeric.inverse_dynamics(model.numeric, *x)
                         for x in zip(q, qd, qdd, strict=True)])
    assert np.allclose(model.Y(q, qd, qdd) @ model.standard(), expected, rtol=1e-10,
                       atol=1e-10 * np.abs(expected).max())
    generated = commands.generated_package(robot).function("standard_parameters")()
    assert np.allclose(model.standard(), generated, rtol=1e-12, atol=1e-15)


def test_base_parameters_match_an_independent_rank(arm):
    """b = rank of Pinocchio's regressor with the friction and armature columns."""
    import pinocchio as pin

    from sim.pinocchio_model import pinocchio_model

    robot, model, base, _ = arm
    pm = pinocchio_model(robot)
    data = pm.createData()
    q, qd, qdd = states(60, robot.dof, seed=3)
    rows = [pin.computeJointTorqueRegressor(pm, data, *x) for x in zip(q, qd, qdd, strict=True)]
    eps = model.numeric.friction[:, 2]
    switch = np.where(eps > 0, np.tanh(qd / np.where(eps > 0, eps, 1)), np.sign(qd))
    diagonal = [np.stack([np.diag(x) for x in values]) for values in (qd, switch, qdd)]
    offset = np.broadcast_to(np.eye(3), (len(q), 3, 3))
    armature = diagonal[2][:, :, :2]          # yaw and shoulder have an armature
    stacked = np.concatenate([np.stack(rows), diagonal[0], diagonal[1], offset, armature],
                             axis=2)
    assert base.size == np.linalg.matrix_rank(stacked.reshape(-1, stacked.shape[-1]))
    # and the regrouping reproduces τ: Y_b π_b = Y π
    pi = model.standard()
    Y = model.Y(q, qd, qdd)
    assert np.allclose(base.regressor(Y) @ base.of(pi), Y @ pi, rtol=1e-10, atol=1e-9)


def test_exact_data_recover_the_base_parameters_and_a_consistent_set(arm):
    robot, model, base, folder = arm
    truth, pi_true = true_robot(model, robot, folder, seed=4)
    q, qd, qdd = states(200, robot.dof, seed=5)
    tau = torques(truth, q, qd, qdd)
    result = pipeline.identify(model, Samples(np.arange(200.0), q, qd, qdd, tau))
    assert np.allclose(result.wls.values, base.of(pi_true), rtol=1e-7, atol=1e-9)
    cons = result.consistent.values
    assert model.consistency_margin(cons).min() >= 0
    assert np.allclose(base.of(cons), base.of(pi_true), rtol=1e-4, atol=1e-5)


def test_consistent_estimate_is_consistent_where_least_squares_is_not(arm):
    """Short, noisy data: the LS estimate completed at the nominal values leaves some
    pseudo-inertia indefinite; the SDP's never does."""
    robot, model, base, folder = arm
    truth, _ = true_robot(model, robot, folder, seed=6)
    violated = 0
    for seed in range(4):
        q, qd, qdd = states(15, robot.dof, seed=10 + seed)
        samples, _, _ = measure(truth, np.arange(15.0), q, qd, qdd, noise=0.05, seed=seed)
        samples = Samples(samples.t, q, qd, qdd, samples.tau)
        result = pipeline.identify(model, samples)
        ls = report.standard_from_base(base, result.ols.values, result.nominal)
        violated += bool(report.violations(model, ls))
        assert not report.violations(model, result.consistent.values)
        assert model.consistency_margin(result.consistent.values).min() >= 0
    assert violated >= 1


def test_identified_description_round_trips(arm, tmp_path):
    """The nominal π written as a description loads back to the same dynamics."""
    robot, model, _, _ = arm
    loaded = write_description(tmp_path / "arm3_copy.toml",
                               description_text(model, robot, model.standard(), "arm3_copy"))
    q, qd, qdd = states(5, robot.dof, seed=8)
    a, b = robot.numeric(), loaded.numeric()
    for x in zip(q, qd, qdd, strict=True):
        assert np.allclose(numeric.inverse_dynamics(b, *x), numeric.inverse_dynamics(a, *x),
                           rtol=1e-12, atol=1e-12)
    assert [j.acceleration_limit for j in loaded.joints] == [8.0, 8.0, 10.0]


def test_consistent_estimate_without_data_weight_is_the_nominal(arm):
    _, model, base, _ = arm
    data = estimation.Compressed(np.zeros((3, base.size + 1, base.size + 1)),
                                 base.size, 20)
    est = consistent_estimate(model, base, data, np.ones(3))
    assert np.allclose(est.values, model.standard(), rtol=1e-4, atol=1e-6)


def test_compressed_least_squares_equal_the_direct_solution(arm):
    """Chunked per-joint Gram matrices: the same OLS as numpy's lstsq on the stacked W_b."""
    _, model, base, _ = arm
    q, qd, qdd = states(300, 3, seed=2)
    Y = model.Y(q, qd, qdd)
    tau = Y @ model.standard() + 0.01 * np.random.default_rng(0).standard_normal((300, 3))
    chunks = [(Y[k:k + 64][..., base.independent], tau[k:k + 64])
              for k in range(0, 300, 64)]
    data = estimation.compress(chunks, base.size, base.live)
    Wb = base.regressor(Y).reshape(-1, base.size)
    direct = np.linalg.lstsq(Wb, tau.reshape(-1), rcond=None)[0]
    ols = estimation.ols(data)
    assert np.allclose(ols.values, direct, rtol=1e-9, atol=1e-12)
    residual = tau - base.regressor(Y) @ direct
    assert np.allclose(ols.joint_sigma, np.sqrt(np.mean(residual**2, axis=0)), rtol=1e-9)
    assert np.isclose(ols.condition, np.linalg.cond(Wb), rtol=1e-8)
    # OLS σ: the sandwich (WᵀW)⁻¹ (Σ_j σ_j² W_jᵀW_j) (WᵀW)⁻¹ of one noise level per joint
    Wj = base.regressor(Y)
    inverse = np.linalg.inv(Wb.T @ Wb)
    level = np.sum(residual**2, axis=0) / (300 - base.size / 3)
    meat = sum(level[j] * Wj[:, j].T @ Wj[:, j] for j in range(3))
    assert np.allclose(ols.sigma, np.sqrt(np.diag(inverse @ meat @ inverse)), rtol=1e-8)
    # the skipped columns are zero: joint j's row has no term of the links before j
    assert all(np.all(Wj[:, j, ~base.live[j]] == 0) for j in range(3))
    assert not base.live.all()
