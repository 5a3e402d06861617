"""What each controller costs in the closed loop: ns per loop-step of the simulation
kernel's laws, adaptive FNTSM's among them, beside FNTSM's (issue 32).

``python -m sim.bench.control_cost --robot panda`` runs one loop of each law in the
generated kernel (``<robot>_simulate_<law>``, ``<robot>_simulate_adaptive_fntsm``: one
ctypes call for the whole run), ``rounds`` times, interleaved, and reports per law the
median over the rounds of the CPU time of the calling thread per step, and the median of
the rounds' ratios to FNTSM (:mod:`sim.bench.rounds`). A step is one controller sample
and one RK4 step of the plant (four forward dynamics), so the plant's cost is in every
row; FNTSM's row is the floor a law adds to. The laws:

- ``ntsm``, ``fntsm``, ``computed_torque``, ``pd_gravity``: the generated law functions;
- ``adaptive_fntsm (π̂ held)``: the adaptive law without its estimator (two generated
  calls a sample: the base passivity regressor and the mass matrix);
- ``adaptive_fntsm``: with the estimator (a second regressor call and one recursive
  least-squares step on the P base parameters, O(n P²): ``kg_rls.h``);
- ``task_fntsm``: FNTSM on the tool position (``task_fntsm_torque``, on arms with a tool),
  tracking a 5 cm circle through the start point (its own kernel entry, the same RK4).

The reference is a sine per joint around the origin, the plant the nominal model, the
loop starting on the reference. The ``kanegen bench`` tables include it for each
benchmarked robot whose kernel has the adaptive law.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from codegen.gains import Gains, PDGains
from codegen.task_gains import TaskGains
from sim.adaptive_fntsm import Estimation, simulate_adaptive_fntsm
from sim.bench.host import header
from sim.bench.rounds import per_round_ratios, ratio_stat
from sim.simulate import LAWS, PAPER_LAWS, Simulator, simulator_of
from sim.sweep.adaptive_runs import base_parameters
from sim.task_space import ToolCircle, simulate_task

#: Gains of the sliding-mode laws (errors in degrees, the paper's unit; boundary layer).
GAINS = Gains(c=0.05, beta=0.2, k=100.0, phi=0.1, p=5, q=3, r=3.0, units="deg",
              switching="mass-scaled")
#: The baselines' K_p, K_d: computed torque's in 1/s², 1/s; PD + G's those times the
#: diagonal of M(q0), so that every joint of every arm (a hand's fingers too) gets
#: ω = 20 rad/s.
KP, KD = 400.0, 40.0
#: The row the others are divided by.
REFERENCE = "fntsm"


@dataclass(frozen=True)
class ControlCost:
    """One law's ns per loop-step (median of the rounds) and its ratio to FNTSM."""

    law: str
    ns: float
    ratio: str


def _reference(n: int, steps: int, dt: float):
    t = np.arange(steps + 1) * dt
    omega = 2 * math.pi * np.linspace(0.5, 0.9, n)
    arg = omega * t[:, None]
    arrays = (0.3 * np.sin(arg), 0.3 * omega * np.cos(arg), -0.3 * omega ** 2 * np.sin(arg))
    return lambda _t: arrays


def runners(sim: Simulator, steps: int, dt: float) -> dict[str, Callable[[], None]]:
    """law → one closed loop of ``steps`` steps (see the module)."""
    import importlib

    package = importlib.import_module(f"generated.{sim.robot}")
    reference = _reference(sim.dof, steps, dt)
    q0, qd0 = (x[0] for x in reference(None)[:2])
    nominal = np.array(sim.default_params)
    pi0 = base_parameters(package, nominal)
    duration = steps * dt

    def law(name: str, gains) -> Callable[[], None]:
        return lambda: sim.run(name, gains, reference, q0, qd0, duration=duration, dt=dt)

    def adaptive(estimation: Estimation) -> Callable[[], None]:
        return lambda: simulate_adaptive_fntsm(
            package, GAINS, estimation, reference, q0[None], qd0[None], pi0, duration=duration,
            dt=dt, params=nominal, plant_params=nominal[None], threads=1)

    inertia = np.diag(package.mass_matrix(q0, p=nominal))

    def gains_of(name: str):   # computed torque's gains are per unit inertia already
        scale = 1.0 if name == "computed_torque" else inertia
        return GAINS if name in PAPER_LAWS else PDGains(kp=KP * scale, kd=KD * scale)

    out = {**{name: law(name, gains_of(name)) for name in LAWS},
           "adaptive_fntsm (π̂ held)": adaptive(Estimation(gain=0.0)),
           "adaptive_fntsm": adaptive(Estimation())}
    if "task_fntsm_torque" in sim.manifest.function_names:   # arms with a tool, n >= 3
        kinematic = "p" in sim.manifest.function("forward_kinematics").input_names
        x0 = package.forward_kinematics(q0, **({"p": nominal} if kinematic else {}))[:3, 3]
        circle = ToolCircle.starting_at(x0, 0.05, 0.5, "yz")
        task = TaskGains(c=0.2, beta=1.0, k=2.0, switching="sign", damping=0.02)
        out["task_fntsm"] = lambda: simulate_task(
            package, q0, qd0, circle, task, dt=dt, duration=duration, kernel="c",
            **dict(zip(sim.param_names, nominal, strict=True)))
    return out


def measure(robot: str, steps: int = 5000, dt: float = 1e-4, rounds: int = 5
            ) -> list[ControlCost]:
    """The rows of the module's table for ``robot`` (after one warm-up run of each law)."""
    sim = simulator_of(robot)
    laws = runners(sim, steps, dt)
    times: dict[str, list[float]] = {name: [] for name in laws}
    for run in laws.values():
        run()
    for _ in range(rounds):
        for name, run in laws.items():
            start = time.thread_time()
            run()
            times[name].append((time.thread_time() - start) / steps * 1e9)
    return [ControlCost(name, statistics.median(values),
                        ratio_stat(per_round_ratios(values, times[REFERENCE])).format())
            for name, values in times.items()]


def table(robot: str, rows: list[ControlCost]) -> str:
    """Markdown table of :func:`measure`'s rows."""
    lines = [f"| {robot}: law | ns per loop-step | / FNTSM (min–max) |", "|---|---:|---:|"]
    lines += [f"| {r.law} | {r.ns:.0f} | {r.ratio} |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", action="append", dest="robots")
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    print(header())
    for robot in args.robots or ["qianjiang3", "panda"]:
        print(table(robot, measure(robot, steps=args.steps, rounds=args.rounds)))


if __name__ == "__main__":
    main()
