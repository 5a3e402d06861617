"""Timing of Python callables: warm-up, calibration, repeats, nanoseconds per state.

``python-call`` times one state per call, cycling over the pool of states, in a plain
``for`` loop with tuple unpacking (the loop costs some 10-20 ns per call, included);
``python-batch`` times whole-batch calls and divides by the batch size. Each repeat is
timed by the wall clock (``perf_counter_ns``) and by the calling thread's CPU time
(``thread_time_ns``: time another process holds the core is not counted; nor is the work
of other threads, so a threaded batch is read by the wall clock). The garbage collector is
off while timing.
"""

from __future__ import annotations

import gc
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Nanoseconds per evaluated state over ``len(samples)`` repeats: wall clock
    (``samples``) and the calling thread's CPU time (``cpu_samples``)."""

    samples: tuple[float, ...]
    calls: int                  # calls per repeat
    cpu_samples: tuple[float, ...] = ()

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    @property
    def cpu_median(self) -> float | None:
        return statistics.median(self.cpu_samples) if self.cpu_samples else None

    @property
    def min(self) -> float:
        return min(self.samples)

    @property
    def max(self) -> float:
        return max(self.samples)


def _loop1(fn, seq):
    for (a,) in seq:
        fn(a)


def _loop2(fn, seq):
    for a, b in seq:
        fn(a, b)


def _loop3(fn, seq):
    for a, b, c in seq:
        fn(a, b, c)


def _loop4(fn, seq):
    for a, b, c, d in seq:
        fn(a, b, c, d)


def _loop_any(fn, seq):
    for args in seq:
        fn(*args)


_LOOPS = {1: _loop1, 2: _loop2, 3: _loop3, 4: _loop4}


def _elapsed(run: Callable[[], None]) -> float:
    start = time.perf_counter_ns()
    run()
    return float(time.perf_counter_ns() - start)


def _measure(run: Callable[[], None], per_run: int, repeats: int, target_ns: float,
             warmup: int = 2) -> Timing:
    """Repeat ``run`` (``per_run`` states each) enough times to last ``target_ns`` a repeat."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        for _ in range(warmup):
            run()
        one = max(_elapsed(run), 1.0)
        loops = max(1, int(target_ns / one))
        samples, cpu = [], []
        for _ in range(repeats):
            cpu_start, start = time.thread_time_ns(), time.perf_counter_ns()
            for _ in range(loops):
                run()
            samples.append((time.perf_counter_ns() - start) / (loops * per_run))
            cpu.append((time.thread_time_ns() - cpu_start) / (loops * per_run))
    finally:
        if enabled:
            gc.enable()
    return Timing(tuple(samples), loops * per_run, tuple(cpu))


def time_call(fn: Callable, states: Sequence[tuple], repeats: int, target_ns: float) -> Timing:
    """ns per call of ``fn(*state)``, cycling over ``states`` (tuples of arguments)."""
    states = [tuple(s) for s in states]
    loop = _LOOPS.get(len(states[0]), _loop_any)
    single = max(_elapsed(lambda: fn(*states[0])), 1.0)
    # few states per run for slow functions, the whole pool for fast ones
    count = int(min(len(states), max(1, target_ns / (4 * single))))
    seq = states[:count]
    return _measure(lambda: loop(fn, seq), len(seq), repeats, target_ns)


def time_batch(fn: Callable, args: Sequence, batch: int, repeats: int,
               target_ns: float) -> Timing:
    """ns per state of ``fn(*args)`` whose arguments carry ``batch`` states."""
    return _measure(lambda: fn(*args), batch, repeats, target_ns, warmup=1)
