"""The experiment of the paper's section 4 on ``planar2``: Table 1 and Figs. 3-5.

Chen et al. 2015 track reference (44) with joints 2 and 3 of the Qianjiang-1 arm
(eq. 43) under NTSM (eq. 31 surface) and FNTSM (eqs. 34-35) with identical
parameters, β = diag(22, 15), c = diag(55, 58), p = 5, q = 3, r = 3,
K = diag(10, 10), and report per joint L2[e], e_M and a settling time (Table 1).

The paper does not state the initial state, the sample time, the settling band,
the run length or the disturbance. :class:`PaperScenario` makes each an option;
its defaults and the reasons for them:

- ``initial_offset = 1°``: q(0) = q_d(0) − 1° on both joints, q̇(0) = q̇_d(0). With
  zero initial error the two laws are indistinguishable (β|e1|^{r−1} ≪ 1 at the
  chattering floor); 1° is far enough from equilibrium for β sig(E1)^r to matter
  and small enough for both laws to settle within the run;
- ``duration = 20 s``: with c = 55 in degree units the sliding motion
  Ė1 = −(E1/c)^{q/p} is slow, and NTSM needs about 17 s to bring a 1° error
  into 0.1°;
- ``dt = 1e-4 s``: the RK4 step = the control period; the chattering floor of
  the sampled sgn(s) scales with dt (max |e| ≈ 0.006° at 1e-4, 0.04° at 5e-4);
- ``band = 0.1°``: ten times the chattering floor at dt = 1e-4, so the settling
  time measures convergence and not the floor (the metric's own default, 0.01°,
  is at the floor of joint 3);
- ``surface_units = "deg"``: the gains read as tuned for errors in degrees
  (:data:`codegen.gains.PAPER_GAINS`); in radians β sig(E1)^r is negligible;
- ``switching = "sign"`` (the paper's K sgn(s)), no disturbance.
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from codegen.gains import PAPER_GAINS, Gains
from sim.atomic import atomic_write_text
from sim.limits import OptionError, check_memory, check_number
from sim.metrics import tracking_metrics
from sim.reference import DEG, paper_reference, sinusoidal_disturbance
from sim.simulate import PAPER_LAWS, Simulator, Trajectory

ROBOT = "planar2"
JOINTS = ("joint2", "joint3")
METRICS = ("l2", "max", "settling")

#: Table 1 as printed: L2[e] [°], e_M [°], settling time [s].
PAPER_TABLE = {
    "ntsm": {"joint2": {"l2": 0.0005, "max": 0.0063, "settling": 2.011},
             "joint3": {"l2": 0.0102, "max": 0.040, "settling": 3.321}},
    "fntsm": {"joint2": {"l2": 0.0002, "max": 0.0033, "settling": 0.525},
              "joint3": {"l2": 0.0044, "max": 0.023, "settling": 1.823}},
}

#: Initial offsets [°] of the settling-time sweep.
SWEEP_OFFSETS = (0.15, 0.2, 0.3, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0)
SWEEP_DURATION = 60.0
#: The largest |initial offset| [°] (of --initial-offset and the sweep's).
MAX_OFFSET = 180.0


def simulation_bytes(steps: int, dof: int = 2) -> int:
    """Memory both laws' runs of ``steps`` RK4 steps need, estimated from above [bytes].

    Per law and sample: the time, 3 outputs and 3 sampled references (n each), the
    disturbance at the half steps (2n) and its copy, and the degree copies of the
    metrics (6n); 8 bytes each.
    """
    return 2 * 8 * (steps + 1) * (1 + 16 * dof)


def _check_run(option: str, duration: float, dt: float, dof: int) -> None:
    if dt > duration:
        raise OptionError("dt", f"the step {dt:g} s is longer than the run, {option} "
                                f"{duration:g} s; choose a smaller --dt")
    steps = round(duration / dt)
    check_memory(option.removeprefix("--").replace("-", "_"), simulation_bytes(steps, dof),
                 f"{duration:g} s at dt {dt:g} s is {steps:.3g} steps",
                 f"shorten {option} or raise --dt", "dt")


def check_options(scenario: PaperScenario, sweep_duration: float | None = None,
                  offsets: Sequence[float] | None = None, dof: int = 2) -> None:
    """Refuse, before any work, options that cannot give a meaningful run.

    Every number must be finite; duration, dt, band and sweep_duration > 0; dt no
    longer than a run; each run's memory (:func:`simulation_bytes`) within
    :data:`sim.limits.MEMORY_LIMIT`; the sweep has at least one offset, each within
    ±:data:`MAX_OFFSET`.

    Raises
    ------
    OptionError
        Naming the field (``dt``, ``sweep_duration``, ...), i.e. the option ``--dt``.
    """
    positive = {"duration": scenario.duration, "dt": scenario.dt, "band": scenario.band}
    if sweep_duration is not None:
        positive["sweep_duration"] = sweep_duration
    numbers = {"initial_offset": scenario.initial_offset,
               "disturbance_amplitude": scenario.disturbance_amplitude, **positive}
    for name, value in numbers.items():
        check_number(name, value, **({"low": 0.0, "low_open": True} if name in positive
                                     else {}))
    check_number("initial_offset", scenario.initial_offset, -MAX_OFFSET, MAX_OFFSET)
    if scenario.surface_units not in ("deg", "rad"):
        raise OptionError("surface_units", f"expected deg or rad, got {scenario.surface_units!r}")
    try:
        parse_switching(scenario.switching)
    except ValueError as exc:
        raise OptionError("switching", str(exc).removeprefix("switching: ")) from None
    _check_run("--duration", scenario.duration, scenario.dt, dof)
    if sweep_duration is not None:
        _check_run("--sweep-duration", sweep_duration, scenario.dt, dof)
        if offsets is not None:
            if len(offsets) == 0:
                raise OptionError("sweep_offsets", "no offset given")
            for offset in offsets:
                check_number("sweep_offsets", offset, -MAX_OFFSET, MAX_OFFSET)


def parse_switching(text: str) -> tuple[str, float]:
    """``"sign"``, ``"sat:PHI"``, ``"mass-scaled"`` or ``"mass-scaled:PHI"`` → (mode, φ)."""
    mode, _, value = text.partition(":")
    if mode not in ("sign", "sat", "mass-scaled") or (mode == "sign" and value):
        raise ValueError(f"switching: expected sign, sat:PHI or mass-scaled[:PHI], got {text!r}")
    if mode == "sat" and not value:
        raise ValueError("switching: sat needs a boundary-layer width, e.g. sat:0.5")
    try:
        phi = float(value) if value else 0.0
    except ValueError:
        raise ValueError(f"switching: {value!r} is not a number (in {text!r})") from None
    if mode == "sat" and not phi > 0:
        raise ValueError(f"switching: the width of sat must be > 0, got {phi}")
    return mode, phi


@dataclass(frozen=True)
class PaperScenario:
    """The options of the section 4 experiment; see the module docstring for the defaults.

    Attributes
    ----------
    initial_offset : float
        q(0) = q_d(0) − offset on both joints [°].
    from_rest : bool
        q̇(0) = 0 instead of q̇_d(0).
    disturbance_amplitude : float
        F(t) = A [sin 2πt, cos 2πt] N·m.
    surface_units : ``"deg"`` or ``"rad"``
        The unit of the errors the gains are tuned for.
    duration, dt : float
        Run length and RK4 step = control period [s].
    band : float
        Settling band [°].
    switching : str
        ``sign``, ``sat:PHI`` or ``mass-scaled[:PHI]``.
    """

    initial_offset: float = 1.0
    from_rest: bool = False
    disturbance_amplitude: float = 0.0
    surface_units: str = "deg"
    duration: float = 20.0
    dt: float = 1e-4
    band: float = 0.1
    switching: str = "sign"

    def gains(self) -> Gains:
        mode, phi = parse_switching(self.switching)
        return dataclasses.replace(PAPER_GAINS, switching=mode, phi=phi,
                                   units=self.surface_units)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        q_ref, qd_ref, _ = paper_reference(np.zeros(1))
        q0 = q_ref[0] - self.initial_offset * DEG
        qd0 = np.zeros(2) if self.from_rest else qd_ref[0]
        return q0, qd0

    def disturbance(self):
        return sinusoidal_disturbance(self.disturbance_amplitude) \
            if self.disturbance_amplitude else None

    def as_dict(self) -> dict:
        gains = self.gains()
        return {
            **dataclasses.asdict(self),
            "robot": ROBOT,
            "reference": "eq. (44), degrees: 10[0.5(1 - e^-t) + sin 5t], "
                         "10[0.5(1 - e^-t) + 1 - cos 5t]",
            "initial_state": "q(0) = q_d(0) - initial_offset; qd(0) = "
                             + ("0" if self.from_rest else "qd_d(0)"),
            "disturbance": "F(t) = A [sin 2 pi t, cos 2 pi t] N m",
            "gains": {"c": list(gains.c), "beta": list(gains.beta), "k": list(gains.k),
                      "p": gains.p, "q": gains.q, "r": gains.r,
                      "switching": gains.switching, "phi": gains.phi,
                      "units": gains.units},
            "integrator": "RK4, controller sampled and held over each step (ZOH)",
        }


@dataclass
class PaperResult:
    """Trajectories (radians), Table 1 metrics and timings of one scenario."""

    scenario: PaperScenario
    trajectories: dict[str, Trajectory]
    results: dict[str, dict[str, dict[str, float | None]]]
    seconds: dict[str, float]
    sweep: dict | None = None
    figures: list[str] = field(default_factory=list)
    friction: dict | None = None     # sim.paper_friction.friction_study, with --friction

    def as_dict(self) -> dict:
        steps = len(next(iter(self.trajectories.values()))) - 1
        return {
            "scenario": self.scenario.as_dict(),
            "units": {"l2": "deg", "max": "deg", "settling": "s"},
            "results": self.results,
            "paper": PAPER_TABLE,
            "timing": {"steps": steps, "wall_seconds": self.seconds},
            "sweep": self.sweep,
            "friction": self.friction,
            "figures": self.figures,
        }


def run_scenario(scenario: PaperScenario, simulator: Simulator | None = None
                 ) -> tuple[dict[str, Trajectory], dict[str, float]]:
    """Both laws on one scenario: trajectories and wall seconds per run."""
    sim = simulator or Simulator(ROBOT)
    q0, qd0 = scenario.initial_state()
    gains = scenario.gains()
    trajectories, seconds = {}, {}
    for law in PAPER_LAWS:
        start = time.perf_counter()
        trajectories[law] = sim.run(law, gains, paper_reference, q0, qd0,
                                    duration=scenario.duration, dt=scenario.dt,
                                    disturbance=scenario.disturbance())
        seconds[law] = time.perf_counter() - start
    return trajectories, seconds


def run_paper(scenario: PaperScenario | None = None, simulator: Simulator | None = None
              ) -> PaperResult:
    """Simulate NTSM and FNTSM on ``scenario`` and compute Table 1."""
    scenario = scenario or PaperScenario()
    trajectories, seconds = run_scenario(scenario, simulator)
    results = {law: tracking_metrics(tr, scenario.band, list(JOINTS))
               for law, tr in trajectories.items()}
    return PaperResult(scenario, trajectories, results, seconds)


def settling_sweep(scenario: PaperScenario, offsets: Sequence[float] = SWEEP_OFFSETS,
                   duration: float = SWEEP_DURATION, simulator: Simulator | None = None
                   ) -> dict:
    """Settling time [s] (None: not within ``duration``) against the initial offset [°].

    Every other option is ``scenario``'s. Returns ``{"offsets", "duration", "band",
    "settling": {law: {joint: [...]}}, "final_error": {law: {joint: [...]}}}``.
    """
    sim = simulator or Simulator(ROBOT)
    settling = {law: {j: [] for j in JOINTS} for law in PAPER_LAWS}
    final = {law: {j: [] for j in JOINTS} for law in PAPER_LAWS}
    for offset in offsets:
        case = dataclasses.replace(scenario, initial_offset=float(offset), duration=duration)
        trajectories, _ = run_scenario(case, sim)
        for law, tr in trajectories.items():
            metrics = tracking_metrics(tr, scenario.band, list(JOINTS))
            error = np.abs(tr.degrees().error[-1])
            for i, joint in enumerate(JOINTS):
                settling[law][joint].append(metrics[joint]["settling"])
                final[law][joint].append(float(error[i]))
    return {"offsets": [float(o) for o in offsets], "duration": duration,
            "band": scenario.band, "settling": settling, "final_error": final}


def write_json(result: PaperResult, path: Path) -> Path:
    return atomic_write_text(path, json.dumps(result.as_dict(), indent=1, allow_nan=False)
                             + "\n")


def format_value(value: float | None, metric: str) -> str:
    if value is None:
        return "never"
    if metric == "settling":
        return f"{value:.3f}"
    return f"{value:.4f}" if abs(value) < 100 else f"{value:.1f}"


def table_rows(result: PaperResult) -> list[list[str]]:
    """Rows of Table 1, simulated next to printed: joint, controller, then per metric
    (simulated, paper)."""
    rows = []
    for joint in JOINTS:
        for law in PAPER_LAWS:
            row = [joint, law.upper()]
            for metric in METRICS:
                row += [format_value(result.results[law][joint][metric], metric),
                        format_value(PAPER_TABLE[law][joint][metric], metric)]
            rows.append(row)
    return rows
