"""End to end on the Panda: a "true" panda (the shipped panda_friction perturbed by up to
±30 %, physically consistent, with viscous and Coulomb friction and offsets) along an
optimized excitation; torques with noise of 1.5 % of each joint's range (Pinocchio's RNEA,
independent of the generated regressor), encoders quantized to 16 bits per turn, q̇ and q̈
estimated by filtering. `identify` must recover the base parameters within 3σ, predict a
held-out trajectory within 1.5× the noise, give a consistent estimate, and write a
description whose regenerated inverse_dynamics predicts as well."""

from __future__ import annotations

import numpy as np
import pytest
from generation import import_generated
from identification_support import measure, true_robot

from codegen.emit import generate
from codegen.loaders import load_robot
from sim.identification import commands, excitation
from sim.identification.base import base_parameters
from sim.identification.data import read_samples, write_samples

RATE = 200.0          # Hz
PERIOD = 8.0          # s, two periods recorded
NOISE = 0.015         # of each joint's torque range


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("panda_id")
    robot = load_robot("panda_friction")
    model = commands.model_of(robot)
    base = base_parameters(model)
    limits = excitation.limits_of(robot, "panda_friction")
    train = commands.excite(robot, folder / "excitation.csv", harmonics=4, period=PERIOD,
                            rate=RATE, periods=2, starts=1, iterations=20, model=model)
    held, _ = excitation.optimize(model, base, limits, 4, PERIOD, starts=1, iterations=3,
                                  seed=7)
    truth, pi_true = true_robot(model, robot, folder, spread=0.3, seed=3)
    path = read_samples(train.path, robot.dof, need_tau=False)
    samples, sigma, _ = measure(truth, path.t, path.q, path.qd, path.qdd, noise=NOISE,
                                seed=1, source=str(folder / "train.csv"))
    write_samples(folder / "train.csv", samples)
    outputs = commands.identify(robot, folder / "train.csv", folder, model=model)
    t = np.arange(0.0, PERIOD, 1.0 / RATE)
    q, qd, qdd = held.evaluate(t)
    held_out, held_sigma, _ = measure(truth, t, q, qd, qdd, noise=NOISE, seed=2)
    return dict(robot=robot, model=model, base=base, pi_true=pi_true, outputs=outputs,
                sigma=sigma, held=(q, qd, qdd, held_out.tau), held_sigma=held_sigma,
                folder=folder, condition=train.condition)


def test_base_parameters_within_three_sigma(run):
    """OLS and WLS, each with σ for one noise level per joint (the OLS σ is the sandwich
    of sim/identification/estimation.py: the joints' noise levels differ)."""
    result, base = run["outputs"].result, run["base"]
    truth = base.of(run["pi_true"])
    for est in (result.ols, result.wls):
        z = (est.values - truth) / est.sigma
        assert np.abs(z).max() <= 3.0, (est.method, np.abs(z).max())


def test_held_out_torques_within_one_and_a_half_noise(run):
    model, result = run["model"], run["outputs"].result
    q, qd, qdd, tau = run["held"]
    prediction = model.Y(q, qd, qdd) @ result.consistent.values
    rms = np.sqrt(np.mean((prediction - tau) ** 2, axis=0))
    assert np.all(rms <= 1.5 * run["held_sigma"]), rms / run["held_sigma"]


def test_consistent_estimate_has_every_pseudo_inertia_psd(run):
    model, result = run["model"], run["outputs"].result
    assert model.consistency_margin(result.consistent.values).min() >= 0
    friction = model.joint_terms(result.consistent.values)
    assert np.all(friction[:, [0, 1]] >= -1e-9)


def test_identified_description_regenerates_and_predicts_as_well(run):
    outputs, model = run["outputs"], run["model"]
    identified = load_robot(str(outputs.description))
    report = generate(identified, run["folder"] / "pkg", backends=())
    package = import_generated(report.folder.parent, identified.name)
    q, qd, qdd, tau = run["held"]
    regenerated = package.inverse_dynamics(q, qd, qdd)
    estimate = model.Y(q, qd, qdd) @ outputs.result.consistent.values
    assert np.allclose(regenerated, estimate, rtol=1e-8, atol=1e-8 * np.abs(tau).max())
    rms = np.sqrt(np.mean((regenerated - tau) ** 2, axis=0))
    assert np.all(rms <= 1.5 * run["held_sigma"])
    assert outputs.report.read_text().count("\n") > 60 and outputs.figure.stat().st_size > 0
