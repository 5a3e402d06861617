"""`kanegen bench` on a floating base (solo12): states of size nq / nv, every backend
checked against Pinocchio's Python call (no numeric path), the ratios to Pinocchio.

No timed assertions: the rows, their checks and that the ratios are numbers.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from codegen.cli import main
from sim.bench import runner
from sim.bench.cases import CHECK, RTOL, load_case
from sim.pinocchio_model import BASE_FIELDS, JOINT_FIELDS, model_numbers

pytest.importorskip("pinocchio")

#: Our dynamics functions with a Pinocchio counterpart (crba, computeCoriolisMatrix,
#: computeGeneralizedGravity, nonLinearEffects, rnea, aba).
DYNAMICS = ("mass_matrix", "coriolis_matrix", "gravity", "nonlinear_effects",
            "inverse_dynamics", "forward_dynamics")
#: The centre of mass and centroidal momentum (centerOfMass, ..., dhg at a = 0).
CENTROIDAL = ("center_of_mass", "center_of_mass_jacobian", "center_of_mass_drift",
              "centroidal_momentum_matrix", "centroidal_momentum", "centroidal_momentum_bias")


def test_floating_states_and_pinocchio_references():
    case = load_case("solo12", None, 300)
    assert tuple(case.functions) == (*DYNAMICS, *CENTROIDAL, "regressor")
    assert case.references["regressor"].shape == (CHECK, 18, 130)   # through pinocchio_map
    q = case.states["q"]
    assert q.shape == (300, 19) and case.states["qd"].shape == (300, 18)
    np.testing.assert_allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0, rtol=1e-15)
    assert case.references["mass_matrix"].shape == (CHECK, 18, 18)
    mass = case.references["mass_matrix"][0]
    np.testing.assert_array_equal(mass, mass.T)          # crba's upper triangle mirrored
    numbers = model_numbers(case.robot)                  # the C++ loop's: flagged floating
    assert numbers[0] == -13 and numbers.size == 4 + BASE_FIELDS + 12 * JOINT_FIELDS


def test_quick_bench_of_solo12_checks_against_pinocchio(tmp_path):
    out = tmp_path / "bench.json"
    result = CliRunner().invoke(main, [
        "bench", "--quick", "--robot", "solo12", "--backend", "jinja-c", "--backend",
        "pinocchio", "--backend", "pinocchio-cpp", "--backend", "numeric", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "numeric left out" in result.output
    records = json.loads(out.read_text())["records"]
    assert {r["robot"] for r in records} == {"solo12"}
    assert "numeric" not in {r["backend"] for r in records}
    assert not [r for r in records if r["status"] == "mismatch"]
    rows = {(r["function"], r["backend"], r["mode"], r["batch"]): r for r in records}
    for fname in DYNAMICS:
        for key in ((fname, "jinja-c", "c-loop", 1), (fname, "jinja-c", "python-call", 1),
                    (fname, "pinocchio", "python-call", 1)):
            rec = rows[key]
            assert rec["status"] == "ok" and rec["checked"], rec
            assert rec["max_error"] <= RTOL and rec["repeats"] == 3
        ratio = rows[(fname, "jinja-c", "python-call", 1)]["pinocchio_ratio"]
        for clock in ("cpu", "wall"):
            assert math.isfinite(ratio[clock]["median"]) and ratio[clock]["median"] > 0
        cpp = rows[(fname, "pinocchio-cpp", "c-loop", 1)]
        assert cpp["status"] in ("ok", "unavailable")    # --quick: only a cached binary
        if cpp["status"] == "ok":
            assert cpp["max_error"] <= RTOL
            loop = rows[(fname, "jinja-c", "c-loop", 1)]["pinocchio_ratio"]["cpu"]
            assert math.isfinite(loop["median"]) and loop["median"] > 0
    assert set(runner.PLAN["jinja-c"]) == {m for (_, b, m, _) in rows if b == "jinja-c"}
