"""Stage-by-stage timing of ``kanegen identify`` from a large CSV (a measurement, not a
test)::

    PYTHONPATH=$PWD python -m sim.identification.timing [--robot panda_friction]
        [--samples 100000] [--rate 1000] [--given]

A Fourier trajectory (H = 5, T = 10 s, random coefficients scaled into the limits, no
optimization) of the nominal robot, its torques Y π with 1.5 % noise, 16-bit encoders,
is written as CSV (t, q, τ; with ``--given`` also q̇, q̈, so that no filtering is done
and every sample is used). Then the stages of ``kanegen identify`` are timed one by
one, BLAS on one thread: the model (the generated package and the base parameters),
reading the CSV, the states (filtering), the base regressor and the per-joint Grams,
least squares (rank check, OLS, WLS), the consistent SDP, the prediction, then the
report, figure and TOML (the whole command, minus the model).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from codegen.loaders import load_robot
from sim.identification import commands, excitation
from sim.identification.data import Samples, read_samples, write_samples
from sim.identification.synthetic import measured


def stages(robot_name: str = "panda_friction", samples: int = 100_000, rate: float = 1000.0,
           given: bool = False) -> tuple[list[tuple[str, float]], int, int]:
    """(stage, seconds) rows, the samples used and b (see the module docstring)."""
    robot = load_robot(robot_name)
    start = time.perf_counter()
    model = commands.model_of(robot)
    base = model.base
    model_s = time.perf_counter() - start
    limits = excitation.limits_of(robot, robot_name)
    rng = np.random.default_rng(0)
    grid = np.linspace(0.0, 10.0, 1001)
    trajectory = excitation._scaled(rng.standard_normal(2 * robot.dof * 5), robot.dof, 5,
                                    10.0, limits, grid)
    t = np.arange(samples) / rate
    q, qd, qdd = trajectory.evaluate(t)
    tau = model.Yb(q, qd, qdd) @ base.of(model.standard())
    noisy, _ = measured(t, q, tau, 0.015, seed=9)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "data.csv"
        write_samples(path, Samples(t, noisy.q, qd if given else None,
                                    qdd if given else None, noisy.tau, str(path)))
        size = path.stat().st_size
        start = time.perf_counter()
        read_samples(path, robot.dof)
        read_s = time.perf_counter() - start
        start = time.perf_counter()
        out = commands.identify(robot, path, Path(folder) / "out", model=model)
        whole = time.perf_counter() - start
    sec = out.result.seconds
    rows = [("model (package, base parameters; once per robot)", model_s),
            (f"read the CSV ({size / 1e6:.0f} MB, pyarrow)", read_s),
            *((f"{k}", v) for k, v in sec.items()),
            ("the whole identify (read .. report, figure, TOML; model given)", whole)]
    ls = read_s + sum(sec[k] for k in ("states", "base regressor and Grams", "least squares"))
    rows.append(("least squares from the CSV (read + states + regressor + LS)", ls))
    rows.append(("physically consistent from the CSV (the above + SDP)",
                 ls + sec.get("consistent", 0.0)))
    return rows, len(out.result.samples), base.size


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda_friction")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--rate", type=float, default=1000.0)
    parser.add_argument("--given", action="store_true", help="write q̇, q̈ columns too")
    args = parser.parse_args(argv)
    print(f"load average {os.getloadavg()[0]:.1f}; {args.robot}, {args.samples} samples at "
          f"{args.rate:g} Hz, q̇ q̈ {'given' if args.given else 'filtered'}", flush=True)
    rows, used, b = stages(args.robot, args.samples, args.rate, args.given)
    print(f"{used} samples used, b = {b}")
    for name, value in rows:
        print(f"  {name:64s} {value:7.2f} s")


if __name__ == "__main__":
    main()
