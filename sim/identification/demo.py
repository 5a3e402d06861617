"""The identification demonstration and timing on the Panda (the figure and
log in docs/identification.md)::

    python -m sim.identification.demo --out docs [--samples 100000] [--trials 20]

1. An optimized excitation (H = 5, T = 10 s) of panda_friction; a "true" panda
   (:func:`~sim.identification.synthetic.perturbed`, ±30 %, friction); two periods at
   200 Hz, torques τ = Y π_true with 1.5 % noise, 16-bit encoders; ``identify`` with
   q̇, q̈ filtered. Reported: the largest |π̂_b − π_b| / σ, held-out RMS / noise, the
   consistent estimate's smallest pseudo-inertia eigenvalue; the figure.
2. Short, noisy data (1.5 s windows, 2 % noise), ``--trials`` times: how often plain
   least squares gives base parameters that no physically consistent robot has
   (:func:`~sim.identification.consistent.completion_exists`), how often its
   completion at the nominal values is inconsistent, and the SDP's.
3. Timing from ``--samples`` samples (1 kHz) written as CSV, q̇ and q̈ given and
   filtered: every stage of ``identify`` (:mod:`.timing`). Not a test: a measurement.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from codegen.loaders import load_robot
from sim.identification import commands, excitation, pipeline, report, timing
from sim.identification.base import base_parameters
from sim.identification.consistent import completion_exists
from sim.identification.synthetic import measured, perturbed


def _held_out_ratio(model, truth_pi, pi, trajectory, period, rate, seed):
    t = np.arange(0.0, period, 1.0 / rate)
    q, qd, qdd = trajectory.evaluate(t)
    Y = model.Y(q, qd, qdd)
    samples, sigma = measured(t, q, Y @ truth_pi, 0.015, seed=seed)
    return np.sqrt(np.mean((Y @ pi - samples.tau) ** 2, axis=0)) / sigma


def _show(lines: list[str], shown: int) -> int:
    print("\n".join(lines[shown:]), flush=True)
    return len(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs"))
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=20)
    args = parser.parse_args(argv)
    lines = [f"# Identification on the Panda ({datetime.now(UTC):%Y-%m-%d %H:%M} UTC)", "",
             f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
             f"load average {os.getloadavg()[0]:.1f} at the start; BLAS on one thread.", ""]
    robot = load_robot("panda_friction")
    model = commands.model_of(robot)
    base = base_parameters(model)
    limits = excitation.limits_of(robot, "panda_friction")
    period, rate = 10.0, 200.0
    start = time.perf_counter()
    train, cond = excitation.optimize(model, base, limits, 5, period, starts=2,
                                      iterations=40, seed=0)
    held, _ = excitation.optimize(model, base, limits, 5, period, starts=1, iterations=3,
                                  seed=7)
    lines += [f"## 1. End to end ({base.size} base parameters of {model.layout.size})", "",
              f"- excitation H = 5, T = {period:g} s: cond(W_b) = {cond:.1f} "
              f"({time.perf_counter() - start:.0f} s of optimization)"]
    shown = _show(lines, 0)
    truth = model.standard(perturbed(model.numeric, 0.3, seed=3))
    t = np.arange(0.0, 2 * period, 1.0 / rate)
    q, qd, qdd = train.evaluate(t)
    samples, _ = measured(t, q, model.Y(q, qd, qdd) @ truth, 0.015, seed=1,
                          source="synthetic panda")
    result = pipeline.identify(model, samples, base=base)
    target = base.of(truth)
    for est in (result.ols, result.wls):
        z = np.abs(est.values - target) / est.sigma
        lines.append(f"- {est.method}: max |π̂_b − π_b|/σ = {z.max():.2f} (goal ≤ 3), "
                     f"median relative σ {np.median(est.relative_sigma):.2g} %")
    # bias or σ? the same data with other noise draws: a bias (filtering, quantization)
    # shows as a mean z far from 0, a wrong σ as an RMS z far from 1
    zs = {"OLS": [], "WLS": []}
    for seed in range(10, 10 + args.seeds):
        other, _ = measured(t, q, model.Y(q, qd, qdd) @ truth, 0.015, seed=seed)
        r = pipeline.identify(model, other, base=base, consistent=False)
        for est in (r.ols, r.wls):
            zs[est.method].append((est.values - target) / est.sigma)
    for method, values in zs.items():
        z = np.array(values)
        lines.append(f"- {method} over {args.seeds} noise draws: largest |mean z| "
                     f"{np.abs(z.mean(0)).max():.2f} (a bias would be ≫ "
                     f"{3 / np.sqrt(args.seeds):.2f}), RMS z {np.sqrt(np.mean(z**2)):.2f} "
                     f"(1 if σ is right), largest |z| {np.abs(z).max():.2f}")
    ratio = _held_out_ratio(model, truth, result.consistent.values, held, period, rate, 2)
    lines.append("- held-out RMS / noise σ per joint (consistent estimate): " +
                 ", ".join(f"{x:.2f}" for x in ratio) + " (goal ≤ 1.5)")
    lines.append(f"- consistent estimate: smallest pseudo-inertia eigenvalue "
                 f"{model.consistency_margin(result.consistent.values).min():.3g} (≥ 0)")
    figures = args.out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    report.torque_figure(figures / "identification_panda.png", result)
    lines += ["", "![measured vs predicted](figures/identification_panda.png)", ""]

    rng = np.random.default_rng(5)
    counts = {"no consistent completion": 0, "nominal completion inconsistent": 0,
              "SDP inconsistent": 0}
    window = int(1.5 * rate)
    for trial in range(args.trials):
        k = rng.integers(0, len(t) - window)
        s = slice(k, k + window)
        short, _ = measured(t[s], q[s], model.Y(q[s], qd[s], qdd[s]) @ truth, 0.02,
                            seed=100 + trial)
        try:
            r = pipeline.identify(model, short, base=base)
        except ValueError:
            continue
        ls = report.standard_from_base(base, r.ols.values, r.nominal)
        counts["nominal completion inconsistent"] += bool(report.violations(model, ls))
        counts["no consistent completion"] += not completion_exists(model, base, r.ols.values)
        counts["SDP inconsistent"] += bool(report.violations(model, r.consistent.values))
    lines += [f"## 2. Short, noisy data: {args.trials} windows of 1.5 s, 2 % noise", ""]
    lines += [f"- plain LS, {k}: {v}/{args.trials}" if k != "SDP inconsistent" else
              f"- consistent SDP inconsistent: {v}/{args.trials}" for k, v in counts.items()]

    shown = _show(lines, shown)
    lines += ["", f"## 3. Timing from {args.samples} samples (`python -m "
              f"sim.identification.timing --samples {args.samples}`)", ""]
    for given in (True, False):
        rows, used, _ = timing.stages("panda_friction", args.samples, 1000.0, given)
        lines += [f"q̇, q̈ {'given (every sample used)' if given else 'filtered'}: "
                  f"{used} samples used", "", "| stage | s |", "|---|---:|"]
        lines += [f"| {name} | {value:.2f} |" for name, value in rows] + [""]
    lines += ["Goals: least squares ≤ 5 s, physically consistent ≤ 60 s.", ""]
    _show(lines, shown)
    text = "\n".join(lines)
    report.write_markdown(args.out / "identification.md", text)


if __name__ == "__main__":
    main()
