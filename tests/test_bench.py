"""`kanegen bench`: the JSON schema, every backend present and checked, mismatches reported.

No timed assertions: only the structure of the results and the checks against the
numeric path are tested.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from codegen.cli import main
from sim.bench import backends, runner

KEYS = {"robot", "function", "backend", "mode", "batch", "median_ns", "min_ns", "max_ns",
        "repeats", "checked", "max_error", "status"}


def test_quick_bench_of_planar2_writes_checked_records(tmp_path):
    out, md = tmp_path / "bench.json", tmp_path / "bench.md"
    result = CliRunner().invoke(main, ["bench", "--quick", "--robot", "planar2", "--json",
                                       str(out), "--markdown", str(md)])
    assert result.exit_code == 0, result.output
    document = json.loads(out.read_text())
    machine = document["host"]
    assert machine["cpu"] and machine["vector_width"] in ("AVX-512", "AVX2", "NEON", "scalar")
    assert len(machine["load"]) == 3 and machine["cpus"] >= 1 and document["compiler"]
    assert f"({machine['vector_width']}, " in result.output      # the header names it too
    records = document["records"]
    assert isinstance(records, list) and records
    for rec in records:
        assert KEYS <= rec.keys(), rec
        assert rec["robot"] == "planar2"
        assert rec["mode"] in runner.MODES
        assert rec["status"] in ("ok", "mismatch", "unavailable")
        if rec["status"] == "ok":
            if rec["backend"] == "trivial-ext":      # the baseline computes nothing
                assert rec["checked"] is False and rec["max_error"] is None
            else:
                assert rec["checked"] is True
                assert rec["max_error"] <= 1e-9
            assert 0 < rec["min_ns"] <= rec["median_ns"] <= rec["max_ns"]
            assert rec["repeats"] == 3
        else:
            assert rec["median_ns"] is None and rec["error"]
    ok = {r["backend"] for r in records if r["status"] == "ok"}
    assert ok | {"pinocchio-cpp"} == set(runner.BACKENDS), ok
    assert not [r for r in records if r["status"] == "mismatch"]
    cpp = [r for r in records if r["backend"] == "pinocchio-cpp"]
    assert cpp and all(r["status"] in ("ok", "unavailable") for r in cpp)
    modes = {(r["backend"], r["mode"], r["batch"]) for r in records if r["status"] == "ok"}
    for expected in [("jinja-c", "python-call", 1), ("jinja-c", "python-batch", 1000),
                     ("jinja-c", "c-loop", 1), ("casadi-c", "c-loop", 1),
                     ("numpy", "python-batch", 1000), ("numeric", "python-call", 1)]:
        assert expected in modes
    assert not any(r["batch"] == 100000 for r in records)     # --quick: N = 1000 only
    loops = [r for r in records if r["mode"] == "c-loop" and r["status"] == "ok"]
    assert loops and all(0 < r["cpu_ns"] for r in loops)       # the thread's CPU time
    pinocchio = {r["function"] for r in loops if r["backend"] == "pinocchio-cpp"}  # if cached
    for r in loops:
        if r["backend"] != "pinocchio-cpp" and r["batch"] == 1 and r["function"] in pinocchio:
            cpu = r["pinocchio_ratio"]["cpu"]        # the median of the passes' ratios
            assert cpu["rounds"] == 3 and cpu["low"] <= cpu["median"] <= cpu["high"]
    text = md.read_text()
    assert "### planar2" in text and "call overhead" in text


def test_a_wrong_backend_is_a_mismatch_without_time(monkeypatch):
    honest = backends.Numpy.callable

    def wrong(self, case, function, mode):
        f = honest(self, case, function, mode)
        return lambda *args: np.asarray(f(*args)) * (1 + 1e-6) + 1e-3

    monkeypatch.setattr(backends.Numpy, "callable", wrong)
    opts = runner.Options(robots=["planar2"], functions=["mass_matrix", "gravity"],
                          backends=["numpy", "jinja-c"], repeats=1, quick=True,
                          batches=(1000,), target_ns=1e5, generation=False)
    records = runner.run(opts).records
    wrong_ones = [r for r in records if r.backend == "numpy"]
    assert {(r.mode, r.function) for r in wrong_ones} == {
        (m, f) for m in ("python-call", "python-batch") for f in ("mass_matrix", "gravity")}
    for r in wrong_ones:
        assert r.status == "mismatch" and r.checked
        assert r.median_ns is None and r.min_ns is None and r.max_ns is None
        assert r.max_error > 1e-9 and "numeric" in r.error
    assert all(r.status == "ok" and r.median_ns > 0 for r in records if r.backend == "jinja-c")


def test_rounds_are_merged_per_record():
    """Medians of the rounds' medians; min and max over all; a mismatch wins."""
    from sim.bench.runner import Record, Result, merge_rounds

    def rec(median):
        return Record("r", "f", "b", "c-loop", 1, median, median - 1, median + 1, 3, True, 0.0)

    merged = merge_rounds([Result([rec(10.0)]), Result([rec(30.0)]), Result([rec(11.0)])])
    (only,) = merged.records
    assert (only.median_ns, only.min_ns, only.max_ns, only.repeats) == (11.0, 9.0, 31.0, 9)
    assert "median of 3 rounds" in only.note
    wrong = Record("r", "f", "b", "c-loop", 1, None, None, None, 3, True, 1.0, status="mismatch")
    bad = merge_rounds([Result([rec(10.0)]), Result([wrong])])
    assert bad.records[0].status == "mismatch"


def test_passes_interleave_every_backend(monkeypatch):
    """Each of `repeats` passes times every backend once (one repeat), merged after."""
    calls = []
    honest = runner.robot_pass

    def spy(case, opts, state, progress, label):
        calls.append((label, opts.repeats))
        return honest(case, opts, state, progress, label)

    monkeypatch.setattr(runner, "robot_pass", spy)
    opts = runner.Options(robots=["planar2"], functions=["gravity"],
                          backends=["jinja-c", "trivial-ext"], repeats=4, quick=True,
                          batches=(1000,), target_ns=1e5, generation=False)
    records = runner.run(opts).records
    assert calls == [(f"{k}/4", 1) for k in range(1, 5)]
    assert records and all(r.repeats == 4 and r.status == "ok" for r in records)


def test_trivial_extension_checks_its_arrays_and_returns_the_output_shape():
    from sim.bench.baseline import trivial_module
    from sim.bench.cases import load_case

    case = load_case("planar2", ["mass_matrix", "inverse_dynamics"], 256)
    module = trivial_module(case)
    q, qd, qdd = (case.states[a][0] for a in ("q", "qd", "qdd"))
    m = module.mass_matrix(q)
    assert m.shape == (2, 2) and np.array_equal(m.ravel(), [*q, 0.0, 0.0])
    assert np.array_equal(module.inverse_dynamics(q, qd, qdd), q)
    strided = np.stack([q, qd], axis=1)[:, 0]            # not C-contiguous
    for bad in [(q.astype(np.float32),), (q[:1],), (strided,), (q, qd), ([0.1, 0.2],)]:
        with pytest.raises(TypeError):
            module.mass_matrix(*bad)


def test_call_rows_subtract_the_c_loop_and_divide_by_the_baseline():
    from sim.bench.report import call_rows
    from sim.bench.runner import Record, Result

    def rec(backend, mode, batch, ns):
        return Record("r", "f", backend, mode, batch, ns, ns, ns, 1, True, 0.0)

    result = Result([rec("jinja-c", "python-call", 1, 300.0), rec("jinja-c", "c-loop", 1, 100.0),
                     rec("trivial-ext", "python-call", 1, 80.0),
                     rec("jinja-c", "python-batch", 1000, 90.0),
                     rec("jinja-c", "python-batch", 100000, 130.0),
                     rec("jinja-c", "c-loop", 100000, 120.0)])
    (row,) = call_rows(result)
    assert row[4:7] == ("200 ns", "80 ns", "2.50")
    assert row[7:] == ("100,000", "130 ns", "1.30", "120 ns", "1.08")


def test_a_pass_times_every_planned_mode_once():
    planned = sorted((b, m) for b, modes in runner.PLAN.items() for m in modes)
    assert sorted(runner.PASS) == planned
    assert sorted(runner.PLAN) == sorted(runner.BACKENDS)


@pytest.mark.parametrize("robot", ["puma560_friction", "puma560"])
def test_pinocchio_is_not_compared_where_it_lacks_the_joint_terms(robot):
    """Pinocchio models no joint friction (and the C++ loop no armature): on a robot with
    them its h, τ, q̈ (and the loop's M) are not offered, so no false mismatch; the
    functions it does reproduce, and every function of a rigid robot, stay compared."""
    from codegen.loaders import load_robot
    from sim.bench.cases import Case, Function

    case = Case(name=robot, package=None, robot=load_robot(robot), functions={}, states={})
    terms = case.robot.has_friction
    for name in ("nonlinear_effects", "inverse_dynamics", "forward_dynamics"):
        function = Function(name, ["q"], {"q": case.dof}, (case.dof,), 0)
        if terms:
            with pytest.raises(backends.Unavailable, match="no joint friction"):
                backends.Pinocchio().callable(case, function, "python-call")
        else:
            assert case.pinocchio_lacks(name, armature_known=False) is None
    assert case.pinocchio_lacks("coriolis_matrix", armature_known=False) is None
    assert case.pinocchio_lacks("gravity", armature_known=False) is None
    lacks_m = case.pinocchio_lacks("mass_matrix", armature_known=False)
    assert (lacks_m is not None) == case.robot.has_armature
    assert case.pinocchio_lacks("mass_matrix", armature_known=True) is None


def test_bench_times_the_derivative_functions_of_a_package_that_has_them(tmp_path):
    md = tmp_path / "bench.md"
    result = CliRunner().invoke(main, ["bench", "--quick", "--robot", "panda", "--backend",
                                       "jinja-c", "--function", "inverse_dynamics_derivatives",
                                       "--markdown", str(md)])
    assert result.exit_code == 0, result.output
    text = md.read_text()
    assert "### panda: derivatives" in text
    rows = {line.split("|")[1].strip(): [c.strip() for c in line.split("|")[2:-1]]
            for line in text.splitlines() if line.startswith("| ") and "_derivatives" in line}
    assert set(rows) == {"inverse_dynamics_derivatives", "forward_dynamics_derivatives"}
    for cells in rows.values():
        ours, ad, c_ns, ad_ns = (float(x) for x in cells[:4])   # every row checked, then timed
        assert ours > 0 and ad > 0 and c_ns > 0 and ad_ns > 0
    assert "mismatch" not in text


def test_a_derivative_row_that_disagrees_with_ours_is_reported_not_timed():
    from sim.bench import derivatives

    row = {"operations": {"jinja-c": 10, "casadi-ad-c": 20},
           "ns": {"jinja-c": 100.0, "casadi-ad-c": 300.0, "python-call": 400.0},
           "error": {"casadi-ad-c": 1e-3}}
    text = derivatives.table("arm", {"inverse_dynamics_derivatives": row})
    cells = [c.strip() for c in text.splitlines()[2].split("|")[1:-1]]
    assert cells[3] == "100" and cells[4] == "–" and cells[7] == "–"   # AD: no time, no ratio
    assert "mismatch: inverse_dynamics_derivatives casadi-ad-c differs from ours by 1.0e-03" in text


def test_derivative_functions_of_a_package_without_them_are_one_error_line():
    result = CliRunner().invoke(main, ["bench", "--quick", "--robot", "planar2", "--function",
                                       "forward_dynamics_derivatives"])
    assert result.exit_code == 2
    assert "planar2: the derivative functions are timed for generated packages" in result.output
