"""Adaptive FNTSM (:mod:`sim.adaptive_fntsm`, issue 32, item 2).

- with the model's parameters its torque is the generated ``fntsm_torque`` (every
  switching kind, both error units), and without estimation a loop is the C kernel's FNTSM;
- with a 3 kg payload unknown to it, the estimate's torque prediction along the reference
  improves by an order of magnitude and the late tracking error is at most half FNTSM's
  (boundary-layer switching, where FNTSM's error follows the model's);
- in a ranking study it runs on the same draws and is compared with FNTSM per sample;
- bad estimation settings are one-line errors.

Problems are small: qianjiang3 (3 joints), 2 loops, at most 2 s.
"""

from __future__ import annotations

import importlib
import math
from pathlib import Path

import numpy as np
import pytest

from codegen.gains import Gains
from sim.adaptive_fntsm import (
    ENGINES,
    Estimation,
    adaptive_fntsm_torque,
    least_squares_step,
    simulate_adaptive_fntsm,
)
from sim.sweep.adaptive_runs import base_parameters
from sim.sweep.chunks import run_chunk, simulator
from sim.sweep.study import StudyError, load_study

ROOT = Path(__file__).resolve().parents[1]
FOLDER = str(ROOT / "generated" / "qianjiang3")
LAYER = Gains(c=0.05, beta=0.2, k=100.0, phi=0.1, p=5, q=3, r=3.0, units="deg",
              switching="mass-scaled")
HOME, AMPLITUDE = np.array([0.0, 0.5, 0.8]), 0.3
OMEGA = 2 * math.pi * np.array([0.5, 0.685, 0.855])


@pytest.fixture(scope="module")
def qianjiang3():
    return importlib.import_module("generated.qianjiang3")


def reference(t):
    arg = OMEGA * np.asarray(t, dtype=float)[:, None] + np.arange(3) * (math.pi / 2)
    return (HOME + AMPLITUDE * np.sin(arg), AMPLITUDE * OMEGA * np.cos(arg),
            -AMPLITUDE * OMEGA ** 2 * np.sin(arg))


def plants(sim) -> np.ndarray:
    """A 3 kg payload on link 3 with links 1 and 2 20 % heavier, and the nominal arm."""
    names, nominal = sim.param_names, np.array(sim.default_params)
    heavy = nominal.copy()
    heavy[names.index("m1")] *= 1.2
    heavy[names.index("m2")] *= 1.2
    heavy[names.index("m3")] += 3.0
    return np.stack([heavy, nominal])


def start(duration):
    t = np.arange(round(duration / 1e-4) + 1) * 1e-4
    refs = reference(t)
    offset = np.array([0.5, -0.5, 0.5]) * (math.pi / 180)
    return t, refs, np.stack([refs[0][0] - offset] * 2), np.stack([refs[1][0]] * 2)


@pytest.mark.parametrize("gains", [
    LAYER,
    Gains(c=0.05, beta=0.2, k=100.0, p=5, q=3, units="deg", switching="mass-scaled"),
    Gains(c=(2.0, 3.0, 4.0), beta=(1.0, 0.5, 2.0), k=30.0, phi=0.2, p=7, q=5, r=2.5,
          switching="sat"),
    Gains(c=2.0, beta=1.0, k=50.0, switching="sign"),
], ids=["mass-scaled sat", "mass-scaled sgn", "sat rad", "sgn rad"])
def test_with_the_models_parameters_the_law_is_the_generated_fntsm(qianjiang3, gains):
    sim = simulator(FOLDER)
    p = np.array(sim.default_params)
    rng = np.random.default_rng(3)
    q, qd = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    q_ref, qd_ref, qdd_ref = rng.normal(size=(3, 5, 3)) * 0.1 + np.stack([q, qd, 0 * q])
    ours = adaptive_fntsm_torque(qianjiang3, gains, q, qd, q_ref, qd_ref, qdd_ref,
                                 base_parameters(qianjiang3, p), p)
    theirs = qianjiang3.fntsm_torque(q, qd, q_ref, qd_ref, qdd_ref, gains.vector(3), p=p)
    np.testing.assert_allclose(ours, theirs, rtol=1e-12, atol=1e-10)


@pytest.mark.parametrize("engine", ENGINES)
def test_without_estimation_a_loop_is_the_kernels_fntsm(qianjiang3, engine):
    sim = simulator(FOLDER)
    _, refs, q0, qd0 = start(0.3)
    kernel = sim.run_batch("fntsm", LAYER, refs, q0, qd0, duration=0.3, dt=1e-4,
                           plant_params=plants(sim), record_every=1, threads=1)
    ours = simulate_adaptive_fntsm(
        qianjiang3, LAYER, Estimation(gain=0.0), reference, q0, qd0,
        base_parameters(qianjiang3, sim.default_params), duration=0.3, dt=1e-4,
        params=np.array(sim.default_params), plant_params=plants(sim), engine=engine)
    np.testing.assert_allclose(ours.q, kernel.q, rtol=0, atol=1e-12)
    assert not ours.diverged.any()


def twin_runs(package, gains, duration, **options):
    """The C kernel's loops and the numpy twin's on the same inputs. P(0) = I: the
    equations are those of any gain, and a slower estimate amplifies rounding less (at
    the default P(0) = 1000 I, with sgn switching, a disturbance, the limit and the
    bounds, π̂ differed by 2e-8 of its scale after 0.3 s, q by 1.9e-10 rad)."""
    sim = simulator(Path(package.__file__).parent)
    n = sim.dof
    t = np.arange(round(duration / 1e-4) + 1) * 1e-4
    omega = 2 * math.pi * np.linspace(0.5, 0.9, n)
    refs = (0.3 * np.sin(omega * t[:, None]), 0.3 * omega * np.cos(omega * t[:, None]),
            -0.3 * omega ** 2 * np.sin(omega * t[:, None]))
    nominal = np.array(sim.default_params)
    plant = np.stack([nominal, nominal])
    if "m3" in sim.param_names:                        # qianjiang3: a 3 kg payload
        plant[0, sim.param_names.index("m3")] += 3.0
    else:                                              # panda's only parameter: g
        plant[0, sim.param_names.index("g")] *= 1.1
    q0 = np.stack([refs[0][0] + 0.01, refs[0][0] - 0.01])
    qd0 = np.stack([refs[1][0]] * 2)
    return [simulate_adaptive_fntsm(
        package, gains, Estimation(gain=1.0, start=0.01), lambda _t: refs, q0, qd0,
        base_parameters(package, nominal), duration=duration, dt=1e-4, params=nominal,
        plant_params=plant, pi_every=50, engine=engine, **options) for engine in ENGINES]


@pytest.mark.parametrize(("robot", "gains", "duration", "extra"), [
    ("qianjiang3", LAYER, 0.5, {}),
    ("qianjiang3", Gains(c=2.0, beta=1.0, k=50.0, switching="sign"), 0.3,
     {"disturbance": "sine", "torque_limit": 60.0, "bounds": 0.5}),
    ("panda", LAYER, 0.1, {}),
], ids=["qianjiang3 sat", "qianjiang3 sgn, F, limit, bounds", "panda"])
def test_the_kernel_is_its_numpy_twin(robot, gains, duration, extra):
    """The generated kernel's loop and the numpy loop: the same trajectory and estimate, to
    rounding amplified by the law. (The τ of a sample can differ more: FNTSM's u has
    sig(E2)^(2 − p/q), whose slope is unbounded at E2 = 0.)"""
    package = importlib.import_module(f"generated.{robot}")
    options = {}
    if "disturbance" in extra:
        steps = round(duration / 1e-4)
        half_t = np.arange(2 * steps + 1) * 0.5e-4
        force = 5.0 * np.sin(2 * math.pi * 3 * half_t)[:, None] * np.ones(3)
        options["disturbance"] = np.stack([force, -force])
    if "torque_limit" in extra:
        options["torque_limit"] = np.full(3, extra["torque_limit"])
    if "bounds" in extra:
        pi0 = base_parameters(package, simulator(Path(package.__file__).parent).default_params)
        width = extra["bounds"] * (1.0 + np.abs(pi0))
        options["bounds"] = (pi0 - width, pi0 + width)
    c, twin = twin_runs(package, gains, duration, **options)
    assert not c.diverged.any() and not twin.diverged.any()
    np.testing.assert_allclose(c.q, twin.q, rtol=0, atol=1e-8)
    scale = np.abs(twin.pi_hat).max()
    np.testing.assert_allclose(c.pi_hat, twin.pi_hat, rtol=0, atol=1e-8 * scale)
    assert np.abs(twin.pi_hat[:, -1] - twin.pi_hat[:, 0]).max() > 1e-3 * scale   # it moved
    miss = np.abs(c.tau - twin.tau) / (1.0 + np.abs(twin.tau))
    assert np.quantile(miss, 0.9) < 1e-8 and miss.max() < 1e-3, np.quantile(miss, [0.9, 1])
    if "torque_limit" in extra:
        assert np.abs(twin.tau).max() == extra["torque_limit"]          # the limit acted
    if "bounds" in extra:
        lower, upper = options["bounds"]
        assert np.all((c.pi_hat >= lower) & (c.pi_hat <= upper))
        assert np.any((c.pi_hat[:, -1] == lower) | (c.pi_hat[:, -1] == upper))


def test_a_diverging_loop_is_flagged_by_both_engines_at_the_same_sample(qianjiang3):
    runs = twin_runs(qianjiang3, Gains(c=0.05, beta=0.2, k=1e200, p=5, q=3, units="deg",
                                       switching="mass-scaled"), 0.05)
    for out in runs:
        assert out.diverged.all()
    first = [np.argmax(np.isnan(out.q[:, :, 0]), axis=1) for out in runs]
    assert (first[0] > 0).all() and np.array_equal(first[0], first[1]), first
    assert np.isnan(runs[0].q[0, first[0][0]:]).all()


@pytest.mark.parametrize(("change", "message"), [
    ({"pi0": np.zeros(14)}, r"^pi0: expected shape \(1, 15\) or one that broadcasts to it, "
                            r"got \(14,\)$"),
    ({"params": np.zeros(3)}, r"^params: expected shape \(20\) .*got \(3,\)$"),
    ({"plant_params": np.zeros((2, 20))}, r"^plant_params: expected shape \(1, 20\)"),
    ({"q0": np.zeros((1, 4))}, r"^q0: expected shape \(K, 3\) \(qianjiang3's joints\), "
                               r"got \(1, 4\)$"),
    ({"torque_limit": np.ones(2)}, r"^torque_limit: expected shape \(3\)"),
    ({"torque_limit": -1.0}, r"^torque_limit: must be >= 0"),
    ({"bounds": (np.ones(15), np.zeros(15))}, r"^bounds: lower must be <= upper"),
    ({"bounds": (np.zeros(15), np.ones(16))}, r"^bounds\[1\] \(upper\): expected shape"),
    ({"disturbance": np.zeros((1, 5, 3))}, r"^disturbance: expected shape \(1, 201, 3\)"),
    ({"pi_every": -1}, r"^pi_every: expected an int >= 0, got -1$"),
    ({"threads": 0}, r"^threads: expected an int >= 1 or None, got 0$"),
    ({"dt": float("nan")}, r"^need finite dt > 0"),
    ({"dt": 1.0}, r"^duration 0.01 s is shorter than one step dt = 1.0 s$"),
], ids=lambda x: next(iter(x)) if isinstance(x, dict) else "")
def test_bad_inputs_are_one_line_errors_before_the_kernel_reads_them(qianjiang3, change,
                                                                     message):
    """Every array the C kernel reads is checked against the package's sizes first (the
    kernel trusts them)."""
    sim = simulator(FOLDER)
    nominal = np.array(sim.default_params)
    args = {"q0": HOME[None], "qd0": np.zeros((1, 3)), "pi0": base_parameters(qianjiang3, nominal),
            "params": nominal, "plant_params": nominal[None], "dt": 1e-4}
    args.update(change)
    options = {k: args.pop(k) for k in list(args) if k not in ("q0", "qd0", "pi0")}
    with pytest.raises(ValueError, match=message):
        simulate_adaptive_fntsm(qianjiang3, LAYER, Estimation(), reference, args["q0"],
                                args["qd0"], args["pi0"], duration=0.01, **options)


def test_an_unknown_engine_is_a_one_line_error(qianjiang3):
    with pytest.raises(ValueError, match=r"^engine must be one of c, numpy, got 'fortran'$"):
        simulate_adaptive_fntsm(qianjiang3, LAYER, Estimation(), reference, np.zeros((1, 3)),
                                np.zeros((1, 3)), np.zeros(15), duration=0.01, dt=1e-4,
                                params=np.zeros(20), plant_params=np.zeros((1, 20)),
                                engine="fortran")


def test_the_estimate_learns_the_payload_and_halves_the_late_error(qianjiang3):
    sim = simulator(FOLDER)
    duration = 2.0
    t, refs, q0, qd0 = start(duration)
    nominal, plant = np.array(sim.default_params), plants(sim)
    pi0 = base_parameters(qianjiang3, nominal)
    fntsm = sim.run_batch("fntsm", LAYER, refs, q0, qd0, duration=duration, dt=1e-4,
                          plant_params=plant, record_every=1, threads=1)
    ours = simulate_adaptive_fntsm(qianjiang3, LAYER, Estimation(), reference, q0, qd0, pi0,
                                   duration=duration, dt=1e-4, params=nominal,
                                   plant_params=plant)
    half = len(t) // 2

    def late(q):
        return np.sqrt(np.mean((refs[0][half:] - q[:, half:]) ** 2, axis=(1, 2)))

    assert late(ours.q)[0] <= 0.5 * late(fntsm.q)[0], (late(ours.q), late(fntsm.q))
    # the torque the model predicts along the reference's last half
    y = qianjiang3.base_passivity_regressor(*(refs[i][half:] for i in (0, 1, 1, 2)),
                                            p=nominal)
    truth = base_parameters(qianjiang3, plant[0])

    def miss(pi, true=truth):
        return np.sqrt(np.mean((y @ (pi - true)) ** 2))

    assert miss(ours.pi_hat[0, -1]) < 0.1 * miss(pi0)
    # the nominal plant: the estimate stays near the truth it starts from (pi0)
    assert miss(ours.pi_hat[1, -1], pi0) < 0.05 * miss(pi0)


def test_under_a_persistently_exciting_reference_the_payload_terms_converge(qianjiang3):
    """Three sines per joint (0.5-3.3 Hz), a 3 kg payload and +20 % on links 1 and 2: the
    base parameters the payload moves end within 1 % of the truth (from their nominal
    values) after 2 s; measured 0.4 %."""
    sim = simulator(FOLDER)
    nominal, plant = np.array(sim.default_params), plants(sim)[:1]
    pi0, truth = base_parameters(qianjiang3, nominal), base_parameters(qianjiang3, plant[0])
    heavier = nominal.copy()
    heavier[sim.param_names.index("m3")] += 1.0
    payload = np.flatnonzero(np.abs(base_parameters(qianjiang3, heavier) - pi0) > 1e-9)
    assert payload.size >= 3
    freqs = np.linspace(0.5, 0.9, 3)[:, None] * np.array([1.0, 2.3, 3.7])
    phases = np.random.default_rng(1).uniform(0, 2 * math.pi, freqs.shape)

    def exciting(t):
        arg = 2 * math.pi * freqs * np.asarray(t, dtype=float)[:, None, None] + phases
        w = 2 * math.pi * freqs
        return (HOME + 0.15 * np.sin(arg).sum(-1), 0.15 * (w * np.cos(arg)).sum(-1),
                -0.15 * (w ** 2 * np.sin(arg)).sum(-1))

    q0, qd0, _ = exciting(np.zeros(1))
    out = simulate_adaptive_fntsm(qianjiang3, LAYER, Estimation(), exciting, q0, qd0, pi0,
                                  duration=2.0, dt=1e-4, params=nominal, plant_params=plant)
    error = (np.linalg.norm(out.pi_hat[0, -1, payload] - truth[payload])
             / np.linalg.norm(pi0[payload] - truth[payload]))
    assert error < 0.01, error


def test_the_estimators_lyapunov_function_does_not_increase_on_exact_equations():
    """V = π̃ᵀ P⁻¹ π̃ along 400 least-squares steps on exact equations y π = τ (4 estimates,
    3 equations a step, 15 unknowns of scales 0.01-10): never up, and down by 10⁴."""
    rng = np.random.default_rng(11)
    truth = rng.normal(size=(4, 15)) * np.logspace(-2, 1, 15)
    cov, pi = np.broadcast_to(np.eye(15), (4, 15, 15)).copy(), np.zeros((4, 15))
    values = []
    for _ in range(400):
        y = rng.normal(size=(4, 3, 15)) * 30.0
        error = truth - pi
        values.append(np.einsum("kp,kp->k", error,
                                np.linalg.solve(cov, error[..., None])[..., 0]))
        cov, pi = least_squares_step(cov, pi, y, np.einsum("kip,kp->ki", y, truth), 1.0)
    values = np.array(values)
    assert np.all(np.diff(values, axis=0) <= 1e-9 * values[:-1])
    assert np.all(values[-1] < 1e-4 * values[0])
    assert np.abs(pi - truth).max() < 1e-2 * np.abs(truth).max()


def test_bounds_hold_the_estimate_in_its_box(qianjiang3):
    sim = simulator(FOLDER)
    _, _, q0, qd0 = start(0.5)
    nominal = np.array(sim.default_params)
    pi0 = base_parameters(qianjiang3, nominal)
    free = simulate_adaptive_fntsm(qianjiang3, LAYER, Estimation(), reference, q0, qd0, pi0,
                                   duration=0.5, dt=1e-4, params=nominal,
                                   plant_params=plants(sim), pi_every=100)
    moved = np.abs(free.pi_hat[0, -1] - pi0)
    width = 0.25 * moved                       # a box each estimate leaves without bounds
    lower, upper = pi0 - width, pi0 + width
    boxed = simulate_adaptive_fntsm(qianjiang3, LAYER, Estimation(), reference, q0, qd0, pi0,
                                    duration=0.5, dt=1e-4, params=nominal,
                                    plant_params=plants(sim), bounds=(lower, upper),
                                    pi_every=100)
    assert np.all((boxed.pi_hat >= lower) & (boxed.pi_hat <= upper))
    final = boxed.pi_hat[0, -1]
    assert np.any((final == lower) | (final == upper)) and (moved > 0).any()   # active
    assert not boxed.diverged.any()


STUDY = """\
name = "afntsm"
robot = "qianjiang3"
controllers = ["fntsm", "adaptive_fntsm"]
seed = 5
samples = 2
duration = 0.3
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
phi = 0.1
units = "deg"
switching = "mass-scaled"
[adaptive_fntsm]
filter = 50.0
gain = 0.0
[payload]
parameter = "m3"
mass = { values = [3.0] }
"""


def test_in_a_study_it_is_ranked_against_fntsm_on_the_same_draws(tmp_path):
    from sim.sweep.ranking import rank

    path = tmp_path / "afntsm.toml"
    path.write_text(STUDY, encoding="utf-8")
    study = load_study(path)
    assert study.ranking and study.laws["adaptive_fntsm"] == {"filter": 50.0, "gain": 0.0}
    table = run_chunk(study, FOLDER, 0, study.runs)
    rows = table.to_pylist()
    by = {(r["controller"], r["sample"]): r for r in rows}
    for s in range(study.samples):   # no estimation: the same loop as FNTSM's
        assert by[("adaptive_fntsm", s)]["l2_late_joint2"] == pytest.approx(
            by[("fntsm", s)]["l2_late_joint2"], rel=1e-9)
    ratio = rank(table)["adaptive_fntsm_vs_fntsm"]
    assert ratio["samples"] == study.samples and ratio["p50"] == pytest.approx(1.0, rel=1e-6)
    # its final estimates are recorded (here, without estimation, the nominal model's)
    from sim.sweep import adaptive_runs

    sim = simulator(FOLDER)
    package = adaptive_runs.package_of(FOLDER)
    keep = adaptive_runs.payload_columns(study, package, sim.param_names, sim.default_params)
    labels = [adaptive_runs.column_labels(package)[c] for c in keep]
    nominal = adaptive_runs.base_parameters(package, sim.default_params)[keep]
    for row in rows:
        hat = np.array([row[f"pi_hat_{x}"] for x in labels])
        if row["controller"] == "adaptive_fntsm":
            np.testing.assert_array_equal(hat, nominal)
        else:
            assert np.isnan(hat).all()
    # the ranking's outputs: median runs replayed, the payload run under both laws
    from sim.sweep.ranking_report import write_ranking

    ranking, paths = write_ranking(study, Path(FOLDER), table, tmp_path)
    assert all(p.exists() for p in paths)
    assert ranking["payload_run"]["late_l2_ratio_adaptive_fntsm"] == pytest.approx(1.0,
                                                                                 rel=1e-9)
    assert ranking["payload_terms_adaptive_fntsm"]["relative_error_norm"]["p50"] == 1.0


@pytest.mark.parametrize(("text", "key", "problem"), [
    (STUDY.replace("gain = 0.0", "gain = -1.0"), "adaptive_fntsm.gain", "must be >= 0"),
    (STUDY.replace("filter = 50.0", "filter = 0.0"), "adaptive_fntsm.filter", "must be > 0"),
    (STUDY.replace("gain = 0.0", "gamma = 1.0"), "adaptive_fntsm.gamma", "unknown key"),
    (STUDY.replace("[adaptive_fntsm]\nfilter = 50.0\ngain = 0.0\n", ""), "adaptive_fntsm",
     "needs its gains table"),
])
def test_bad_estimation_settings_are_one_line_errors(tmp_path, text, key, problem):
    path = tmp_path / "afntsm.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(StudyError) as info:
        load_study(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {key}:"), message
    assert problem in message


@pytest.mark.parametrize(("field", "value"), [("filter", 0.0), ("gain", -1.0),
                                              ("start", math.nan), ("gain", True)])
def test_bad_estimation_objects_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"^Estimation.{field}: must be a finite number"):
        Estimation(**{field: value}).validate()
