"""Runs per second of the sweep engines against the single-loop kernel (``kanegen sweep
--bench``).

On one study (default :data:`BENCH_STUDY`: planar2, 10 000 runs of 1 s), all in runs/s:

- *single loop*: :meth:`sim.simulate.Simulator.run` (the scalar kernel, one closed loop
  per call) on the study's first :data:`SINGLE_RUNS` runs in this process, after a
  warm-up run: the rate of one core running one loop at a time, the issue's reference;
- *batched*: :func:`sim.sweep.chunks.run_chunk` on the study's first chunk in this
  process: the engines' unit of work on one core (SIMD batches, metrics, table);
- *local*: the whole study with :class:`~sim.sweep.engines.LocalEngine` into a temporary
  folder, wall time from the call to the last chunk stored (the workers' start-up
  included). Goals: local ≥ 0.8 × cores × single; local / (cores × batched) is the
  engine's parallel efficiency;
- *ray*: the same with :class:`~sim.sweep.engines.RayEngine`, wall time from the first
  submitted task to the last chunk stored, on a connected instance whose workers have run
  one task each (cluster start-up excluded, as a cluster is started once for many
  sweeps), a new instance each round and closed before the local engine runs (its idle
  daemons would slow the local engine); overhead = local / ray − 1, goal ≤ 10 %.

The engines run :data:`ROUNDS` times, interleaved (local, Ray, local, Ray), and the means
are the figures: the machine's load drifts between runs.

On a shared machine wall rates measure the other processes too, so CPU seconds per run are
reported beside them: this process for the single and batched loops; the finished worker
processes for the local engine (start-up included); every Ray process on the machine
(workers, raylet, GCS; read from /proc) for Ray. Their ratios are the engines' own cost
whatever the load.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from sim.reference import DEG
from sim.sweep.chunks import disturbance_of, reference_of, run_chunk, simulator
from sim.sweep.engines import LocalEngine, RayEngine, available_cpus
from sim.sweep.runner import prepare, run_sweep
from sim.sweep.sampling import gain_points, run_of
from sim.sweep.study import Study, load_study

BENCH_STUDY = Path(__file__).parent / "studies" / "bench_planar2.toml"
SINGLE_RUNS = 100
#: Rounds of (local, Ray), interleaved; the figures are the means.
ROUNDS = 2


def _children_cpu() -> float:
    """CPU seconds of this process's finished children (the local engine's workers)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _ray_cpu() -> float:
    """CPU seconds so far of the Ray processes on this machine (workers ``ray::...``,
    raylet, GCS, ..., found in /proc); 0 where there is no /proc."""
    tick, total = os.sysconf("SC_CLK_TCK"), 0
    for pid in (p for p in os.listdir("/proc") if p.isdigit()) if os.path.isdir("/proc") else ():
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as handle:
                command = handle.read()
            if not (command.startswith(b"ray::") or b"/site-packages/ray/" in command):
                continue
            with open(f"/proc/{pid}/stat", encoding="ascii") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
            total += int(fields[11]) + int(fields[12])   # utime, stime
        except (OSError, ValueError, IndexError):
            continue
    return total / tick


def single_loop(study: Study, folder: Path, runs: int) -> tuple[float, float]:
    """``(runs/s, CPU s/run)`` of :meth:`~sim.simulate.Simulator.run` on the study's first
    ``runs`` runs (each its own controller, gains, plant, offset and disturbance)."""
    sim = simulator(folder)
    points = gain_points(study)
    reference = reference_of(study, sim.dof)
    q_ref, qd_ref, _ = reference(np.zeros(1))
    limit = None if study.torque_limit is None else np.broadcast_to(
        np.asarray(study.torque_limit), (sim.dof,))

    def one(index: int) -> None:
        run = run_of(study, index, sim.param_names, sim.default_params, sim.dof, points)
        sim.run(run.controller, dataclasses.replace(study.base_gains(), **run.gains),
                reference, q_ref[0] - run.offset * DEG, qd_ref[0], duration=study.duration,
                dt=study.dt, disturbance=disturbance_of(study, run.disturbance, sim.dof),
                plant_params=run.plant, torque_limit=limit)

    one(0)
    n = min(runs, study.runs)
    start, cpu = time.perf_counter(), time.process_time()
    for index in range(n):
        one(index)
    return n / (time.perf_counter() - start), (time.process_time() - cpu) / n


def _local(study: Study, out: Path) -> tuple[float, float, float]:
    """``(runs/s, CPU s/run of the workers, s to the first chunk stored)``."""
    start, children, first = time.perf_counter(), _children_cpu(), []

    def on_progress(done: int, total: int) -> None:
        if done and not first:
            first.append(time.perf_counter() - start)

    run_sweep(study, out, LocalEngine(), on_progress)
    return (study.runs / (time.perf_counter() - start),
            (_children_cpu() - children) / study.runs, first[0])


def _ray(study: Study, out: Path, folder: Path, address: str | None
         ) -> tuple[float, float, int]:
    """``(runs/s, CPU s/run of every Ray process, workers)`` on a fresh connection whose
    workers have run one task each (start-up excluded); the instance is closed after."""
    engine = RayEngine(address)
    try:
        engine.connect(folder)
        warm = replace(study, samples=max(1, engine.workers), vary=None, chunk=1)
        run_sweep(warm, out / "warm", engine)
        start, cpu = time.perf_counter(), _ray_cpu()
        run_sweep(study, out / "study", engine)
        return (study.runs / (time.perf_counter() - start), (_ray_cpu() - cpu) / study.runs,
                engine.workers)
    finally:
        engine.close()


def bench(study: Study | None = None, engines: tuple[str, ...] = ("local", "ray"),
          address: str | None = None, on_stage=None, rounds: int = ROUNDS) -> dict:
    """The rates [runs/s], CPU s/run and ratios (see the module docstring)."""
    study = study or load_study(BENCH_STUDY)
    say = on_stage or (lambda text: None)
    result: dict = {"study": study.name, "runs": study.runs, "cpus": available_cpus(),
                    "load_average": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory(prefix="kanegen-sweep-bench-") as tmp:
        folder, store = prepare(study, Path(tmp) / "probe")
        result["chunk"], result["chunks"] = store.chunk, len(store.ranges)
        say("single loop")
        result["single"], result["single_cpu_per_run"] = single_loop(study, folder,
                                                                     SINGLE_RUNS)
        say("batched, one process")
        run_chunk(study, folder, 0, 1)
        n = store.ranges[0][1]
        start, cpu = time.perf_counter(), time.process_time()
        run_chunk(study, folder, 0, n)
        result["batched"] = n / (time.perf_counter() - start)
        result["batched_cpu_per_run"] = (time.process_time() - cpu) / n
        locals_, rays = [], []
        for round_ in range(rounds):   # interleaved: the machine's load drifts
            if "local" in engines:
                say(f"local engine ({round_ + 1}/{rounds})")
                locals_.append(_local(study, Path(tmp) / f"local-{round_}"))
            if "ray" in engines:
                say(f"ray engine ({round_ + 1}/{rounds}, starting)")
                rays.append(_ray(study, Path(tmp) / f"ray-{round_}", folder, address))
        if rays:
            result["ray_runs"] = [r[0] for r in rays]
            result["ray"] = float(np.mean(result["ray_runs"]))
            result["ray_cpu_per_run"] = float(np.mean([r[1] for r in rays]))
            result["workers"] = rays[0][2]
        if locals_:
            result["local_runs"] = [r[0] for r in locals_]
            result["local"] = float(np.mean(result["local_runs"]))
            result["local_cpu_per_run"] = float(np.mean([r[1] for r in locals_]))
            result["local_first_chunk"] = float(np.mean([r[2] for r in locals_]))
            cores = result["cpus"]
            result["local_over_cores_single"] = result["local"] / (cores * result["single"])
            result["local_over_cores_batched"] = result["local"] / (cores * result["batched"])
        if "ray" in result and "local" in result:
            result["ray_overhead"] = result["local"] / result["ray"] - 1
            result["ray_cpu_overhead"] = result["ray_cpu_per_run"] / result[
                "local_cpu_per_run"] - 1
    result["load_average_after"] = os.getloadavg()[0]
    return result


def report(result: dict) -> list[str]:
    """The bench's result as lines of text, the goals beside the figures."""
    ms = 1e3
    lines = [f"{result['study']}: {result['runs']} runs in {result['chunks']} chunks of "
             f"{result['chunk']}, {result['cpus']} CPUs, load average "
             f"{result['load_average']:.2f} before, {result['load_average_after']:.2f} after "
             "(other processes share the CPUs)",
             f"single loop (Simulator.run, scalar kernel): {result['single']:.1f} runs/s, "
             f"{result['single_cpu_per_run'] * ms:.2f} CPU ms/run",
             f"batched, one process (run_chunk, SIMD kernel): {result['batched']:.1f} runs/s, "
             f"{result['batched_cpu_per_run'] * ms:.2f} CPU ms/run"]
    if "local" in result:
        runs = ", ".join(f"{r:.1f}" for r in result["local_runs"])
        lines.append(
            f"local: {result['local']:.1f} runs/s (runs: {runs}) = "
            f"{result['local_over_cores_single']:.2f} x cores x single loop (goal >= 0.8) = "
            f"{result['local_over_cores_batched']:.2f} x cores x batched; "
            f"{result['local_cpu_per_run'] * ms:.2f} CPU ms/run (start-up included) = "
            f"{result['local_cpu_per_run'] / result['batched_cpu_per_run']:.2f} x batched; "
            f"first chunk stored after {result['local_first_chunk']:.2f} s")
    if "ray" in result:
        runs = ", ".join(f"{r:.1f}" for r in result["ray_runs"])
        line = (f"ray ({result['workers']} CPUs): {result['ray']:.1f} runs/s (runs: {runs}), "
                f"{result['ray_cpu_per_run'] * ms:.2f} CPU ms/run in Ray's processes")
        if "ray_overhead" in result:
            line += (f"; overhead over local {result['ray_overhead']:+.1%} in wall time "
                     f"(goal <= 10 %), {result['ray_cpu_overhead']:+.1%} in CPU time")
        lines.append(line)
    return lines
