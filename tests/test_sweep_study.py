"""Study files: every key's validation error names the file and the key; sampling is a
function of the run index only (chunks independent of how the runs are split)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from sim.sweep.sampling import gain_points, run_of
from sim.sweep.study import StudyError, check_against_robot, load_study

STUDIES = Path(__file__).resolve().parents[1] / "sim" / "sweep" / "studies"

BASE = """\
name = "t"
robot = "planar2"
seed = 3
samples = 4
duration = 0.2
dt = 1e-4
band = 0.1
[reference]
kind = "paper"
[gains]
c = [55.0, 58.0]
beta = [22.0, 15.0]
k = 10.0
units = "deg"
[gains.vary]
method = "lhs"
points = 3
ranges = { c = [30.0, 60.0], k = [5.0, 20.0] }
[parameters]
m1 = { spread = 0.2 }
m2 = { spread = 0.1, distribution = "normal" }
[initial]
offset = { spread = 2.0 }
[disturbance]
amplitude = { center = 1.0, spread = 1.0 }
[payload]
parameter = "m2"
mass = { values = [0.0, 1.0] }
"""

PLANAR2 = ["m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "g"]


def write(tmp_path, text: str):
    path = tmp_path / "study.toml"
    path.write_text(text, encoding="utf-8")
    return path


def replace(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


CASES = [
    ("name", replace('name = "t"', 'name = "Bad Name"'), "is not a study name"),
    ("robot", replace('robot = "planar2"', "robot = 3"), "expected a robot name"),
    ("controllers", replace('seed = 3', 'seed = 3\ncontrollers = ["pid"]'), "ntsm, fntsm"),
    ("seed", replace("seed = 3", "seed = -1"), "must be in"),
    ("samples", replace("samples = 4", 'samples = "4"'), "expected an integer"),
    ("duration", replace("duration = 0.2", "duration = 0"), "must be > 0"),
    ("dt", replace("dt = 1e-4", "dt = 1.0"), "longer than the run"),
    ("band", replace("band = 0.1", "band = nan"), "not a finite number"),
    ("torque_limit[1]", replace("band = 0.1", "band = 0.1\ntorque_limit = [1, -2]"),
     "must be > 0"),
    ("chunk", replace("band = 0.1", "band = 0.1\nchunk = 0"), "must be in"),
    ("reference.kind", replace('kind = "paper"', 'kind = "step"'), "is not 'paper' or 'sine'"),
    ("reference.amplitude", replace('kind = "paper"', 'kind = "sine"\namplitude = "x"'),
     "expected a number"),
    ("gains.c", replace("c = [55.0, 58.0]", "c = []"), "empty list"),
    ("gains.beta", replace("beta = [22.0, 15.0]", "beta = [1.0, 2.0, 3.0]"),
     "gains.c has 2"),
    ("gains.p", replace('units = "deg"', 'units = "deg"\np = 4'), "positive odd integer"),
    ("gains.units", replace('units = "deg"', 'units = "grad"'), "must be one of"),
    ("gains.vary.method", replace('method = "lhs"', 'method = "sobol"'), "grid, random, lhs"),
    ("gains.vary.points", replace("points = 3", "points = 0"), "must be in"),
    ("gains.vary.ranges.k", replace("k = [5.0, 20.0]", "k = [20.0, 5.0]"), "low < high"),
    ("gains.vary.ranges.p", replace("k = [5.0, 20.0]", "p = [3, 5]"), "unknown key"),
    ("parameters.m1.spread", replace("m1 = { spread = 0.2 }", "m1 = { spread = 1.5 }"),
     "use < 1"),
    ("parameters.m1.distribution",
     replace("m1 = { spread = 0.2 }", 'm1 = { spread = 0.2, distribution = "cauchy" }'),
     "uniform, normal"),
    ("parameters.m1.spread", replace("m1 = { spread = 0.2 }", "m1 = { center = 0.1 }"),
     "missing"),
    ("initial.offset.values", replace("offset = { spread = 2.0 }", "offset = { values = [] }"),
     "non-empty list"),
    ("disturbance.frequency", replace("[disturbance]", "[disturbance]\nfrequency = -1"),
     "must be >= 0"),
    ("payload.mass", replace("mass = { values = [0.0, 1.0] }", ""), "missing"),
    # a relative deviation of -1 or less: a zero or negative mass
    ("parameters.m1.values[1]", replace("m1 = { spread = 0.2 }", "m1 = { values = [0.1, -1.0] }"),
     "<= -1 makes the parameter zero or negative"),
    # a payload is a mass: never negative
    ("payload.mass.distribution", replace("mass = { values = [0.0, 1.0] }",
                                          'mass = { center = 2.0, spread = 0.5, '
                                          'distribution = "normal" }'),
     "a normal mass can be negative"),
    ("payload.mass", replace("mass = { values = [0.0, 1.0] }",
                             "mass = { center = 0.5, spread = 1.0 }"), "allows a negative mass"),
    ("payload.mass.values[0]", replace("mass = { values = [0.0, 1.0] }",
                                       "mass = { values = [-1.0, 1.0] }"), "must be >= 0"),
    # per-joint gain ranges: one [low, high] per joint, for the per-joint gains only
    ("gains.vary.ranges.r", replace("k = [5.0, 20.0]", "r = [[1.5, 2.0], [1.5, 3.0]]"),
     "one number for every joint"),
    ("gains.vary.ranges.k[1]", replace("k = [5.0, 20.0]", "k = [[5.0, 20.0], [20.0, 5.0]]"),
     "low < high"),
    ("gains.vary.ranges.k[0]", replace("k = [5.0, 20.0]", "k = [[5.0], [1.0, 2.0]]"),
     "expected [low, high]"),
    # a denormal dt: inf steps; a parameter table of the wrong type
    ("duration", replace("dt = 1e-4", "dt = 1e-310"), "steps per run"),
    ("parameters", 'parameters = "m1"\n' + BASE.replace("[parameters]\nm1 = { spread = 0.2 }\n"
                                                      "m2 = { spread = 0.1, distribution = "
                                                      '"normal" }\n', ""),
     "expected a table, got str"),
    ("gains.units", replace('units = "deg"', "units = []"), "must be one of"),
    ("colour", BASE + 'colour = "red"\n', "unknown key"),
    ("", "name = \n", "invalid TOML"),
]


@pytest.mark.parametrize(("key", "text", "problem"), CASES, ids=[c[0] or "toml" for c in CASES])
def test_each_key_has_a_one_line_error_naming_file_and_key(tmp_path, key, text, problem):
    if key == "colour":   # a top-level key after [payload] belongs to payload: put it first
        text = 'colour = "red"\n' + BASE
    path = write(tmp_path, text)
    with pytest.raises(StudyError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {key}:" if key else f"{path}: ")
    assert problem in message


@pytest.mark.parametrize(("text", "key"), [
    (replace("m1 = { spread = 0.2 }", "mass1 = { spread = 0.2 }"), "parameters.mass1"),
    (replace('parameter = "m2"', 'parameter = "payload"'), "payload.parameter"),
    (replace("c = [55.0, 58.0]\nbeta = [22.0, 15.0]\nk = 10.0",
             "c = 55.0\nbeta = 22.0\nk = [1.0, 2.0, 3.0]"), "gains.k"),
    (replace('kind = "paper"', 'kind = "sine"\nhome = [0, 0, 0]'), "reference.home"),
    (replace("k = [5.0, 20.0]", "k = [[5.0, 20.0], [5.0, 20.0], [5.0, 20.0]]"),
     "gains.vary.ranges.k"),
])
def test_checks_against_the_robot_name_the_key(tmp_path, text, key):
    path = write(tmp_path, text)
    with pytest.raises(StudyError, match=re.escape(f"{path}: {key}:")):
        check_against_robot(load_study(path), 2, PLANAR2)


def test_a_valid_study_counts_its_runs(tmp_path):
    study = load_study(write(tmp_path, BASE))
    check_against_robot(study, 2, PLANAR2)
    assert study.runs == 2 * 3 * 4 and study.steps == 2000
    grid = load_study(write(tmp_path, replace('method = "lhs"', 'method = "grid"')))
    assert grid.runs == 2 * 9 * 4
    names, values = gain_points(grid)
    assert names == ("c", "k") and values.shape == (9, 2)
    assert sorted(set(values[:, 0])) == [30.0, 45.0, 60.0]


def test_lhs_points_stratify_each_axis(tmp_path):
    study = load_study(write(tmp_path, replace("points = 3", "points = 10")))
    _, values = gain_points(study)
    for axis, (low, high) in enumerate([(30.0, 60.0), (5.0, 20.0)]):
        cells = np.floor((values[:, axis] - low) / (high - low) * 10).astype(int)
        assert sorted(cells) == list(range(10))   # one point per tenth: a Latin hypercube


def test_a_run_depends_on_its_index_only(tmp_path):
    study = load_study(write(tmp_path, BASE))
    nominal = np.array([60.0, 40.0, 0.55, 0.59, 0.31, 0.26, 1.1, 0.9, 9.8])
    a = [run_of(study, r, PLANAR2, nominal, 2) for r in range(study.runs)]
    b = [run_of(study, r, PLANAR2, nominal, 2) for r in reversed(range(study.runs))][::-1]
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.plant, y.plant) and np.array_equal(x.offset, y.offset)
        assert x.gains == y.gains and x.disturbance == y.disturbance
    # both controllers and every gain point share a sample's draw
    assert np.array_equal(a[0].plant, a[1].plant) and a[0].controller != a[1].controller
    same_sample = [r for r in a if r.sample == 1]
    assert len({r.gain_point for r in same_sample}) == 3
    assert all(np.array_equal(r.plant, same_sample[0].plant) for r in same_sample)
    assert not np.array_equal(a[0].plant, a[2].plant)   # another sample, another draw
    # plant = nominal (1 + delta) + payload on m2
    run = a[5]
    assert run.plant[0] == nominal[0] * (1 + run.deviations["m1"])
    assert run.plant[1] == nominal[1] * (1 + run.deviations["m2"]) + run.payload
    assert abs(run.deviations["m1"]) <= 0.2 and run.payload in (0.0, 1.0)


def test_cli_reports_a_bad_study_in_one_line(tmp_path):
    from click.testing import CliRunner

    from codegen.cli import main

    bad = write(tmp_path, replace("samples = 4", "samples = 0"))
    result = CliRunner().invoke(main, ["sweep", str(bad), "--out", str(tmp_path / "bad")])
    assert result.exit_code == 1
    assert f"Error: {bad}: samples: must be in [1," in result.output
    assert "Traceback" not in result.output



def test_a_diverging_run_is_flagged_with_nan_metrics_and_the_rest_measured():
    from sim.sweep.chunks import run_chunk
    from sim.sweep.study import parse_study

    # dt = 0.02 s with K = 1e5 N m: the sampled sgn(s) throws the state to inf
    study = parse_study({
        "name": "d", "robot": "planar2", "seed": 1, "samples": 1, "duration": 2.0,
        "dt": 0.02, "gains": {"c": 1.0, "k": 1.0, "units": "deg",
                              "vary": {"method": "grid", "points": 2,
                                       "ranges": {"k": [1.0, 1e5]}}}}, "d.toml")
    table = run_chunk(study, "generated/planar2", 0, study.runs).to_pylist()
    assert [r["gain_k"] for r in table] == [1.0, 1.0, 1e5, 1e5]
    calm, wild = table[:2], table[2:]
    assert all(r["diverged"] and not r["settled"] for r in wild)
    assert all(np.isnan(r[key]) for r in wild for key in ("l2_joint2", "e_max_joint3",
                                                          "settling", "tau_peak"))
    assert not any(r["diverged"] for r in calm)
    assert all(np.isfinite(r["l2_joint2"]) and r["tau_max_joint2"] > 0 for r in calm)


def test_per_joint_gain_ranges_vary_each_joint_on_its_own_axis(tmp_path):
    """c = [[20, 40], [30, 50]] on a 2-point grid: 4 points, columns gain_c_<joint>; the
    point (40, 30) runs exactly as a study with c = [40, 30] and nothing varied."""
    from sim.sweep.chunks import run_chunk

    grid = replace('method = "lhs"', 'method = "grid"').replace("points = 3", "points = 2")
    varied = grid.replace("ranges = { c = [30.0, 60.0], k = [5.0, 20.0] }",
                          "ranges = { c = [[20.0, 40.0], [30.0, 50.0]] }")
    study = load_study(write(tmp_path, varied))
    check_against_robot(study, 2, PLANAR2)
    assert study.gain_points == 4 and study.runs == 2 * 4 * 4
    names, values = gain_points(study)
    assert names == ("c[0]", "c[1]")
    assert sorted(map(tuple, values)) == [(20, 30), (20, 50), (40, 30), (40, 50)]
    table = run_chunk(study, "generated/planar2", 0, study.runs).to_pylist()
    point = [r for r in table if (r["gain_c_joint2"], r["gain_c_joint3"]) == (40.0, 30.0)]
    assert len(point) == 2 * 4 and "gain_c" not in table[0]
    fixed_text = varied.replace("c = [55.0, 58.0]", "c = [40.0, 30.0]").split("[gains.vary]")
    fixed_text = fixed_text[0] + fixed_text[1].split("\n", 4)[-1]
    fixed = load_study(write(tmp_path, fixed_text))
    assert fixed.vary is None and fixed.runs == 2 * 4
    reference = run_chunk(fixed, "generated/planar2", 0, fixed.runs).to_pylist()
    for a, b in zip(point, reference, strict=True):
        assert (a["sample"], a["controller"]) == (b["sample"], b["controller"])
        for key in ("l2_joint2", "e_max_joint3", "tau_max_joint2", "settling_joint3"):
            assert a[key] == b[key] or (np.isnan(a[key]) and np.isnan(b[key]))


WRONG = ["x", [], [1, "a"], {}, {"a": 1}, True, -1, 0, 1e308, -1e308, 5e-324,
         float("nan"), float("inf"), 2**70]


def _key_paths(data: dict, prefix: tuple = ()):
    for key, value in data.items():
        yield (*prefix, key)
        if isinstance(value, dict):
            yield from _key_paths(value, (*prefix, key))


@pytest.mark.parametrize("study", sorted(STUDIES.glob("*.toml")), ids=lambda p: p.stem)
def test_any_wrong_value_of_any_key_is_a_study_error(study):
    """Every key of every shipped study, replaced by each value of the wrong type or range:
    a StudyError (one line naming the key), never another exception."""
    import copy
    import tomllib

    from sim.sweep.study import parse_study

    base = tomllib.loads(study.read_text())
    for path in _key_paths(base):
        for wrong in WRONG:
            data = copy.deepcopy(base)
            table = data
            for key in path[:-1]:
                table = table[key]
            table[path[-1]] = wrong
            try:
                parse_study(data, study.name)
            except StudyError as exc:
                assert "\n" not in str(exc) and str(exc).startswith(f"{study.name}: ")
