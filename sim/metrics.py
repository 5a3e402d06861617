"""Tracking-performance indices of the paper's Table 1, per joint.

- ``L2[e] = sqrt(1/T ∫_0^T |e|² dt)``, the mean tracking error (trapezoid rule);
- ``e_M = max_t |e(t)|``, the largest error;
- the settling time: the time after which |e| stays within a band (linearly
  interpolated between the samples where |e| last leaves it), ``None`` if |e| is
  outside the band at the end.

The functions work in whatever unit ``e`` is given; :func:`tracking_metrics` takes a
:class:`sim.simulate.Trajectory` and reports degrees, as the paper does.
"""

from __future__ import annotations

import math

import numpy as np

#: Default settling band [°].
DEFAULT_BAND = 0.01


def _columns(e: np.ndarray) -> np.ndarray:
    e = np.asarray(e, dtype=float)
    return e[:, None] if e.ndim == 1 else e


def l2_norm(t: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``sqrt(1/T ∫ |e|² dt)`` per column of ``e`` (samples along axis 0), trapezoid rule."""
    t = np.asarray(t, dtype=float)
    e = _columns(e)
    span = t[-1] - t[0]
    if not span > 0:
        raise ValueError("l2_norm: need at least two samples spanning a positive time")
    return np.sqrt(np.trapezoid(e**2, t, axis=0) / span)


def max_error(e: np.ndarray) -> np.ndarray:
    """``max_t |e(t)|`` per column."""
    return np.max(np.abs(_columns(e)), axis=0)


def settling_time(t: np.ndarray, e: np.ndarray, band: float = DEFAULT_BAND) -> float | None:
    """The time after which ``|e| <= band`` holds to the end, for one signal.

    ``t[0]`` if |e| never leaves the band; ``None`` if it is outside at the last
    sample. Otherwise the crossing of ``|e| = band`` between the last sample outside
    and the next one, linearly interpolated.
    """
    t = np.asarray(t, dtype=float)
    a = np.abs(np.asarray(e, dtype=float))
    if a.shape != t.shape:
        raise ValueError(f"settling_time: e has shape {a.shape}, t has {t.shape}")
    if not band >= 0:
        raise ValueError(f"settling_time: band must be >= 0, got {band}")
    outside = np.flatnonzero(~(a <= band))          # NaN counts as outside
    if outside.size == 0:
        return float(t[0])
    k = int(outside[-1])
    if k == len(t) - 1:
        return None
    a0, a1 = a[k], a[k + 1]
    frac = 1.0 if not math.isfinite(a0) else (a0 - band) / (a0 - a1)
    return float(t[k] + frac * (t[k + 1] - t[k]))


def tracking_metrics(trajectory, band_deg: float = DEFAULT_BAND,
                     joints: list[str] | None = None) -> dict[str, dict[str, float | None]]:
    """Per joint ``{"l2": °, "max": °, "settling": s or None}`` of a trajectory.

    ``joints`` names the columns (default ``joint1``, ``joint2``, ...).
    """
    deg = trajectory.degrees()
    e = deg.error
    names = joints or [f"joint{i + 1}" for i in range(e.shape[1])]
    l2, peak = l2_norm(deg.t, e), max_error(e)
    return {name: {"l2": float(l2[i]), "max": float(peak[i]),
                   "settling": settling_time(deg.t, e[:, i], band_deg)}
            for i, name in enumerate(names)}
