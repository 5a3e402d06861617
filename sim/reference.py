"""Reference trajectories and disturbances of the paper's experiment (section 4).

Eq. (44), in degrees::

    q_d(t) = [10 (0.5 (1 − e^{−t}) + sin 5t),  10 (0.5 (1 − e^{−t}) + 1 − cos 5t)]

with analytic first and second derivatives. :func:`paper_reference` returns them in
radians, the unit of the plant; :func:`paper_reference_degrees` in degrees.
"""

from __future__ import annotations

import math

import numpy as np

DEG = math.pi / 180.0


def paper_reference_degrees(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (44) and its derivatives in degrees, each (len(t), 2)."""
    t = np.asarray(t, dtype=float)
    decay = np.exp(-t)
    s5, c5 = np.sin(5 * t), np.cos(5 * t)
    q = 10 * np.stack([0.5 * (1 - decay) + s5, 0.5 * (1 - decay) + 1 - c5], axis=-1)
    qd = 10 * np.stack([0.5 * decay + 5 * c5, 0.5 * decay + 5 * s5], axis=-1)
    qdd = 10 * np.stack([-0.5 * decay - 25 * s5, -0.5 * decay + 25 * c5], axis=-1)
    return q, qd, qdd


def paper_reference(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. (44) and its derivatives in radians, each (len(t), 2)."""
    q, qd, qdd = paper_reference_degrees(t)
    return q * DEG, qd * DEG, qdd * DEG


def sinusoidal_disturbance(amplitude: float):
    """F(t) = A [sin 2πt, cos 2πt] N·m (the ``--disturbance-amplitude`` of ``kanegen paper``)."""

    def force(t: np.ndarray) -> np.ndarray:
        w = 2 * math.pi * np.asarray(t, dtype=float)
        return amplitude * np.stack([np.sin(w), np.cos(w)], axis=-1)

    return force
