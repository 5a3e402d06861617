"""``kanegen paper --friction``: what joint friction the controller does not model does to
NTSM and FNTSM on the paper's robot.

The plant is ``planar2_friction`` (planar2's links with viscous and Coulomb friction
F_v q̇ + F_c sgn(q̇) per joint, PUMA 560-like values; see its description), and the
laws are the generated ones of the same package, whose model terms M and h include
τ_f(q̇) with the *controller's* parameters. The friction coefficients are runtime
parameters, so the three cases differ only in the parameter vectors
(:meth:`sim.simulate.Simulator.run`'s ``params`` and ``plant_params``):

- ``none``: no friction in the plant or the controller (the paper's experiment);
- ``uncompensated``: the plant has friction (× ``scale``), the controller models none,
  so the unmodelled τ_f acts as a disturbance that only the switching term K sgn(s)
  opposes; once τ_f exceeds K (10 N m with the paper's gains, direct-torque form) the
  sliding condition s ṡ < 0 fails and the error leaves the band;
- ``compensated``: the controller models the plant's friction exactly.

Every other option (initial offset, switching, disturbance, duration, dt, band) is the
scenario's. Per case, law and joint: Table 1's L2[e], e_M and settling time, the steady
error max |e| over the last :data:`STEADY_WINDOW` seconds, and the RMS torque.
"""

from __future__ import annotations

import numpy as np

from sim.metrics import tracking_metrics
from sim.paper import JOINTS, PaperScenario, format_value
from sim.reference import paper_reference
from sim.simulate import PAPER_LAWS, Simulator

ROBOT = "planar2_friction"
#: The runtime parameters holding the friction coefficients.
FRICTION_PARAMETERS = ("Fv1", "Fc1", "Fv2", "Fc2")
#: The cases, in table order.
CASES = {"none": "no friction (plant and controller)",
         "uncompensated": "plant friction, not modelled by the controller",
         "compensated": "plant friction, modelled by the controller"}
STEADY_WINDOW = 5.0   # s
METRICS = ("l2", "max", "settling", "steady", "tau_rms")


def _friction_params(sim: Simulator, scale: float) -> np.ndarray:
    """The default parameters with the friction coefficients scaled by ``scale``."""
    defaults = dict(zip(sim.param_names, sim.default_params, strict=True))
    return sim.params({name: scale * defaults[name] for name in FRICTION_PARAMETERS})


def friction_study(scenario: PaperScenario, scale: float = 1.0,
                   simulator: Simulator | None = None) -> dict:
    """Both laws in the three :data:`CASES`; plant friction = ``scale`` × the defaults.

    Returns ``{"robot", "scale", "friction": {name: plant value}, "steady_window",
    "cases": {case: doc}, "results": {case: {law: {joint: {metric: value}}}}}`` with
    angles in degrees, times in s, torques in N m; ``settling`` None when |e| ends
    outside the band.
    """
    if not (scale >= 0 and np.isfinite(scale)):
        raise ValueError(f"friction scale must be a finite number >= 0, got {scale!r}")
    sim = simulator or Simulator(ROBOT)
    plant = _friction_params(sim, scale)
    params = {"none": (_friction_params(sim, 0.0), _friction_params(sim, 0.0)),
              "uncompensated": (_friction_params(sim, 0.0), plant),
              "compensated": (plant, plant)}
    q0, qd0 = scenario.initial_state()
    gains = scenario.gains()
    window = min(STEADY_WINDOW, scenario.duration)
    results: dict = {}
    for case, (controller, plant_p) in params.items():
        results[case] = {}
        for law in PAPER_LAWS:
            tr = sim.run(law, gains, paper_reference, q0, qd0, duration=scenario.duration,
                         dt=scenario.dt, disturbance=scenario.disturbance(), params=controller,
                         plant_params=plant_p)
            metrics = tracking_metrics(tr, scenario.band, list(JOINTS))
            late = tr.t >= tr.t[-1] - window
            steady = np.abs(tr.degrees().error[late]).max(axis=0)
            rms = np.sqrt(np.mean(tr.tau**2, axis=0))
            for i, joint in enumerate(JOINTS):
                metrics[joint].update(steady=float(steady[i]), tau_rms=float(rms[i]))
            results[case][law] = metrics
    names = sim.param_names
    return {"robot": ROBOT, "scale": float(scale),
            "friction": {n: float(plant[names.index(n)]) for n in FRICTION_PARAMETERS},
            "steady_window": window, "cases": dict(CASES), "results": results}


COLUMNS = ("joint", "controller", "friction", "L2 (°)", "e_M (°)", "t_s (s)",
           f"max |e|, last {STEADY_WINDOW:g} s (°)", "RMS τ (N m)")


def friction_rows(study: dict) -> list[list[str]]:
    """Table rows: per joint and law, the three cases."""
    rows = []
    for joint in JOINTS:
        for law in PAPER_LAWS:
            for case in CASES:
                m = study["results"][case][law][joint]
                rows.append([joint, law.upper(), case, format_value(m["l2"], "l2"),
                             format_value(m["max"], "max"),
                             format_value(m["settling"], "settling"),
                             format_value(m["steady"], "max"), f"{m['tau_rms']:.1f}"])
    return rows
