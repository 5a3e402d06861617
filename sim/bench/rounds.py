"""The statistic of a ratio on a busy machine: the median of per-round ratios.

Ours and the reference are timed in rounds, interleaved (:func:`interleave`): a round
times every backend once, in turn, so a slow phase of a shared machine falls on both
sides of a ratio alike. Each round gives one ratio ours / reference (per function, of
the thread's CPU time by default: time another process holds the core is not counted;
the wall-clock ratio beside it shows what that protects against). The figure reported
is the median of the rounds' ratios, with its spread: the min–max and the interquartile
range (quartiles by linear interpolation, as ``numpy.percentile``'s default).
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

from sim.bench.c_loop import LoopResult

#: The statistic of one round's repeats: the least disturbed one.
ROUND_STAT = min
#: The reference of each timing mode of ``kanegen bench``: Pinocchio's C++ loop for the
#: C loops, Pinocchio's Python binding for the calls from Python.
REFERENCES = {"c-loop": "pinocchio-cpp", "python-call": "pinocchio"}


@dataclass(frozen=True)
class RatioStat:
    """Median of per-round ratios ours / reference, with min, max and quartiles."""

    median: float
    low: float
    high: float
    q1: float
    q3: float
    rounds: int

    def as_dict(self) -> dict:
        return asdict(self)

    def spread(self) -> float:
        """The relative min–max spread, (high − low) / median."""
        return (self.high - self.low) / self.median

    def format(self) -> str:
        """``0.42 (0.40–0.45)``: the median and the min–max of the rounds (two
        decimals; two significant digits below 0.1: ``0.0031``)."""
        return f"{_figure(self.median)} ({_figure(self.low)}–{_figure(self.high)})"


def _figure(x: float) -> str:
    return f"{x:.2f}" if abs(x) >= 0.095 or x == 0 else f"{x:.2g}"


def ratio_stat(ratios: Sequence[float]) -> RatioStat:
    """The statistic of the per-round ``ratios`` (at least one)."""
    values = np.asarray(ratios, dtype=float)
    if values.size == 0:
        raise ValueError("no rounds")
    q1, q3 = np.percentile(values, [25.0, 75.0])
    return RatioStat(float(statistics.median(values.tolist())), float(values.min()),
                     float(values.max()), float(q1), float(q3), int(values.size))


def per_round_ratios(ours: Sequence[float], reference: Sequence[float]) -> list[float]:
    """Round by round, ``ours[k] / reference[k]`` (rounds paired, equal counts)."""
    if len(ours) != len(reference):
        raise ValueError(f"{len(ours)} rounds of ours against {len(reference)} of the reference")
    return [o / r for o, r in zip(ours, reference, strict=True)]


def interleave(runs: Mapping[str, Callable[[], dict[str, LoopResult]]], rounds: int
               ) -> dict[str, list[dict[str, LoopResult]]]:
    """Call every run once per round, in turn (the order reversed every other round, so
    neither side always goes first); returns, per run, its results round by round."""
    names = list(runs)
    out: dict[str, list[dict[str, LoopResult]]] = {name: [] for name in names}
    for k in range(rounds):
        for name in (names if k % 2 == 0 else names[::-1]):
            out[name].append(runs[name]())
    return out


def round_values(results: Sequence[dict[str, LoopResult]], function: str, clock: str
                 ) -> list[float]:
    """ns per call of ``function`` in each round (:data:`ROUND_STAT` of its repeats) by
    ``clock``, ``"cpu"`` or ``"wall"``."""
    return [ROUND_STAT(r[function].cpu_samples if clock == "cpu" else r[function].samples)
            for r in results]


def loop_ratio(ours: Sequence[dict[str, LoopResult]], reference: Sequence[dict[str, LoopResult]],
               function: str, clock: str = "cpu") -> RatioStat:
    """The statistic of ``function``'s ratio between two interleaved loops."""
    return ratio_stat(per_round_ratios(round_values(ours, function, clock),
                                       round_values(reference, function, clock)))


def pass_ratios(passes: Sequence[Sequence], reference: str = "pinocchio-cpp",
                mode: str = "c-loop") -> dict[tuple, dict[str, RatioStat]]:
    """Per (robot, function, backend) of ``mode`` at batch 1, the statistic of its
    per-pass ratio to ``reference``, by CPU time (``cpu_ns``) and wall clock
    (``median_ns``), from the interleaved passes of ``kanegen bench`` (records of
    :class:`sim.bench.runner.Record`, one repeat each; a pass where either side has no
    time is left out)."""
    pairs: dict[tuple, dict[str, list[float]]] = {}
    for records in passes:
        timed = {(r.robot, r.function, r.backend): r for r in records
                 if r.mode == mode and r.batch == 1 and r.median_ns is not None}
        for (robot, function, backend), r in timed.items():
            ref = timed.get((robot, function, reference))
            if backend == reference or ref is None or None in (r.cpu_ns, ref.cpu_ns):
                continue
            ratios = pairs.setdefault((robot, function, backend), {"cpu": [], "wall": []})
            ratios["cpu"].append(r.cpu_ns / ref.cpu_ns)
            ratios["wall"].append(r.median_ns / ref.median_ns)
    return {key: {clock: ratio_stat(values) for clock, values in ratios.items()}
            for key, ratios in pairs.items()}
