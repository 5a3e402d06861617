"""Bad identification data: one clear line naming the file and the column or row."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from identification_support import small_robot

from sim.identification import IdentificationError, commands, estimation, filtering, pipeline
from sim.identification.base import base_parameters
from sim.identification.data import Samples, read_samples, write_samples

HEADER = "t,q1,q2,tau1,tau2"


def csv(tmp_path, text: str, name: str = "data.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def rows(count: int = 4) -> str:
    return "\n".join(f"{0.01 * k},{0.1 * k},{0.2 * k},{k},{2 * k}" for k in range(count))


@pytest.mark.parametrize(("text", "expect"), [
    ("t,q1,q2,tau1\n" + "0,0,0,0\n", "missing column(s) tau2"),
    ("t,q1,q2,tau1,tua2\n" + rows(), "column 5 'tua2': unknown column for a 2-joint robot; "
                                     "did you mean 'tau2'?"),
    ("t,q1,q2,tau1,tau2,tau1\n" + "0,0,0,0,0,0\n", "'tau1': given twice"),
    ("t,q1,q2,tau1,tau2,qd1,qd2\n0,0,0,0,0,0,0\n", "missing column(s) qdd1, qdd2"),
    (HEADER + "\n0,0,0,0,0\n0.1,0,nan,0,0\n", "row 3, column 'q2': 'nan' is not a finite"),
    (HEADER + "\n0,0,0,0,0\n0.1,0,,0,0\n", "row 3, column 'q2': '' is not a finite"),
    (HEADER + "\n0,0,0,0,0\n0.1,0,0,0\n", "row 3: 4 values for 5 columns"),
    (HEADER + "\n0,0,0,0,0\n0.1,0,0,0,0\n0.1,0,0,0,0\n", "row 4, column 't': time 0.1 does "
                                                         "not increase"),
    (HEADER + "\n", "no samples"),
    ("", "row 1: no header"),
])
def test_bad_csv_is_one_line_naming_file_and_place(tmp_path, text, expect):
    path = csv(tmp_path, text)
    with pytest.raises(IdentificationError) as err:
        read_samples(path, 2)
    message = str(err.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    assert expect in message, message


def test_written_samples_read_back(tmp_path):
    t = np.linspace(0, 1, 11)
    q = np.column_stack([np.sin(t), np.cos(t)])
    path = tmp_path / "s.csv"
    write_samples(path, Samples(t, q, 2 * q, 3 * q, 4 * q))
    back = read_samples(path, 2)
    assert np.array_equal(back.q, q) and np.array_equal(back.qdd, 3 * q)
    assert not list(tmp_path.glob(".*tmp"))   # atomic: no temporary left


def test_non_uniform_sampling_is_named_when_filtering(tmp_path):
    t = np.array([0, 0.01, 0.02, 0.05, 0.06])
    samples = Samples(t, np.zeros((5, 2)), None, None, np.zeros((5, 2)), "d.csv")
    with pytest.raises(IdentificationError, match=r"d.csv: row 5, column 't': step 0.03"):
        filtering.sample_time(samples)


def test_cutoff_above_nyquist_names_the_option():
    samples = Samples(np.arange(100) * 0.01, np.zeros((100, 1)), None, None,
                      np.zeros((100, 1)), "d.csv")
    with pytest.raises(IdentificationError, match=r"d.csv: --cutoff 80 Hz must be in \(0, 50"):
        pipeline.states(samples, cutoff=80.0)


def test_filtered_derivatives_of_a_sine():
    dt = 0.002
    t = np.arange(0, 4, dt)
    q = np.sin(2 * np.pi * 0.5 * t)[:, None]
    est = filtering.differentiate(Samples(t, q, None, None, q, "s"), cutoff=10.0)
    w = 2 * np.pi * 0.5
    inner = slice(200, -200)
    assert np.allclose(est.qd[inner, 0], w * np.cos(w * t[inner]), atol=1e-4)
    assert np.allclose(est.qdd[inner, 0], -w * w * np.sin(w * t[inner]), atol=1e-3 * w * w)


def test_too_few_samples_and_unexcited_parameters_are_named():
    names = ("a", "b", "c")
    with pytest.raises(IdentificationError, match=r"d.csv: 1 samples give 2 equations for 3 "
                                                  r"base parameters; record at least 2"):
        estimation.check_size(1, 2, 3, "d.csv")
    W = np.random.default_rng(0).standard_normal((10, 2, 3))
    W[..., 2] = W[..., 0] - 2 * W[..., 1]
    data = estimation.compress([(W, np.ones((10, 2)))], 3)
    with pytest.raises(IdentificationError, match=r"do not excite 1 of 3 .* cannot identify: "):
        estimation.check_excitation(data, names, "d.csv")


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    folder = tmp_path_factory.mktemp("arm3")
    robot = small_robot(folder)
    return robot, commands.model_of(robot), folder


def test_a_joint_that_never_moves_names_its_parameters(arm, tmp_path):
    _, model, _ = arm
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.standard_normal((3, 100, 3))
    for x in (q, qd, qdd):
        x[:, 2] = 0.0          # the elbow stays at 0
    tau = model.Y(q, qd, qdd) @ model.standard()
    path = tmp_path / "still.csv"
    write_samples(path, Samples(np.arange(100.0), q, qd, qdd, tau))
    with pytest.raises(IdentificationError) as err:
        pipeline.identify(model, read_samples(path, 3), base=base_parameters(model))
    message = str(err.value)
    assert message.startswith(f"{path}: the samples do not excite ")
    assert "elbow.Fv" in message and "elbow.Fc" in message


def test_cli_names_the_file_and_column(arm, tmp_path):
    _, _, folder = arm
    path = csv(tmp_path, "t,q1,q2,q3,tau1,tau2,tua3\n0,0,0,0,0,0,0\n")
    result = subprocess.run([sys.executable, "-m", "codegen.cli", "identify",
                             str(folder / "arm3.toml"), str(path), "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=300)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode != 0 and len(lines) == 1, result.stderr
    assert f"{path}: column 7 'tua3'" in lines[0] and "'tau3'" in lines[0]
    assert "Traceback" not in result.stdout + result.stderr


def test_exact_torques_identify_the_base_parameters(arm):
    """Noise-free torques of the model itself (residuals exactly zero or of rounding):
    WLS keeps finite weights and every estimate reproduces the torques."""
    _, model, _ = arm
    base = base_parameters(model)
    q, qd, qdd = np.random.default_rng(1).standard_normal((3, 150, 3))
    tau = model.Y(q, qd, qdd) @ model.standard()
    result = pipeline.identify(model, Samples(np.arange(150.0), q, qd, qdd, tau), base=base)
    for method in ("OLS", "WLS"):
        estimate = result.ols if method == "OLS" else result.wls
        assert np.all(np.isfinite(estimate.sigma)), method
        assert np.allclose(estimate.values, base.of(model.standard()), rtol=1e-8, atol=1e-10)
    assert np.all(result.rms["consistent"] < 1e-6 * np.abs(tau).max())


@pytest.mark.parametrize("seed", range(12))
def test_wls_of_exact_data_is_finite(seed):
    """Exact data: each joint's residual cᵀ G c is rounding, as often negative (clipped to
    a residual of exactly 0) as positive; with every joint at 0 the weights stay finite."""
    W = np.random.default_rng(seed).standard_normal((40, 2, 3))
    data = estimation.compress([(W, W @ np.array([1.0, -2.0, 0.5]))], 3)
    wls = estimation.wls(data)
    assert np.allclose(wls.values, [1.0, -2.0, 0.5], rtol=1e-10)
    assert np.all(np.isfinite(wls.sigma)) and np.all(wls.joint_sigma > 0)


@pytest.mark.parametrize(("change", "expect"), [
    (lambda t, q, tau: (t, q, 0 * tau), "every torque is zero"),
    (lambda t, q, tau: (t, q, tau * 1e300), "is beyond ±1e+12"),
    (lambda t, q, tau: (t * 1e-12, q, tau), "time step 1e-14 s is below 1e-09 s"),
    (lambda t, q, tau: (t[:40], q[:40], tau[:40]), "shorter than the low-pass filter's edges"),
])
def test_degenerate_data_are_one_line(arm, tmp_path, change, expect):
    """All-zero torques, torques near the float limit, time steps near zero and a record
    shorter than the filter's edges: one IdentificationError naming the file."""
    _, model, _ = arm
    t = 0.01 * np.arange(400.0)
    q = np.sin(np.outer(t, [1.0, 2.0, 3.0]))
    tau = np.cos(np.outer(t, [1.0, 2.0, 3.0]))
    t, q, tau = change(t, q, tau)
    path = tmp_path / "d.csv"
    write_samples(path, Samples(t, q, None, None, tau))
    with pytest.raises(IdentificationError) as info:
        pipeline.identify(model, read_samples(path, 3), base=base_parameters(model))
    assert str(info.value).startswith(f"{path}: ") and expect in str(info.value), info.value
    assert "\n" not in str(info.value)


def test_a_solver_panic_is_an_identification_error(arm, monkeypatch):
    """An absurd --regularization makes Clarabel panic (pyo3's PanicException, a
    BaseException): one IdentificationError, not a traceback."""
    import cvxpy as cp

    _, model, _ = arm

    class PanicException(BaseException):   # what pyo3 raises (not an Exception)
        pass

    def panic(self, *args, **kwargs):
        raise PanicException("Eigval error: Eigen(1)")

    monkeypatch.setattr(cp.Problem, "solve", panic)
    q, qd, qdd = np.random.default_rng(3).standard_normal((3, 150, 3))
    tau = model.Y(q, qd, qdd) @ model.standard()
    with pytest.raises(IdentificationError, match="PanicException: Eigval error"):
        pipeline.identify(model, Samples(np.arange(150.0), q, qd, qdd, tau))
