"""One chunk of a study: runs ``[start, stop)`` simulated and measured, as an Arrow table.

This is the unit of work of every engine (a process of the local pool, a Ray task): it
takes only the study, the generated package's folder and the run range, and returns the
same bytes wherever it runs (the runs' draws come from the run index,
:mod:`sim.sweep.sampling`; the kernel is the same compiled C).

Per run and joint j the table holds, with errors e = q_d − q in degrees:

- ``l2_j`` = sqrt(1/T ∫ e² dt) [°], ``e_max_j`` = max |e| [°] (:mod:`sim.metrics`);
- ``settling_j`` [s]: the time after which |e| stays within ``band``; NaN if not settled
  at the end of the run;
- ``tau_max_j`` = max |τ| [N m] over the run (the commanded torque after the limit);
- ``diverged``: the state became non-finite (:class:`sim.simulate.SimulationDiverged`);
  its metrics are NaN. ``settled``: not diverged and every joint settled; ``settling``:
  the largest joint settling time; ``tau_peak``: the largest ``tau_max_j``.

Beside them: ``run``, ``controller``, ``gain_point``, ``sample``, the varied gains
``gain_<name>`` (``gain_<name>_<joint>`` for per-joint ranges), the plant's drawn
parameters ``param_<name>`` (absolute) and ``delta_<name>`` (relative), ``offset_j`` [°],
``disturbance`` [N m] and ``payload`` [kg].

A ranking study (:attr:`sim.sweep.study.Study.ranking`: one with a baseline or the adaptive
law) adds ``l2_late_j`` [°], the L2 over the last half of the run (t ≥ T/2), and with the
adaptive law and a payload the payload terms' final estimates ``pi_hat_<term>`` and true
values ``pi_true_<term>`` (:func:`ranking_columns`). The adaptive law's e_max and max |τ|
are taken over the samples (the kernel's are its running maxima, also at the samples).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa

from codegen.gains import PROGRAMS
from sim.metrics import measure_batch
from sim.reference import DEG, paper_reference
from sim.simulate import Simulator, simulator_of
from sim.sweep import adaptive_runs
from sim.sweep.sampling import Run, gain_points, run_of
from sim.sweep.study import Study
from sim.sweep.study_laws import ADAPTIVE, ADAPTIVE_FNTSM, law_gains


def simulator(folder: str | Path) -> Simulator:
    """The process's :class:`Simulator` of a generated folder (compiled once)."""
    return simulator_of(Path(folder))


def joint_names(sim: Simulator) -> list[str]:
    return list(sim.manifest.joints) or [f"joint{i + 1}" for i in range(sim.dof)]


def reference_of(study: Study, dof: int):
    """``reference(t) -> (q_d, q̇_d, q̈_d)`` [rad] of the study."""
    ref = study.reference
    if ref.kind == "paper":
        return paper_reference
    home = np.broadcast_to(np.asarray(ref.home or (0.0,)), (dof,))
    amp = np.broadcast_to(np.asarray(ref.amplitude or (0.0,)), (dof,))
    w = 2 * math.pi * (np.asarray(ref.frequency) if isinstance(ref.frequency, tuple)
                       else ref.frequency)
    phase = np.arange(dof) * (math.pi / 2)

    def reference(t: np.ndarray):
        arg = w * np.asarray(t, dtype=float)[:, None] + phase
        s, c = np.sin(arg), np.cos(arg)
        return home + amp * s, amp * w * c, -amp * w * w * s

    return reference


def disturbance_of(study: Study, amplitude: float, dof: int):
    """F_j(t) = A sin(2π f t + j π/2) [N m], or None for A = 0."""
    if amplitude == 0.0:
        return None
    w, phase = 2 * math.pi * study.disturbance_frequency, np.arange(dof) * (math.pi / 2)

    def force(t: np.ndarray) -> np.ndarray:
        return amplitude * np.sin(w * np.asarray(t, dtype=float)[:, None] + phase)

    return force


#: Recorded trajectories per :meth:`~sim.simulate.Simulator.run_batch` call [bytes]: q,
#: q̇ and τ of every loop (a 2-joint loop of 1 s at 1e-4 records 0.5 MB, a 7-joint loop
#: of 1.5 s 2.5 MB). Large batches amortise the call and keep the W lanes full.
BATCH_BYTES = 32 * 2**20


def batch_size(sim: Simulator, steps: int) -> int:
    """Loops per kernel call: a multiple of the SIMD width within :data:`BATCH_BYTES`."""
    width = max(1, sim.simd_width)
    per_loop = 3 * 8 * (steps + 1) * sim.dof
    return width * max(1, BATCH_BYTES // (per_loop * width))


def _late_l2(t: np.ndarray, error_deg: np.ndarray, band: float) -> np.ndarray:
    """L2 over the last half, t ≥ t[N // 2] (K, n) [°]."""
    half = (len(t) - 1) // 2
    return measure_batch(t[half:], error_deg[:, half:], band)[0]


def simulate_runs(study: Study, sim: Simulator, runs: Sequence[Run]) -> list[tuple]:
    """Per run ``(l2, e_max, settling, tau_max, diverged, l2_late, pi_hat)``: arrays over
    the joints, ``l2_late`` the L2 over the last half (t ≥ T/2), ``pi_hat`` the adaptive
    law's final estimate of the payload terms (:mod:`sim.sweep.adaptive_runs`) or None.

    The one place that calls the kernel: the runs of each controller go through
    :meth:`~sim.simulate.Simulator.run_batch` (the SIMD kernel where the package has one,
    on one thread: the engine supplies the parallelism) in batches of
    :func:`batch_size`, measured by :func:`measure_batch`; the adaptive law's through
    :func:`sim.sweep.adaptive_runs.simulate_adaptive_group` (numpy over the batch). Every
    loop's arithmetic is the same whatever its batch, so the table does not depend on
    the chunking.
    """
    reference = reference_of(study, sim.dof)
    base = study.base_gains()
    limit = None if study.torque_limit is None else np.array(np.broadcast_to(
        np.asarray(study.torque_limit), (sim.dof,)))
    steps = study.steps
    t = np.arange(steps + 1) * study.dt
    refs = tuple(np.ascontiguousarray(x) for x in reference(t))
    q_ref, qd_ref = refs[0], refs[1]
    # F_j(t) = A sin(2π f t + j π/2) at the RK4 stages t = j dt / 2: A times this
    unit = disturbance_of(study, 1.0, sim.dof)(np.arange(2 * steps + 1) * (study.dt / 2))
    size = batch_size(sim, steps)
    out: dict[int, tuple] = {}
    nan = np.full(sim.dof, math.nan)
    for law in study.controllers:
        mine = [r for r in runs if r.controller == law]
        for first in range(0, len(mine), size):
            group = mine[first:first + size]
            force = None
            if any(r.disturbance != 0.0 for r in group):
                force = np.array([r.disturbance for r in group])[:, None, None] * unit
            q0 = np.stack([q_ref[0] - r.offset * DEG for r in group])
            qd0 = np.repeat(qd_ref[:1], len(group), axis=0)
            plants = np.stack([r.plant for r in group])
            pi_final = [None] * len(group)
            if law == ADAPTIVE:
                package = adaptive_runs.package_of(sim.folder)
                result = adaptive_runs.simulate_adaptive_group(
                    study, package, sim.default_params, reference, q0, qd0, plants, force,
                    limit)
                q, diverged = result.q, result.diverged
                error = (q_ref - q) / DEG
                e_max = np.nanmax(np.abs(error), axis=1)
                tau_max = np.nanmax(np.abs(result.tau), axis=1)
                pi_final = _payload_estimates(study, sim, result.pi_hat[:, -1])
            elif law == ADAPTIVE_FNTSM:
                q, tau_max, diverged, pi_hat = _adaptive_fntsm(study, sim, base, reference,
                                                               group, q0, qd0, plants, force,
                                                               limit)
                error = (q_ref - q) / DEG
                e_max = np.nanmax(np.abs(error), axis=1)
                pi_final = _payload_estimates(study, sim, pi_hat)
            else:
                gains = ([dataclasses.replace(base, **r.gains) for r in group]
                         if law in PROGRAMS else law_gains(study.laws, law))
                result = sim.run_batch(
                    law, gains, refs, q0, qd0, duration=study.duration, dt=study.dt,
                    disturbance=force, plant_params=plants, torque_limit=limit,
                    record_every=1, threads=1)
                error, diverged = (q_ref - result.q) / DEG, result.diverged
                e_max, tau_max = result.error_max / DEG, result.torque_max
            l2, settling = measure_batch(t, error, study.band)
            late = _late_l2(t, error, study.band) if study.ranking else None
            metrics = (l2, e_max, settling, tau_max)
            for k, run in enumerate(group):
                late_k = None if late is None else (nan if diverged[k] else late[k])
                out[run.index] = ((nan, nan, nan, nan, True, late_k, pi_final[k])
                                  if diverged[k] else
                                  (*(m[k] for m in metrics), False, late_k, pi_final[k]))
    return [out[r.index] for r in runs]


def _payload_estimates(study: Study, sim: Simulator, pi_hat: np.ndarray) -> list:
    """The payload terms of each run's final estimate ``pi_hat`` (K, P)."""
    package = adaptive_runs.package_of(sim.folder)
    keep = adaptive_runs.payload_columns(study, package, sim.param_names, sim.default_params)
    return list(pi_hat[:, keep])


def _adaptive_fntsm(study: Study, sim: Simulator, base, reference, group: Sequence[Run],
                    q0: np.ndarray, qd0: np.ndarray, plants: np.ndarray, force, limit):
    """(q (K, N + 1, n), max |τ| (K, n), diverged (K,), final π̂ (K, P)) of the adaptive
    FNTSM runs ``group``, one batch per FNTSM gain point among them."""
    package = adaptive_runs.package_of(sim.folder)
    q = np.full((len(group), study.steps + 1, sim.dof), math.nan)
    tau_max = np.full((len(group), sim.dof), math.nan)
    diverged = np.zeros(len(group), dtype=bool)
    width = adaptive_runs.base_parameters(package, sim.default_params).size
    pi_hat = np.full((len(group), width), math.nan)
    points: dict[str, list[int]] = {}
    for k, run in enumerate(group):
        points.setdefault(repr(sorted(run.gains.items())), []).append(k)
    for rows in points.values():
        out = adaptive_runs.simulate_adaptive_fntsm_group(
            study, package, sim.default_params,
            dataclasses.replace(base, **group[rows[0]].gains), reference, q0[rows], qd0[rows],
            plants[rows], None if force is None else force[rows], limit)
        q[rows], diverged[rows] = out.q, out.diverged
        tau_max[rows] = np.nanmax(np.abs(out.tau[:, :-1]), axis=1)
        pi_hat[rows] = out.pi_hat[:, -1]
    return q, tau_max, diverged, pi_hat


def run_chunk(study: Study, folder: str | Path, start: int, stop: int) -> pa.Table:
    """Runs ``start .. stop − 1`` of ``study`` on the generated ``folder``: one row each."""
    sim = simulator(folder)
    names, joints = sim.param_names, joint_names(sim)
    points = gain_points(study)
    samples: dict[int, tuple] = {}
    runs = [run_of(study, r, names, sim.default_params, sim.dof, points, samples)
            for r in range(start, stop)]
    results = simulate_runs(study, sim, runs)
    columns: dict[str, pa.Array] = {
        "run": pa.array([r.index for r in runs], pa.int64()),
        "controller": pa.array([r.controller for r in runs], pa.string()),
        "gain_point": pa.array([r.gain_point for r in runs], pa.int32()),
        "sample": pa.array([r.sample for r in runs], pa.int32()),
    }
    for label in points[0]:   # "c": one gain on every joint; "c[j]": joint j's
        name, _, j = label.partition("[")
        column = f"gain_{name}_{joints[int(j[:-1])]}" if j else f"gain_{name}"
        columns[column] = pa.array([r.gains[name][int(j[:-1])] if j else r.gains[name]
                                    for r in runs], pa.float64())
    varied = sorted({*study.parameters, *([study.payload_parameter]
                                          if study.payload_parameter else [])})
    for name in varied:
        k = names.index(name)
        columns[f"param_{name}"] = pa.array([r.plant[k] for r in runs], pa.float64())
    for name in sorted(study.parameters):
        columns[f"delta_{name}"] = pa.array([r.deviations[name] for r in runs], pa.float64())
    for j, joint in enumerate(joints):
        columns[f"offset_{joint}"] = pa.array([r.offset[j] for r in runs], pa.float64())
    columns["disturbance"] = pa.array([r.disturbance for r in runs], pa.float64())
    columns["payload"] = pa.array([r.payload for r in runs], pa.float64())
    for m, metric in enumerate(("l2", "e_max", "settling", "tau_max")):
        for j, joint in enumerate(joints):
            columns[f"{metric}_{joint}"] = pa.array([res[m][j] for res in results], pa.float64())
    diverged = np.array([res[4] for res in results], dtype=bool)
    settling = np.array([res[2] for res in results]).reshape(len(runs), -1)
    tau = np.array([res[3] for res in results]).reshape(len(runs), -1)
    settled = ~diverged & np.all(np.isfinite(settling), axis=1)
    columns["diverged"] = pa.array(diverged)
    columns["settled"] = pa.array(settled)
    columns["settling"] = pa.array(np.where(settled, np.max(settling, axis=1, initial=-np.inf),
                                            math.nan), pa.float64())
    columns["tau_peak"] = pa.array(np.max(tau, axis=1, initial=-np.inf), pa.float64())
    if study.ranking:
        columns.update(ranking_columns(study, sim, joints, runs, results))
    return pa.table(columns)


def ranking_columns(study: Study, sim: Simulator, joints: list[str], runs: Sequence[Run],
                    results: list[tuple]) -> dict[str, pa.Array]:
    """A ranking study's extra columns: ``l2_late_<joint>`` [°] and, with a payload and the
    adaptive laws, ``pi_hat_<term>`` (the run's own final estimate, NaN for the other
    controllers) and ``pi_true_<term>`` (the plant's) of each payload term."""
    columns = {f"l2_late_{joint}": pa.array([res[5][j] for res in results], pa.float64())
               for j, joint in enumerate(joints)}
    if not {ADAPTIVE, ADAPTIVE_FNTSM} & set(study.controllers) or study.payload_parameter is None:
        return columns
    package = adaptive_runs.package_of(sim.folder)
    keep = adaptive_runs.payload_columns(study, package, sim.param_names, sim.default_params)
    labels = adaptive_runs.column_labels(package)
    truth = adaptive_runs.base_parameters(package, np.stack([r.plant for r in runs]))
    nan = np.full(len(keep), math.nan)
    for i, c in enumerate(keep):
        columns[f"pi_hat_{labels[c]}"] = pa.array(
            [(nan if res[6] is None else res[6])[i] for res in results], pa.float64())
        columns[f"pi_true_{labels[c]}"] = pa.array(truth[:, c], pa.float64())
    return columns
