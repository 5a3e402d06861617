"""SIMD lanes: batched evaluation and batched closed-loop simulation against scalar code.

``python -m sim.bench.lanes --evaluate --robot panda --states 100000`` times every
function of a package on N distinct random states three ways, in one process and
interleaved: the scalar build (``simd=False``, one thread), the SIMD build on one thread
(CPU time of the calling thread) and on every CPU (wall time), and prints ns per state,
the ratios to the scalar build (the median of the rounds' ratios, with their min–max)
and the SIMD evaluations per second per core. Each call
writes its N outputs (one ``out=``), the scalar build's too: the issue's comparison.
On a quiet machine, the two-core goals in wall time (scalar build on one thread,
SIMD on one and on two threads, all wall clock):
``python -m sim.bench.lanes --evaluate --functions goals --threads 2 --wall``.
``--against FOLDER`` adds another build of the robot's package (e.g. a checkout of an
older revision's ``generated/panda``) on one thread to the same interleaved rounds: an
A/B of two revisions in one process. ``--out-offset BYTES`` places ``out`` that many
bytes past a 64-byte line (default: where numpy puts it, usually 16 bytes past one).

Batched closed-loop simulation cost: ``Simulator.run_batch`` against the scalar kernel.

``python -m sim.bench.lanes --robot panda --loops 1024 --duration 1`` times K closed
loops of one law (different initial states) batched in SIMD lanes on one thread
(``run_batch(threads=1)``), on every CPU (``threads=None``), and the scalar kernel
(``Simulator.run``) on a sample of the same loops, and prints the cost per loop-step
(ns) and the ratios batched / scalar. The scalar figure is the mean over
``--scalar-loops`` runs (the loops are alike in cost), so a full K = 1024, 1 s run
costs K·N lane-steps once per batched mode, not K scalar runs. One-thread figures are
CPU time of the calling thread (``time.thread_time``: on a shared machine, time the
process spent preempted is not counted), the threaded one wall time. Both print the
machine first: CPU model, vector width and load (:func:`sim.bench.host.header`).
"""

from __future__ import annotations

import argparse
import functools
import time
from dataclasses import dataclass

import numpy as np

from codegen.emit.functions import FUNCTION_NAMES
from codegen.gains import Gains
from sim.batch import default_threads
from sim.bench.host import header
from sim.bench.rounds import per_round_ratios, ratio_stat
from sim.simulate import Simulator

#: FNTSM gains for the 7-joint arms (boundary layer: the loops stay smooth).
GAINS = Gains(c=5.0, beta=1.0, k=20.0, phi=0.05, switching="sat")


@dataclass(frozen=True)
class LaneCost:
    """ns per loop-step: batched on one thread, on ``threads`` threads, scalar kernel."""

    loops: int
    steps: int
    threads: int
    simd_width: int
    batch_one: float
    batch_threads: float
    scalar: float

    def lines(self) -> list[str]:
        return [f"K = {self.loops} loops x {self.steps} steps, W = {self.simd_width}",
                f"run_batch, 1 thread:    {self.batch_one:8.0f} ns/loop-step "
                f"({self.batch_one / self.scalar:.3f} x scalar)",
                f"run_batch, {self.threads} threads:   {self.batch_threads:8.0f} ns/loop-step "
                f"({self.batch_threads / self.scalar:.3f} x scalar)",
                f"scalar kernel (run):    {self.scalar:8.0f} ns/loop-step"]


def sine_reference(n: int):
    """q_ref = 0.3 sin t on every joint, with its derivatives."""
    def reference(t: np.ndarray):
        s, c = np.sin(t)[:, None], np.cos(t)[:, None]
        ones = np.ones((1, n))
        return 0.3 * s * ones, 0.3 * c * ones, -0.3 * s * ones
    return reference


def measure(robot: str = "panda", loops: int = 1024, duration: float = 1.0, dt: float = 1e-4,
            law: str = "fntsm", scalar_loops: int = 8, seed: int = 0) -> LaneCost:
    """Time the three ways once each (after one warm-up run of each); see the module."""
    sim = Simulator(robot)
    n, steps = sim.dof, round(duration / dt)
    reference = sine_reference(n)
    q0 = np.random.default_rng(seed).normal(0.0, 0.1, (loops, n))
    qd0 = np.zeros(n)
    options = dict(duration=duration, dt=dt, record_every=None)

    def batched(threads: int) -> float:
        clock = time.thread_time if threads == 1 else time.perf_counter
        start = clock()
        sim.run_batch(law, GAINS, reference, q0, qd0, threads=threads, **options)
        return (clock() - start) / (loops * steps) * 1e9

    sim.run_batch(law, GAINS, reference, q0[:1], qd0, duration=10 * dt, dt=dt)
    one = batched(1)
    threads = default_threads()
    many = batched(threads)
    sample = min(scalar_loops, loops)
    start = time.thread_time()
    for k in range(sample):
        sim.run(law, GAINS, reference, q0[k], qd0, duration=duration, dt=dt)
    scalar = (time.thread_time() - start) / (sample * steps) * 1e9
    return LaneCost(loops, steps, threads, sim.simd_width, one, many, scalar)


#: The functions of the issue's goals (M, C, G, τ, q̈) and h: the rigid-arm dynamics set.
GOAL_FUNCTIONS = FUNCTION_NAMES


def line_offset_empty(shape: tuple[int, ...], offset: int | None) -> np.ndarray:
    """An uninitialised float64 array ``offset`` bytes (a multiple of 8) past a 64-byte
    line, or ``np.empty(shape)`` for ``None``."""
    if offset is None:
        return np.empty(shape)
    if offset % 8 or not 0 <= offset < 64:
        raise ValueError(f"--out-offset {offset}: give a multiple of 8 in [0, 64)")
    size = int(np.prod(shape))
    buffer = np.empty(size + 8)
    start = ((-buffer.ctypes.data) % 64 + offset) % 64 // 8
    return buffer[start:start + size].reshape(shape)


def _round_ratio(times: dict[str, list[float]], name: str, to: str = "scalar") -> str:
    """The median of the rounds' ratios ``name`` / ``to``, with their min–max."""
    return ratio_stat(per_round_ratios(times[name], times[to])).format()


def evaluation(robot: str = "panda", states: int = 100_000, repeats: int = 5,
               seed: int = 1, functions: tuple[str, ...] | None = None,
               threads: int | None = None, wall: bool = False,
               against: str | None = None, out_offset: int | None = None) -> list[str]:
    """Lines of the ``--evaluate`` table (see the module).

    Every call writes its N outputs into one preallocated ``out=`` (N distinct states in
    and out, the transposition to and from lanes inside the call), the scalar build's
    as well. ``threads`` (default: every CPU) is the threaded mode's count; ``wall``
    times every mode by the wall clock (a quiet machine) instead of the one-thread modes
    by CPU time. ``against``: the folder of another build of the package, timed on one
    thread like the SIMD build (its ns per state and its ratio to this one, B/A);
    ``out_offset``: ``out``'s bytes past a 64-byte line (:func:`line_offset_empty`).
    ns per state are the best of ``repeats`` interleaved rounds; ratios the median of
    the rounds' ratios with their min–max (:mod:`sim.bench.rounds`).
    """
    import importlib
    from pathlib import Path

    from sim.loader import build_extension, imported_extension, read_manifest

    package = importlib.import_module(f"generated.{robot}").PACKAGE
    simd = package.c
    scalar = build_extension(package.folder, imported_extension(package.manifest), simd=False)
    other = (build_extension(Path(against), imported_extension(read_manifest(Path(against))))
             if against else None)
    rng = np.random.default_rng(seed)
    threads = threads or default_threads()
    one_clock = time.perf_counter if wall else time.thread_time
    lines = [f"{robot}, N = {states:,}, W = {simd.SIMD_WIDTH}, threads = {threads}"
             + ("" if out_offset is None else f", out {out_offset} bytes past a line")
             + " (ns per "
             f"state; one thread: {'wall' if wall else 'CPU'} time; threads: wall, and CPU "
             "of all threads)"]
    for f in package.manifest.functions:
        if "gains" in f.input_names or (functions and f.name not in functions):
            continue
        args = [rng.uniform(-2, 2, (states, a.size)) for a in f.inputs if a.name != "p"]
        if not args:   # no state input (standard_parameters): nothing to batch
            continue
        outs = tuple(line_offset_empty((states, *o.shape), out_offset) for o in f.outputs)
        out = outs[0] if len(outs) == 1 else outs
        times: dict[str, list[float]] = {"cpu": []}
        modes = [("scalar", getattr(scalar, f.name), {"threads": 1}, one_clock),
                 ("simd", getattr(simd, f.name), {"threads": 1}, one_clock),
                 ("threads", getattr(simd, f.name), {"threads": threads}, None)]
        if other is not None:
            modes.insert(1, ("against", getattr(other, f.name), {"threads": 1}, one_clock))
        for _ in range(repeats):
            for name, fn, kw, clock in modes:
                start, cpu = (clock or time.perf_counter)(), time.process_time()
                fn(*args, out=out, **kw)
                times.setdefault(name, []).append(((clock or time.perf_counter)() - start)
                                                  / states * 1e9)
                if clock is None:   # CPU time of all threads: the split's overhead
                    times["cpu"].append((time.process_time() - cpu) / states * 1e9)
        best = {name: min(values) for name, values in times.items()}
        ratio = functools.partial(_round_ratio, times)
        lines.append(f"{f.name:18s} scalar {best['scalar']:7.1f}  simd {best['simd']:7.1f} "
                     f"({ratio('simd')})  threads {best['threads']:7.1f} "
                     f"({ratio('threads')}, CPU {best['cpu']:.1f})  "
                     f"{1e3 / best['simd']:.2f} M states/s/core"
                     + (f"  against {best['against']:7.1f} ({ratio('against')}"
                        f", this / against {ratio('simd', 'against')})"
                        if other is not None else ""))
    return lines


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--loops", type=int, default=1024)
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--dt", type=float, default=1e-4)
    parser.add_argument("--law", default="fntsm", choices=("ntsm", "fntsm"))
    parser.add_argument("--scalar-loops", type=int, default=8)
    parser.add_argument("--evaluate", action="store_true",
                        help="time the functions on --states states instead")
    parser.add_argument("--states", type=int, default=100_000)
    parser.add_argument("--functions", default=None,
                        help="comma-separated functions to --evaluate (default: all; "
                             "'goals': M, C, G, h, tau, qdd)")
    parser.add_argument("--threads", type=int, default=None,
                        help="threads of the threaded mode (default: every CPU)")
    parser.add_argument("--wall", action="store_true",
                        help="--evaluate: time the one-thread modes by the wall clock too "
                             "(a quiet machine)")
    parser.add_argument("--against", default=None, metavar="FOLDER",
                        help="--evaluate: also time the build of this package folder (one "
                             "thread), interleaved: an A/B of two revisions")
    parser.add_argument("--out-offset", type=int, default=None, metavar="BYTES",
                        help="--evaluate: out this many bytes past a 64-byte line "
                             "(default: numpy's placement)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    if args.out_offset is not None and (args.out_offset % 8 or not 0 <= args.out_offset < 64):
        parser.error(f"--out-offset {args.out_offset}: give a multiple of 8 in [0, 64)")
    print(header())
    if args.evaluate:
        functions = (GOAL_FUNCTIONS if args.functions == "goals" else
                     tuple(args.functions.split(",")) if args.functions else None)
        print("\n".join(evaluation(args.robot, args.states, args.repeats,
                                   functions=functions, threads=args.threads,
                                   wall=args.wall, against=args.against,
                                   out_offset=args.out_offset)))
        return
    cost = measure(args.robot, args.loops, args.duration, args.dt, args.law, args.scalar_loops)
    print("\n".join(cost.lines()))


if __name__ == "__main__":
    main()
