"""What each run of a study is: its controller, gains and draws, from the run index alone.

Run index r = (g · samples + s) · C + c, with g the gain point, s the sample (the draw of
plant parameters, initial offset, disturbance and payload) and c the controller. Every
controller runs on the same draw, and every gain point on the same samples (common random
numbers: differences between laws or gains are not sampling noise).

Gain points are spaced evenly in the gain, or in its logarithm with ``log = true``.

Determinism. The gain points come from the generator ``default_rng([seed, 1])`` (random;
Latin hypercube through :class:`scipy.stats.qmc.LatinHypercube`; a grid needs none). Sample
s draws each quantity from its own generator ``default_rng([seed, 0, s, crc32(name)])``, so
a run's values depend on (seed, s, name) only: not on the chunking, the engine or the
order in which chunks run, and adding a quantity to a study leaves the others' draws alone.
"""

from __future__ import annotations

import itertools
import zlib
from dataclasses import dataclass

import numpy as np

from sim.sweep.study import Spread, Study


@dataclass(frozen=True)
class Run:
    """One closed-loop run: indices, the varied gains, and the plant/initial/disturbance draw.

    ``plant`` is the plant's full parameter vector; ``offset`` [°] per joint (q(0) =
    q_d(0) − offset); ``disturbance`` the amplitude A [N m]; ``payload`` [kg].
    """

    index: int
    controller: str
    gain_point: int
    sample: int
    gains: dict[str, float]
    plant: np.ndarray
    deviations: dict[str, float]
    offset: np.ndarray
    disturbance: float
    payload: float


def draw(spread: Spread | None, rng: np.random.Generator, size: int | None = None):
    """One value (or ``size`` values) of ``spread``; 0 when there is none."""
    if spread is None:
        return 0.0 if size is None else np.zeros(size)
    if spread.distribution == "list":
        values = np.asarray(spread.values)
        return values[rng.integers(len(values), size=size)]
    if spread.distribution == "normal":
        return spread.center + spread.spread * rng.standard_normal(size)
    return spread.center + spread.spread * rng.uniform(-1.0, 1.0, size)


def _rng(study: Study, sample: int, name: str) -> np.random.Generator:
    return np.random.default_rng([study.seed, 0, sample, zlib.crc32(name.encode())])


def gain_points(study: Study) -> tuple[tuple[str, ...], np.ndarray]:
    """The varied axes' names and their values at every gain point, (G, d): ``c`` for a
    gain on every joint, ``c[j]`` for joint j's (0-based) with per-joint ranges."""
    if study.vary is None:
        return (), np.zeros((1, 0))
    axes = study.vary.axes
    names = tuple(name if j is None else f"{name}[{j}]" for name, j, _, _ in axes)
    low = np.array([axis[2] for axis in axes])
    high = np.array([axis[3] for axis in axes])
    if study.vary.log:
        low, high = np.log(low), np.log(high)
    n, d = study.vary.points, len(names)
    if study.vary.method == "grid":
        axes = [np.linspace(lo, hi, n) for lo, hi in zip(low, high, strict=True)]
        values = np.array(list(itertools.product(*axes))).reshape(-1, d)
    else:
        rng = np.random.default_rng([study.seed, 1])
        if study.vary.method == "lhs":
            from scipy.stats import qmc

            unit = qmc.LatinHypercube(d=d, rng=rng).random(n)
        else:
            unit = rng.uniform(size=(n, d))
        values = low + unit * (high - low)
    return names, np.exp(values) if study.vary.log else values


def sample_of(study: Study, sample: int, names: list[str], nominal: np.ndarray,
              dof: int) -> tuple[np.ndarray, dict[str, float], np.ndarray, float, float]:
    """Draw ``sample``: ``(plant, deviations, offset, disturbance, payload)`` (see
    :class:`Run`), shared by every controller and gain point."""
    plant = np.array(nominal, dtype=float)
    deviations = {}
    for name in sorted(study.parameters):
        delta = float(draw(study.parameters[name], _rng(study, sample, f"parameters.{name}")))
        deviations[name] = delta
        plant[names.index(name)] *= 1.0 + delta
    payload = float(draw(study.payload, _rng(study, sample, "payload")))
    if study.payload_parameter is not None:
        plant[names.index(study.payload_parameter)] += payload
    offset = np.asarray(draw(study.offset, _rng(study, sample, "initial.offset"), dof),
                        dtype=float)
    amplitude = float(draw(study.disturbance, _rng(study, sample, "disturbance.amplitude")))
    return plant, deviations, offset, amplitude, payload


def run_of(study: Study, index: int, names: list[str], nominal: np.ndarray, dof: int,
           points: tuple[tuple[str, ...], np.ndarray] | None = None,
           samples: dict[int, tuple] | None = None) -> Run:
    """Run ``index`` of ``study`` on a robot with parameters ``names`` (defaults ``nominal``);
    ``points`` is :func:`gain_points` of the study, computed here when not given;
    ``samples`` caches :func:`sample_of` by sample (the draws of the runs that share it)."""
    if not 0 <= index < study.runs:
        raise IndexError(f"run {index} outside 0..{study.runs - 1}")
    c = index % len(study.controllers)
    s = (index // len(study.controllers)) % study.samples
    g = index // (len(study.controllers) * study.samples)
    gain_names, values = points or gain_points(study)
    if samples is None:
        samples = {}
    if s not in samples:
        samples[s] = sample_of(study, s, names, nominal, dof)
    plant, deviations, offset, amplitude, payload = samples[s]
    return Run(index, study.controllers[c], g, s, point_gains(study, gain_names, values[g], dof),
               plant, deviations, offset, amplitude, payload)


def point_gains(study: Study, names: tuple[str, ...], values: np.ndarray,
                dof: int) -> dict[str, float | tuple[float, ...]]:
    """The :class:`codegen.gains.Gains` fields of one gain point: a float for a gain on
    every joint; for per-joint axes ``c[j]``, the base gain per joint with those joints
    replaced."""
    gains: dict[str, float | list[float]] = {}
    base = study.base_gains()
    for label, x in zip(names, values, strict=True):
        name, _, joint = label.partition("[")
        if not joint:
            gains[name] = float(x)
            continue
        if name not in gains:
            gains[name] = [float(b) for b in np.broadcast_to(
                np.asarray(getattr(base, name), dtype=float), (dof,))]
        gains[name][int(joint[:-1])] = float(x)
    return {n: tuple(x) if isinstance(x, list) else x for n, x in gains.items()}
