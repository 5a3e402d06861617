"""kanegen's jax and torch modules against adam's KinDynComputations: call and compile times.

usage: python -m sim.bench.adam [--robot panda --robot solo12] [--function NAME ...]
       [--batch 1 --batch 1000] [--framework jax --framework torch
       --framework torch-compile] [--rounds R]
       [--root DIR] [--markdown FILE] [--json FILE]

For each robot (panda: fixed base; solo12: floating), function (M, h = C v + G, G, the
frame Jacobian, q̈; :data:`sim.bench.adam_models.FUNCTIONS`), framework and number of
states (one, or a batch of 1000), in float64 on the CPU:

- jax: kanegen's ``jax.jit(f)`` (the generated functions broadcast over a batch axis)
  against adam's ``jax.jit(f)`` for one state and ``jax.jit(jax.vmap(f))`` for a batch
  (adam's documented idiom); each compiled ahead, ``jax.jit(f).lower(*args).compile()``
  after ``jax.clear_caches()``, and that trace + compile time reported;
- torch: kanegen's eager functions against adam's pytorch ``KinDynComputations`` (which
  takes a batch too), eager;
- torch-compile: the same two, each under ``torch.compile`` (Inductor, shapes static,
  after ``torch._dynamo.reset()``, in a fresh Inductor cache); the first call's time is
  reported as the compile time.

The two sides take their own inputs (:class:`sim.bench.adam_models.States`: kanegen's
q, v, τ; adam's base transform, joint positions and velocities), converted once before
timing; every pair of outputs is checked first (relative 1e-9). panda's q̈ on adam's
side is ``solve(M, τ - h)`` of its M and h (adam has no fixed-base forward dynamics).

Timing: the two sides alternate in interleaved rounds (:func:`sim.bench.rounds.interleave`:
the order reversed every other round); in each round a side's figure is the least of
``repeats`` repeats of enough calls to last ``target_ms``. Reported per row: the median
over the rounds of each side's time per call (of the whole batch) and the median of the
per-round ratios kanegen / adam with its min–max (:func:`sim.bench.rounds.ratio_stat`),
by the wall clock (JAX runs its executables on threads of its own: the calling thread's
CPU time would miss them). :func:`main` pins one thread (``XLA_FLAGS`` before jax is
imported, ``torch.set_num_threads(1)``). The header names the machine
(:mod:`sim.bench.host`, with the load at the start and at the end) and the versions.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from sim.atomic import atomic_write_text
from sim.bench import host
from sim.bench.adam_models import (
    FRAMES,
    FUNCTIONS,
    INPUTS,
    Pair,
    draw_states,
    kanegen_rows,
    make_pair,
)
from sim.bench.c_loop import LoopResult
from sim.bench.rounds import RatioStat, interleave, loop_ratio, round_values
from sim.bench.timing import time_batch

ROBOTS = tuple(FRAMES)
FRAMEWORKS = ("jax", "torch", "torch-compile")
BATCHES = (1, 1000)
ROUNDS = 7
REPEATS = 3
TARGET_MS = 20.0
SEED = 20261224
#: Largest relative difference of adam's outputs to kanegen's (max(1, |ours|)).
TOLERANCE = 1e-9
#: Recompilations torch.compile allows a function (its default: 8).
RECOMPILES = 64
#: XLA's CPU Eigen kernels on one thread (set before jax is first imported).
XLA_ONE_THREAD = "--xla_cpu_multi_thread_eigen=false"


@dataclass(frozen=True)
class Row:
    """One (robot, function, framework, states) comparison: medians over the rounds of
    ns per call (the whole batch), the per-round ratio's statistic and, for jax, the
    trace + compile time of each side [s] (torch-compile: the first call's)."""

    robot: str
    function: str
    framework: str
    states: int
    kanegen_ns: float
    adam_ns: float
    ratio: RatioStat
    kanegen_compile_s: float | None
    adam_compile_s: float | None

    def as_dict(self) -> dict:
        return asdict(self)


def _jax_side(f: Callable, args: Sequence[np.ndarray], vmapped: bool
              ) -> tuple[Callable[[], object], float]:
    """(a call of the compiled ``f`` on ``args``, its trace + compile time [s])."""
    import jax
    import jax.numpy as jnp

    args = [jnp.asarray(a) for a in args]
    jax.clear_caches()
    start = time.perf_counter()
    compiled = jax.jit(jax.vmap(f) if vmapped else f).lower(*args).compile()
    seconds = time.perf_counter() - start
    return (lambda: compiled(*args).block_until_ready()), seconds


def _torch_side(f: Callable, args: Sequence[np.ndarray]) -> Callable[[], object]:
    """A call of the eager ``f`` on ``args`` as CPU tensors (float64, as the arrays)."""
    import torch

    tensors = [torch.as_tensor(a) for a in args]
    return lambda: f(*tensors)


def _torch_compiled_side(f: Callable, args: Sequence[np.ndarray]
                         ) -> tuple[Callable[[], object], float]:
    """(a call of ``torch.compile(f)`` on ``args`` as CPU tensors, its first call's
    time [s]: Dynamo's trace and Inductor's code generation and C++ build, in a fresh
    cache, ``torch._inductor.utils.fresh_cache``). Dynamo may recompile a function
    :data:`RECOMPILES` times (adam's spatial algebra calls one ``matmul`` on several
    ranks: at the default 8 the rest of it runs eager)."""
    import torch
    from torch._inductor.utils import fresh_cache

    torch._dynamo.reset()
    torch._dynamo.config.recompile_limit = RECOMPILES
    torch._dynamo.config.accumulated_recompile_limit = max(
        torch._dynamo.config.accumulated_recompile_limit, 8 * RECOMPILES)
    call = _torch_side(torch.compile(f, dynamic=False), args)
    with fresh_cache():
        start = time.perf_counter()
        call()
        seconds = time.perf_counter() - start
    return call, seconds


def _check(pair: Pair, function: str, framework: str, states: int, ours: object,
           theirs: object) -> None:
    """Raise unless adam's output equals kanegen's (its Jacobian's rows reordered) to
    :data:`TOLERANCE` relative to max(1, kanegen's largest entry)."""
    ours = np.asarray(ours)
    theirs = np.asarray(theirs)
    if function == "jacobian":
        theirs = kanegen_rows(theirs)
    scale = max(1.0, float(np.abs(ours).max(initial=0.0)))
    error = float(np.abs(ours - theirs).max(initial=0.0)) if ours.shape == theirs.shape else np.inf
    if not error <= TOLERANCE * scale:
        raise RuntimeError(f"{pair.robot} {function} ({framework}, {states} states): adam "
                           f"differs from kanegen by {error:.3g} (> {TOLERANCE:g} x {scale:.3g})")


def _timing(call: Callable[[], object], name: str, repeats: int, target_ns: float
            ) -> Callable[[], dict[str, LoopResult]]:
    """One round of ``call``: ``repeats`` repeats of ``target_ns`` each, as the
    :class:`LoopResult` of ``name`` that :func:`sim.bench.rounds.interleave` collects."""
    def run() -> dict[str, LoopResult]:
        t = time_batch(call, (), 1, repeats, target_ns)
        return {name: LoopResult(t.samples, t.calls, np.zeros(0), t.cpu_samples)}

    return run


def compare(pair: Pair, function: str, framework: str, states: int, rng: np.random.Generator,
            rounds: int, repeats: int, target_ms: float) -> Row:
    """One row: both sides prepared, checked, then timed in interleaved rounds."""
    batch = () if states == 1 else (states,)
    drawn = draw_states(rng, pair.dof, pair.floating, batch)
    ours_f = pair.kanegen_function(framework, function)
    theirs_f = pair.adam_function(framework, function)
    ours_in, theirs_in = drawn.kanegen(function), pair.adam_inputs(function, drawn)
    compile_ours = compile_theirs = None
    if framework == "jax":
        ours, compile_ours = _jax_side(ours_f, ours_in, vmapped=False)
        theirs, compile_theirs = _jax_side(theirs_f, theirs_in, vmapped=bool(batch))
    elif framework == "torch-compile":
        ours, compile_ours = _torch_compiled_side(ours_f, ours_in)
        theirs, compile_theirs = _torch_compiled_side(theirs_f, theirs_in)
    else:
        ours, theirs = _torch_side(ours_f, ours_in), _torch_side(theirs_f, theirs_in)
    _check(pair, function, framework, states, ours(), theirs())
    target_ns = target_ms * 1e6
    results = interleave({"kanegen": _timing(ours, function, repeats, target_ns),
                          "adam": _timing(theirs, function, repeats, target_ns)}, rounds)
    return Row(pair.robot, function, framework, states,
               statistics.median(round_values(results["kanegen"], function, "wall")),
               statistics.median(round_values(results["adam"], function, "wall")),
               loop_ratio(results["kanegen"], results["adam"], function, clock="wall"),
               compile_ours, compile_theirs)


def run(root: Path, robots: Sequence[str] = ROBOTS, functions: Sequence[str] = FUNCTIONS,
        batches: Sequence[int] = BATCHES, frameworks: Sequence[str] = FRAMEWORKS,
        rounds: int = ROUNDS, repeats: int = REPEATS, target_ms: float = TARGET_MS,
        seed: int = SEED, progress: Callable[[Row], None] | None = None) -> list[Row]:
    """Every row, robot by robot (its modules generated into ``root`` if absent). Switches
    JAX to float64 (``jax_enable_x64``), which the comparison is in."""
    import jax

    jax.config.update("jax_enable_x64", True)
    unknown = sorted(set(functions) - set(INPUTS))
    if unknown:
        raise ValueError(f"unknown function(s) {', '.join(unknown)}: choose from "
                         f"{', '.join(INPUTS)}")
    rng = np.random.default_rng(seed)
    rows = []
    for robot in robots:
        pair = make_pair(root, robot)
        for function in functions:
            if function == "center_of_mass" and not pair.floating:
                continue
            for framework in frameworks:
                for states in batches:
                    row = compare(pair, function, framework, states, rng, rounds, repeats,
                                  target_ms)
                    rows.append(row)
                    if progress is not None:
                        progress(row)
    return rows


def _time(ns: float) -> str:
    if ns >= 1e6:
        return f"{ns / 1e6:.2f} ms"
    return f"{ns / 1e3:.1f} µs" if ns >= 1e3 else f"{ns:.0f} ns"


def _seconds(s: float | None) -> str:
    return "" if s is None else f"{s:.2f} s"


def markdown(rows: Sequence[Row]) -> str:
    """The rows as a Markdown table (times per call of the whole batch)."""
    lines = ["| robot | function | framework | states | kanegen | adam | kanegen / adam "
             "(median, min–max) | compile kanegen | compile adam |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.robot} | {r.function} | {r.framework} | {r.states} | "
                     f"{_time(r.kanegen_ns)} | {_time(r.adam_ns)} | {r.ratio.format()} | "
                     f"{_seconds(r.kanegen_compile_s)} | {_seconds(r.adam_compile_s)} |")
    return "\n".join(lines) + "\n"


def versions() -> str:
    """jax, jaxlib, torch and adam-robotics versions, one line."""
    from importlib.metadata import version

    return ", ".join(f"{name} {version(name)}"
                     for name in ("jax", "jaxlib", "torch", "adam-robotics"))


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m sim.bench.adam",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--robot", action="append", choices=ROBOTS)
    parser.add_argument("--function", action="append", choices=tuple(INPUTS))
    parser.add_argument("--batch", action="append", type=int)
    parser.add_argument("--framework", action="append", choices=FRAMEWORKS)
    parser.add_argument("--rounds", type=int, default=ROUNDS)
    parser.add_argument("--repeats", type=int, default=REPEATS)
    parser.add_argument("--target-ms", type=float, default=TARGET_MS)
    parser.add_argument("--root", type=Path, help="where the robots' jax and torch modules "
                        "are generated (reused if there); default a temporary folder")
    parser.add_argument("--markdown", type=Path)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    if any(b < 1 for b in args.batch or ()):
        parser.error("--batch takes a number of states >= 1")
    os.environ.setdefault("XLA_FLAGS", XLA_ONE_THREAD)   # before jax is first imported
    import torch

    torch.set_num_threads(1)
    machine = host.host()
    header = f"{machine.line()}\n{versions()}; float64, CPU, one thread; {args.rounds} rounds"
    print(header, flush=True)
    with tempfile.TemporaryDirectory(prefix="adam-bench-") as tmp:
        rows = run(args.root or Path(tmp), args.robot or ROBOTS, args.function or FUNCTIONS,
                   args.batch or BATCHES, args.framework or FRAMEWORKS, args.rounds,
                   args.repeats, args.target_ms,
                   progress=lambda r: print(markdown([r]).splitlines()[-1], flush=True))
    one, five, fifteen = host.load()
    header += f"\nload at the end {one:.2f} {five:.2f} {fifteen:.2f}"
    table = markdown(rows)
    print(f"{header}\n\n{table}")
    if args.markdown:
        atomic_write_text(args.markdown, f"{header}\n\n{table}")
    if args.json:
        atomic_write_text(args.json, json.dumps({"host": machine.as_dict(),
                                                 "load_at_the_end": [one, five, fifteen],
                                                 "versions": versions(),
                                                 "rows": [r.as_dict() for r in rows]}, indent=1))


if __name__ == "__main__":
    main()
