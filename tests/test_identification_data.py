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
