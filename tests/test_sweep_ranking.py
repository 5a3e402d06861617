"""Ranking studies: the baselines and the adaptive law in a study (issue 32, item 3).

- their gains tables parse, and each bad value is one line naming the file and the key;
- every controller runs on the same draw of a sample;
- computed torque with the exact model (no uncertainty, no payload, no offset) tracks to
  integration error (the error shrinks with dt);
- the batched adaptive loop equals :func:`sim.adaptive.simulate_adaptive` run by run, and
  in a study its payload terms move toward the plant's values;
- the ranking orders the controllers by the medians it reports, recomputed here from the
  table, and a replayed median run reproduces its row;
- the studies without the new controllers keep their fingerprints (their tables' bytes).

Problems are small: qianjiang3 (3 joints) for fractions of a second.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import numpy as np
import pytest

from sim.sweep.chunks import run_chunk, simulator
from sim.sweep.runner import base_columns
from sim.sweep.sampling import run_of
from sim.sweep.study import StudyError, check_against_robot, load_study, parse_study

ROOT = Path(__file__).resolve().parents[1]
FOLDER = str(ROOT / "generated" / "qianjiang3")
QIANJIANG3 = ["d1", "a1", "l1", "l2", "m1", "m2", "m3", "r1", "r2", "r3", "I1xx", "I1yy",
              "I1zz", "I2xx", "I2yy", "I2zz", "I3xx", "I3yy", "I3zz", "g"]

BASE = """\
name = "rank"
robot = "qianjiang3"
controllers = ["fntsm", "adaptive", "computed_torque", "pd_gravity"]
seed = 7
samples = 3
duration = 0.4
dt = 1e-4
band = 0.1
[reference]
kind = "sine"
home = [0.0, 0.5, 0.8]
amplitude = 0.3
frequency = [0.5, 0.685, 0.855]
[gains]
c = 0.05
beta = 0.2
k = 100.0
units = "deg"
switching = "mass-scaled"
[adaptive]
lam = 10.0
kd = 100.0
gamma = 50.0
[computed_torque]
kp = 400.0
kd = 40.0
[pd_gravity]
kp = 500.0
kd = 50.0
[parameters]
m1 = { spread = 0.3 }
m2 = { spread = 0.3 }
m3 = { spread = 0.3 }
[payload]
parameter = "m3"
mass = { center = 1.5, spread = 1.5 }
[initial]
offset = { spread = 1.0 }
"""


def write(tmp_path, text: str) -> Path:
    path = tmp_path / "rank.toml"
    path.write_text(text, encoding="utf-8")
    return path


def replace(old: str, new: str) -> str:
    assert old in BASE
    return BASE.replace(old, new, 1)


CASES = [
    ("computed_torque.kp", replace("kp = 400.0", "kp = -1.0"), "must be > 0"),
    ("pd_gravity.kd", replace("kp = 500.0\nkd = 50.0", "kp = 500.0\nkd = []"), "empty list"),
    ("pd_gravity.ki", replace("kp = 500.0", "kp = 500.0\nki = 1.0"), "unknown key"),
    ("computed_torque.kd", replace("kp = 400.0\nkd = 40.0", "kp = 400.0"), "missing"),
    ("adaptive.r", replace("gamma = 50.0", "gamma = 50.0\nr = 1.0"), "must be > 1"),
    ("adaptive.gamma", replace("gamma = 50.0", "gamma = -2.0"), "must be >= 0"),
    ("adaptive.lam", replace("lam = 10.0", "lam = 0.0"), "must be > 0"),
    ("adaptive", replace("[adaptive]\nlam = 10.0\nkd = 100.0\ngamma = 50.0\n", ""),
     "needs its gains table"),
    ("pd_gravity", replace('"computed_torque", "pd_gravity"]', '"computed_torque"]'),
     "not in controllers"),
    ("controllers", replace('"pd_gravity"]', '"pd_gravity", "lqr"]'), "adaptive"),
]


@pytest.mark.parametrize(("key", "text", "problem"), CASES, ids=[c[0] for c in CASES])
def test_bad_gains_are_one_line_errors_naming_file_and_key(tmp_path, key, text, problem):
    path = write(tmp_path, text)
    with pytest.raises(StudyError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {key}:"), message
    assert problem in message


@pytest.mark.parametrize(("text", "key"), [
    (replace("kp = 400.0", "kp = [1.0, 2.0]"), "computed_torque.kp"),
    (replace("gamma = 50.0", "gamma = [1.0, 2.0]"), "adaptive.gamma"),
    (replace("frequency = [0.5, 0.685, 0.855]", "frequency = [0.5, 0.6]"),
     "reference.frequency"),
])
def test_checks_against_the_robot_name_the_key(tmp_path, text, key):
    from sim.loader import read_manifest

    path = write(tmp_path, text)
    columns = base_columns(read_manifest(Path(FOLDER)))
    with pytest.raises(StudyError, match=f"{path}: {key}:"):
        check_against_robot(load_study(path), 3, QIANJIANG3, columns)


def test_the_new_controllers_parse_and_every_controller_gets_the_same_draw(tmp_path):
    study = load_study(write(tmp_path, BASE))
    check_against_robot(study, 3, QIANJIANG3, 15)
    assert study.ranking and study.runs == 4 * 3
    assert study.laws["adaptive"] == {"lam": 10.0, "kd": 100.0, "gamma": 50.0}
    assert study.laws["computed_torque"] == {"kp": 400.0, "kd": 40.0}
    sim = simulator(FOLDER)
    runs = [run_of(study, r, sim.param_names, sim.default_params, 3) for r in range(study.runs)]
    for s in range(study.samples):
        mine = [r for r in runs if r.sample == s]
        assert [r.controller for r in mine] == list(study.controllers)
        for r in mine[1:]:
            assert np.array_equal(r.plant, mine[0].plant)
            assert np.array_equal(r.offset, mine[0].offset) and r.payload == mine[0].payload
    assert not np.array_equal(runs[0].plant, runs[4].plant)


def test_computed_torque_with_the_exact_model_tracks_to_integration_error():
    """No uncertainty, no payload, no offset: e(t) is the integration error only, which
    falls with the step (the torque is held over a step: first order)."""
    errors = []
    for dt in (2e-4, 1e-4):
        study = parse_study({
            "name": "ct", "robot": "qianjiang3", "controllers": ["computed_torque",
                                                                 "pd_gravity"],
            "seed": 1, "samples": 1, "duration": 0.3, "dt": dt,
            "reference": {"kind": "sine", "home": [0.0, 0.5, 0.8], "amplitude": 0.3,
                          "frequency": [0.5, 0.685, 0.855]},
            "computed_torque": {"kp": 400.0, "kd": 40.0},
            "pd_gravity": {"kp": 500.0, "kd": 50.0}}, "ct.toml")
        table = run_chunk(study, FOLDER, 0, study.runs).to_pylist()
        ct, pd = table
        errors.append(max(ct[f"e_max_joint{j}"] for j in (1, 2, 3)))
        assert max(pd[f"e_max_joint{j}"] for j in (1, 2, 3)) > 1e3 * errors[-1]
    assert errors[1] < 1e-3, errors   # degrees (3e-4° at dt = 1e-4 s)
    assert errors[1] < 0.6 * errors[0], errors


def test_the_batch_equals_the_single_adaptive_loop():
    from sim.adaptive import AdaptiveGains, simulate_adaptive
    from sim.adaptive_batch import simulate_adaptive_batch

    pkg = importlib.import_module("generated.planar2")
    names = list(pkg.PACKAGE.manifest.param_names)
    p0 = np.array(pkg.PACKAGE.manifest.param_defaults)
    plants = np.repeat(p0[None], 2, axis=0)
    plants[:, names.index("m2")] += [3.0, 0.5]
    w, a = np.array([1.1, 1.7]), np.array([0.7, 0.5])

    def one(t):
        return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)

    def many(t):
        return one(np.asarray(t)[:, None])

    gains = AdaptiveGains(lam=5.0, kd=(200.0, 60.0), gamma=2.0, k=1.0, phi=0.01)
    pi0 = pkg.base_parameters(pkg.standard_parameters(p=p0))
    q0 = one(0.0)[0] + np.array([[0.05, -0.05], [-0.02, 0.03]])
    batch = simulate_adaptive_batch(pkg, gains, many, q0, np.repeat(one(0.0)[1][None], 2, 0),
                                    pi0, duration=0.3, dt=1e-3, params=p0, plant_params=plants)
    for k in range(2):
        single = simulate_adaptive(pkg, gains, one, q0[k], one(0.0)[1], pi0, duration=0.3,
                                   dt=1e-3, params=p0, plant_params=plants[k],
                                   regressor="base_passivity_regressor")
        np.testing.assert_allclose(batch.q[k], single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.pi_hat[k, -1], single.pi_hat[-1], rtol=1e-12,
                                   atol=1e-12)
    assert not batch.diverged.any()


@pytest.fixture(scope="module")
def ranked(tmp_path_factory):
    path = tmp_path_factory.mktemp("rank") / "rank.toml"
    path.write_text(BASE.replace("mass = { center = 1.5, spread = 1.5 }",
                                 "mass = { values = [3.0] }"), encoding="utf-8")
    study = load_study(path)
    return study, run_chunk(study, FOLDER, 0, study.runs)


def test_the_adaptive_payload_terms_move_toward_the_truth(ranked):
    from sim.sweep import adaptive_runs

    study, table = ranked
    sim = simulator(FOLDER)
    package = adaptive_runs.package_of(FOLDER)
    keep = adaptive_runs.payload_columns(study, package, sim.param_names, sim.default_params)
    labels = [adaptive_runs.column_labels(package)[c] for c in keep]
    assert len(keep) > 0 and all(f"pi_hat_{x}" in table.column_names for x in labels)
    start = adaptive_runs.base_parameters(package, sim.default_params)[keep]
    rows = [r for r in table.to_pylist() if r["controller"] == "adaptive"]
    for row in rows:
        hat = np.array([row[f"pi_hat_{x}"] for x in labels])
        true = np.array([row[f"pi_true_{x}"] for x in labels])
        assert np.linalg.norm(hat - true) < 0.95 * np.linalg.norm(start - true), (hat, true)
    others = [r for r in table.to_pylist() if r["controller"] != "adaptive"]
    assert all(math.isnan(r[f"pi_hat_{labels[0]}"]) for r in others)
    from sim.sweep.ranking import payload_terms

    summary = payload_terms(table, dict(zip(labels, start, strict=True)))
    assert summary["runs"] == study.samples and summary["relative_error_norm"]["p90"] < 0.95


def test_the_ranking_orders_by_the_medians_of_the_table(ranked):
    from sim.sweep.ranking import rank
    from sim.sweep.ranking_report import median_runs
    from sim.sweep.replay import replay

    study, table = ranked
    ranking = rank(table)
    rows = table.to_pylist()
    expected = {}
    for law in study.controllers:
        l2 = [math.sqrt(np.mean([r[f"l2_joint{j}"] ** 2 for j in (1, 2, 3)]))
              for r in rows if r["controller"] == law]
        expected[law] = sorted(l2)[len(l2) // 2]   # 3 runs: the middle one
    order = [e["controller"] for e in ranking["controllers"]]
    assert order == sorted(expected, key=expected.get)
    assert order[-1] == "pd_gravity"   # no model of the payload, no feed-forward
    for entry in ranking["controllers"]:
        assert entry["l2"]["p50"] == pytest.approx(expected[entry["controller"]], rel=1e-12)
        assert entry["rank"]["l2"] == order.index(entry["controller"]) + 1
        assert entry["l2"]["p50"] <= entry["l2"]["p90"]
    ratio = ranking["adaptive_vs_fntsm"]
    assert ratio["samples"] == study.samples and ratio["heavy_samples"] == study.samples
    # a median run simulated again reproduces its row
    sim = simulator(FOLDER)
    for law, index in median_runs(table).items():
        again = replay(study, sim, index)
        row = rows[index]
        assert row["controller"] == law
        e_max = np.abs(again.error).max(axis=0)
        np.testing.assert_allclose(e_max, [row[f"e_max_joint{j}"] for j in (1, 2, 3)],
                                   rtol=1e-9)


FINGERPRINTS = {   # written by the code before ranking studies existed (commit be33c27)
    "bench_planar2": "07cd5f5121f7939f73cd74831a10fa2ed045aa6286725a50b27f2a1050d9735a",
    "panda_rated_torque": "0a78f27cf766b72797479c9478b5ab8e0645c50c0d4141f914291fe904f03dc2",
    "panda_robustness": "5805053baeb4306ed0c37c09982bb94f64427b451a76a0c40b9c0b0c2fde77da",
    "planar2_robustness": "359476b9ac4621b06e0ed3eecf9f3ae0c6ba585c1af42bd13929c8c3681a2b8a",
}


@pytest.mark.parametrize("name", sorted(FINGERPRINTS))
def test_the_earlier_studies_keep_their_fingerprints(name):
    study = load_study(ROOT / "sim" / "sweep" / "studies" / f"{name}.toml")
    assert not study.ranking and study.fingerprint() == FINGERPRINTS[name]


def test_an_ntsm_fntsm_study_keeps_its_columns():
    study = parse_study({"name": "old", "robot": "planar2", "seed": 1, "samples": 1,
                         "duration": 0.05, "dt": 1e-4}, "old.toml")
    columns = run_chunk(study, str(ROOT / "generated" / "planar2"), 0, study.runs).column_names
    assert not study.ranking
    assert not [c for c in columns if c.startswith(("l2_late_", "pi_hat_", "pi_true_"))]
