"""Relative comparison used across the tests."""

from __future__ import annotations

import numpy as np


def assert_close(actual, expected, rel: float, what: str = "") -> None:
    """max|actual − expected| ≤ rel · max(1, max|expected|)."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    scale = max(1.0, float(np.abs(expected).max(initial=0.0)))
    error = float(np.abs(actual - expected).max(initial=0.0))
    assert error <= rel * scale, f"{what}: error {error:.3e} > {rel:.0e} × {scale:.3g}"
