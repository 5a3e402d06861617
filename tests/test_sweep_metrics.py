"""A chunk's metrics equal the scalar kernel's trajectory measured by :mod:`sim.metrics`.

The chunk runs its loops through the batched SIMD kernel and measures them vectorised
(:func:`sim.metrics.measure_batch`, the kernel's running maxima); the reference here
is :meth:`sim.simulate.Simulator.run` (the scalar kernel) per run and the one-signal
functions :func:`sim.metrics.l2_norm`, :func:`~sim.metrics.max_error` and
:func:`~sim.metrics.settling_time`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sim.metrics import l2_norm, max_error, measure_batch, settling_time
from sim.reference import DEG
from sim.sweep.chunks import (
    disturbance_of,
    joint_names,
    reference_of,
    run_chunk,
    simulator,
)
from sim.sweep.sampling import gain_points, run_of
from sim.sweep.study import parse_study

FOLDER = "generated/planar2"

# band 0.5°: in 0.6 s some runs settle and some do not; a disturbance and a payload vary
STUDY = {
    "name": "m", "robot": "planar2", "seed": 5, "samples": 3, "duration": 0.6, "dt": 1e-4,
    "band": 0.5, "torque_limit": 400.0,
    "gains": {"c": [55.0, 58.0], "beta": [22.0, 15.0], "k": 10.0, "units": "deg",
              "vary": {"method": "random", "points": 2, "ranges": {"c": [20.0, 80.0]}}},
    "parameters": {"m1": {"spread": 0.2}, "m2": {"spread": 0.1, "distribution": "normal"}},
    "initial": {"offset": {"spread": 1.0}},
    "disturbance": {"amplitude": {"center": 2.0, "spread": 2.0}},
    "payload": {"parameter": "m2", "mass": {"values": [0.0, 0.5]}},
}


def test_chunk_metrics_equal_the_scalar_run_measured_one_signal_at_a_time():
    study = parse_study(STUDY, "m.toml")
    sim = simulator(FOLDER)
    table = run_chunk(study, FOLDER, 0, study.runs).to_pylist()
    joints, points = joint_names(sim), gain_points(study)
    reference = reference_of(study, sim.dof)
    settled = 0
    for row in table:
        run = run_of(study, row["run"], sim.param_names, sim.default_params, sim.dof, points)
        q0 = reference(np.zeros(1))[0][0] - run.offset * DEG
        force = disturbance_of(study, run.disturbance, sim.dof)
        traj = sim.run(run.controller, dataclasses.replace(study.base_gains(), **run.gains),
                       reference, q0, reference(np.zeros(1))[1][0], duration=study.duration,
                       dt=study.dt, disturbance=force, plant_params=run.plant,
                       torque_limit=400.0)
        error = (traj.q_ref - traj.q) / DEG
        l2, peak = l2_norm(traj.t, error), max_error(error)
        tau = np.max(np.abs(traj.tau), axis=0)
        for j, joint in enumerate(joints):
            assert math.isclose(row[f"l2_{joint}"], l2[j], rel_tol=1e-9)
            assert math.isclose(row[f"e_max_{joint}"], peak[j], rel_tol=1e-9)
            assert math.isclose(row[f"tau_max_{joint}"], tau[j], rel_tol=1e-9)
            expected = settling_time(traj.t, error[:, j], study.band)
            if expected is None:
                assert math.isnan(row[f"settling_{joint}"])
            else:
                assert math.isclose(row[f"settling_{joint}"], expected, rel_tol=1e-9)
        settled += row["settled"]
    assert 0 < settled < len(table)   # both branches of the settling time are exercised


def test_measure_batch_equals_the_one_signal_functions_on_edge_cases():
    t = np.linspace(0.0, 1.0, 11)
    rng = np.random.default_rng(0)
    signals = [
        np.full(11, 0.01),                                  # never outside: t[0]
        np.linspace(1.0, 0.0, 11),                          # leaves the band between samples
        np.linspace(0.0, 1.0, 11),                          # outside at the end: None
        np.r_[np.nan, np.full(10, 0.05)],                   # NaN counts as outside
        np.r_[0.5, -0.5, 0.05, 0.3, np.full(7, -0.01)],     # signed, re-enters the band
        rng.standard_normal(11) * 0.2,
    ]
    error = np.stack(signals, axis=1)[None]                 # (1, 11, 6)
    l2, settling = measure_batch(t, np.repeat(error, 2, axis=0), 0.1)
    for j, e in enumerate(signals):
        expected = settling_time(t, e, 0.1)
        assert np.isnan(settling[1, j]) if expected is None else settling[1, j] == expected
        if np.all(np.isfinite(e)):
            assert math.isclose(l2[0, j], l2_norm(t, e)[0], rel_tol=1e-12)
