"""Runs of a study simulated again with their trajectories, for the ranking's figures.

A sweep's table keeps metrics only; :func:`replay` runs one run index again (the same
draw, gains and integration as its chunk: :mod:`sim.sweep.chunks`) and returns the error
over time, and :func:`payload_run` runs sample s's plant with its payload replaced by a
given mass (e.g. 3 kg) under FNTSM and the adaptive laws, with π̂'s history.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from codegen.gains import PROGRAMS
from sim.reference import DEG
from sim.simulate import Simulator
from sim.sweep import adaptive_runs
from sim.sweep.chunks import disturbance_of, reference_of
from sim.sweep.sampling import Run, run_of
from sim.sweep.study import Study
from sim.sweep.study_laws import ADAPTIVE, ADAPTIVE_FNTSM, law_gains


@dataclass(frozen=True)
class Replay:
    """One run's samples: ``t`` (N + 1,), ``error`` (N + 1, n) [°], ``tau`` (N + 1, n)
    [N m]; for the adaptive laws ``pi_t`` (M,) and ``pi_hat`` (M, P) (base parameters)."""

    law: str
    t: np.ndarray
    error: np.ndarray
    tau: np.ndarray
    pi_t: np.ndarray | None = None
    pi_hat: np.ndarray | None = None


def simulate(study: Study, sim: Simulator, run: Run, pi_every: int = 100) -> Replay:
    """``run`` (its law, gains and draw) with its trajectory."""
    reference = reference_of(study, sim.dof)
    t = np.arange(study.steps + 1) * study.dt
    q_ref, qd_ref, _ = reference(t[:1])
    q0, qd0 = q_ref[0] - run.offset * DEG, qd_ref[0]
    limit = None if study.torque_limit is None else np.array(np.broadcast_to(
        np.asarray(study.torque_limit), (sim.dof,)))
    if run.controller in (ADAPTIVE, ADAPTIVE_FNTSM):
        force = None
        if run.disturbance != 0.0:
            half = np.arange(2 * study.steps + 1) * (study.dt / 2)
            force = disturbance_of(study, run.disturbance, sim.dof)(half)[None]
        package = adaptive_runs.package_of(sim.folder)
        if run.controller == ADAPTIVE:
            out = adaptive_runs.simulate_adaptive_group(
                study, package, sim.default_params, reference, q0[None], qd0[None],
                run.plant[None], force, limit, pi_every=pi_every)
        else:
            out = adaptive_runs.simulate_adaptive_fntsm_group(
                study, package, sim.default_params,
                dataclasses.replace(study.base_gains(), **run.gains), reference, q0[None],
                qd0[None], run.plant[None], force, limit, pi_every=pi_every)
        return Replay(run.controller, out.t, (out.q_ref - out.q[0]) / DEG, out.tau[0],
                      out.pi_t, out.pi_hat[0])
    gains = (dataclasses.replace(study.base_gains(), **run.gains)
             if run.controller in PROGRAMS else law_gains(study.laws, run.controller))
    trajectory = sim.run(run.controller, gains, reference, q0, qd0, duration=study.duration,
                         dt=study.dt, disturbance=disturbance_of(study, run.disturbance,
                                                                 sim.dof),
                         plant_params=run.plant, torque_limit=limit)
    return Replay(run.controller, trajectory.t, trajectory.error / DEG, trajectory.tau)


def replay(study: Study, sim: Simulator, index: int, pi_every: int = 100) -> Replay:
    """Run ``index`` of ``study`` again, with its trajectory."""
    return simulate(study, sim, run_of(study, index, sim.param_names, sim.default_params,
                                       sim.dof), pi_every)


def late_l2(replay_: Replay) -> float:
    """sqrt(1/(n T/2) ∫_{T/2}^T |e|² dt) [°] (the ranking's ``l2_late``)."""
    half = (len(replay_.t) - 1) // 2
    t, e = replay_.t[half:], replay_.error[half:]
    return float(np.sqrt(np.mean(np.trapezoid(e * e, t, axis=0) / (t[-1] - t[0]))))


def payload_run(study: Study, sim: Simulator, mass: float, sample: int = 0,
                pi_every: int = 100) -> dict[str, Replay]:
    """Sample ``sample``'s plant with the payload ``mass`` [kg] instead of its draw, under
    each of FNTSM and the adaptive laws that the study has (same initial state)."""
    out = {}
    for c, law in enumerate(study.controllers):
        if law not in ("fntsm", ADAPTIVE, ADAPTIVE_FNTSM):
            continue
        run = run_of(study, sample * len(study.controllers) + c, sim.param_names,
                     sim.default_params, sim.dof)
        plant = run.plant.copy()
        plant[sim.param_names.index(study.payload_parameter)] += mass - run.payload
        out[law] = simulate(study, sim, dataclasses.replace(run, plant=plant, payload=mass),
                            pi_every)
    return out


def payload_report(study: Study, sim: Simulator, runs: dict[str, Replay], mass: float,
                   sample: int = 0) -> dict:
    """The payload run's late-L2 ratio adaptive / FNTSM and its payload terms: truth,
    π̂(0) and final π̂, and the relative error |π̂ − π| / |π̂(0) − π| per term, for each
    adaptive law the study has (``terms``: Slotine–Li's, ``terms_adaptive_fntsm``)."""
    package = adaptive_runs.package_of(sim.folder)
    keep = adaptive_runs.payload_columns(study, package, sim.param_names, sim.default_params)
    labels = adaptive_runs.column_labels(package)
    report: dict = {"payload": mass, "sample": sample,
                    "late_l2": {law: late_l2(r) for law, r in runs.items()}}
    if "fntsm" in runs and ADAPTIVE in runs:
        report["late_l2_ratio"] = report["late_l2"][ADAPTIVE] / report["late_l2"]["fntsm"]
    if "fntsm" in runs and ADAPTIVE_FNTSM in runs:
        report["late_l2_ratio_adaptive_fntsm"] = (report["late_l2"][ADAPTIVE_FNTSM]
                                                  / report["late_l2"]["fntsm"])
    for law, suffix in ((ADAPTIVE, ""), (ADAPTIVE_FNTSM, f"_{ADAPTIVE_FNTSM}")):
        if law not in runs or not keep:
            continue
        run = run_of(study, sample * len(study.controllers) + study.controllers.index(law),
                     sim.param_names, sim.default_params, sim.dof)
        plant = run.plant.copy()
        plant[sim.param_names.index(study.payload_parameter)] += mass - run.payload
        truth = adaptive_runs.base_parameters(package, plant)
        hat = runs[law].pi_hat
        report["terms" + suffix] = {labels[c]: {
            "true": float(truth[c]), "start": float(hat[0, c]), "final": float(hat[-1, c]),
            "relative_error": float(abs(hat[-1, c] - truth[c]) / abs(hat[0, c] - truth[c]))
            if hat[0, c] != truth[c] else math.nan} for c in keep}
        start = np.linalg.norm(hat[0, keep] - truth[keep])
        report["relative_error_norm" + suffix] = float(
            np.linalg.norm(hat[-1, keep] - truth[keep]) / start)
        report["columns"] = keep
    return report
