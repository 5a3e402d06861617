"""examples/panda_min_effort.py: IPOPT with the generated rk4_step (and its Jacobian)
converges and the solution satisfies the dynamics to 1e-8 (fewer intervals, for speed)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "panda_min_effort.py"


def _example():
    spec = importlib.util.spec_from_file_location("panda_min_effort", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_minimum_effort_motion_converges_and_satisfies_the_dynamics():
    example = _example()
    result = example.solve("generated", "panda", intervals=10)
    assert result.status == "Solve_Succeeded", result.status
    assert result.defect < 1e-8
    assert np.allclose(result.x[0], 0.0) and np.allclose(result.x[-1, 7:], 0.0, atol=1e-8)
    baseline = example.solve("casadi-ad", "panda", intervals=10)
    assert baseline.status == "Solve_Succeeded", baseline.status
    assert abs(baseline.effort - result.effort) <= 1e-5 * result.effort  # the same optimum
