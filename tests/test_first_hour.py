"""What a newcomer trips on in the first hour (issue 35, items 3-6): bench on a
description file, the sweep's Ray and Ctrl-C messages, output in a log, the CasADi
Functions' layout, the packages' RK4 attributes and hints, the first import's notice.

The command-line cases run ``python -m codegen.cli`` in a subprocess, as
tests/test_cli_errors.py does: an error is one ``Error:`` line, never a traceback.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from generation import REPO
from test_cli_errors import assert_one_line_error, run_cli

from codegen.cli.progress import PlainLines
from sim.bench import report
from sim.bench.runner import Record, Result


def cli(argv: list[str], cwd: Path, env: dict | None = None, prelude: str = ""
        ) -> subprocess.CompletedProcess:
    """``kanegen ARGV`` with stdout piped (a log, not a terminal); ``prelude`` runs first."""
    code = f"{prelude}\nfrom codegen.cli import main\nmain()"
    full_env = {k: v for k, v in os.environ.items() if k != "COLUMNS"}
    full_env.update(PYTHONPATH=str(REPO), **(env or {}))
    return subprocess.run([sys.executable, "-c", code, *argv], cwd=cwd, env=full_env,
                          capture_output=True, text=True, timeout=600)


# --------------------------------------------------------------- 3. bench on a file
def test_bench_on_a_file_named_like_a_shipped_robot_benchmarks_the_file(tmp_path):
    """A copy of planar2.toml with other masses, still named "planar2": every backend,
    the generated numpy module and lambdify's symbolic model included, agrees with the
    numeric path of the *file* (the shipped planar2's M differs from it by far more than
    the check's rtol), and the default backends need no `kanegen generate`."""
    text = (REPO / "codegen" / "robots" / "planar2.toml").read_text(encoding="utf-8")
    mine = text.replace("value = 60.0", "value = 80.0").replace("value = 45.0", "value = 30.0")
    assert mine != text
    path = tmp_path / "planar2.toml"
    path.write_text(mine, encoding="utf-8")
    out = tmp_path / "bench.json"
    result = cli(["bench", "--robot", str(path), "--function", "mass_matrix", "--quick",
                  "--backend", "numpy", "--backend", "lambdify", "--backend", "casadi-vm",
                  "--backend", "numeric", "--json", str(out)], tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    records = json.loads(out.read_text())["records"]
    assert {r["backend"] for r in records} == {"numpy", "lambdify", "casadi-vm", "numeric"}
    for r in records:
        assert r["status"] == "ok", r
        assert r["max_error"] is None or r["max_error"] <= 1e-9, r
    # the same command on the shipped planar2 is a different robot: its M is not the file's
    from codegen.loaders import load_robot
    from sim import numeric

    q = np.array([0.3, -0.4])
    shipped = numeric.mass_matrix(load_robot("planar2").numeric(), q)
    file_m = numeric.mass_matrix(load_robot(str(path)).numeric(), q)
    assert np.abs(shipped - file_m).max() > 1.0


# --------------------------------------------------------------- 4. sweep: Ray, Ctrl-C
def test_sweep_ray_engine_without_ray_says_what_to_install(tmp_path):
    study = REPO / "sim" / "sweep" / "studies" / "bench_planar2.toml"
    result = cli(["sweep", str(study), "--engine", "ray", "--out", str(tmp_path / "out")],
                 tmp_path, prelude="import sys; sys.modules['ray'] = None")
    line = assert_one_line_error(result, 'pip install "kanegen[ray]"')
    assert "ray" in line.lower()
    assert not (tmp_path / "out").exists()   # checked before any work


STUDY = """\
name = "interrupt"
robot = "planar2"
seed = 5
samples = 24
duration = 4.0
dt = 1e-4
band = 0.1
chunk = 4
[gains]
c = [55.0, 58.0]
beta = [22.0, 15.0]
k = 10.0
units = "deg"
[initial]
offset = { values = [-1.0, 0.5, 2.0] }
"""


def test_sweep_interrupted_says_the_exact_command_that_resumes(tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) after a chunk is
    stored: exit 130, one line naming the stored runs and the command; that command,
    run as printed, finishes the sweep."""
    study, out = tmp_path / "interrupt.toml", tmp_path / "out"
    study.write_text(STUDY, encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    process = subprocess.Popen([sys.executable, "-m", "codegen.cli", "sweep", str(study),
                                "--out", str(out), "--workers", "2"], cwd=tmp_path, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and process.poll() is None:
        if list((out / "chunks").glob("chunk-*.parquet")):
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    match = re.search(r"interrupted, (\d+) of 48 runs stored in (\S+); resume with: (.+)$",
                      lines[0])
    assert match, lines[0]
    assert match[2] == str(out)
    command = match[3].split()
    assert command == ["kanegen", "sweep", str(study), "--out", str(out), "--workers", "2"]
    resumed = subprocess.run([sys.executable, "-m", "codegen.cli", *command[1:]], cwd=tmp_path,
                             env=env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    import pyarrow.parquet as pq

    assert pq.read_table(out / "results.parquet").column("run").to_pylist() == list(range(48))


# --------------------------------------------------------------- 5. output in a log
def test_bench_in_a_log_prints_progress_lines_and_whole_tables(tmp_path):
    """stdout not a terminal, no COLUMNS: progress as plain lines, partial results
    written, tables at their natural width (wider than 80 columns, nothing cut to '…'),
    every ratio a cost ratio (no speed-up 'x' columns)."""
    out = tmp_path / "b.json"
    result = cli(["bench", "--robot", "planar2", "--function", "mass_matrix", "--quick",
                  "--backend", "numeric", "--backend", "jinja-c", "--json", str(out)],
                 tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = result.stdout.splitlines()
    assert any(re.match(r"bench \[\d+/\d+ \d\d:\d\d\] planar2 pass 1/3", ln) for ln in lines)
    assert any(ln.startswith("bench: 1 of 1 robots done, partial results in") for ln in lines)
    assert "…" not in result.stdout
    assert max(len(ln) for ln in lines) > 120
    header = next(ln for ln in lines if "min – max" in ln)
    assert "/ numeric" in header and "/ pinocchio" in header and "×" not in header
    assert "C loop / numeric" in result.stdout


def test_cost_ratios_are_ours_over_the_reference():
    """One convention in every table: this row's time over the reference's."""
    def rec(backend, mode, ns):
        return Record("r", "mass_matrix", backend, mode, 1, ns, ns, ns, 1, True, 0.0)

    result = Result(records=[rec("numeric", "python-call", 1000.0),
                             rec("jinja-c", "c-loop", 10.0),
                             rec("jinja-c", "python-call", 250.0),
                             rec("pinocchio", "python-call", 500.0)])
    rows = {r[2] + " " + r[3]: r for r in report.rows(result, "r")}
    column = report.COLUMNS.index("/ numeric")
    assert rows["jinja-c c-loop"][column] == "0.01"
    assert rows["jinja-c python-call"][column] == "0.25"
    assert rows["jinja-c python-call"][column + 1] == "0.50"   # / pinocchio (Python)
    summary = dict(zip(report.SUMMARY_COLUMNS, report.summary_rows(result)[0], strict=True))
    assert summary["C loop / numeric"] == "0.01"
    assert summary["Python / pinocchio"] == "0.50"
    assert report.format_cost(1.0, 1.0e5) == "1e-05"


def test_plain_progress_lines_on_a_new_phase_and_after_a_silence():
    from io import StringIO

    from rich.console import Console

    buffer, now = StringIO(), [0.0]
    lines = PlainLines(Console(file=buffer, width=10_000), "bench", 4, clock=lambda: now[0])
    lines.update("a pass 1: x", 0)
    lines.update("a pass 1: y", 1)        # same phase, no silence: no line
    now[0] = 31.0
    lines.update("a pass 1: z", 1)        # a silence of 31 s: a line
    lines.update("b pass 1: x", 1)        # a new phase
    assert buffer.getvalue().splitlines() == ["bench [0/4 00:00] a pass 1: x",
                                              "bench [2/4 00:31] a pass 1: z",
                                              "bench [3/4 00:31] b pass 1: x"]


# --------------------------------------------------------------- 6. conventions
def test_casadi_functions_return_matrices_not_their_transpose():
    """The serialized Functions' 2-D outputs are matrices of the manifest's shape, equal
    to the compiled C's (C(q, q̇) and a 6 × n Jacobian are not symmetric); vectors are
    columns."""
    import generated.planar2 as pkg

    functions = pkg.PACKAGE.casadi_functions
    p = list(pkg.PACKAGE.manifest.param_defaults)
    q, qd = np.array([0.3, -1.1]), np.array([0.7, 0.2])
    coriolis = functions["coriolis_matrix"](q, qd, p)
    assert coriolis.shape == (2, 2)
    np.testing.assert_allclose(np.array(coriolis), pkg.coriolis_matrix(q, qd), rtol=1e-12,
                               atol=1e-12)
    assert not np.allclose(pkg.coriolis_matrix(q, qd), pkg.coriolis_matrix(q, qd).T)
    jacobian = functions["jacobian_world"](q, p)
    assert jacobian.shape == (6, 2)
    np.testing.assert_allclose(np.array(jacobian), pkg.jacobian_world(q), rtol=1e-12,
                               atol=1e-15)
    assert functions["gravity"](q, p).shape == (2, 1)


def test_casadi_derivative_blocks_are_n_by_n_matrices():
    import generated.panda as pkg

    fd = pkg.PACKAGE.casadi_functions["forward_dynamics_derivatives"]
    rng = np.random.default_rng(35)
    q, qd, tau = rng.uniform(-1, 1, (3, 7))
    p = list(pkg.PACKAGE.manifest.param_defaults)
    blocks = fd(q, qd, tau, *([p] if p else []))
    for block, ours in zip(blocks, pkg.forward_dynamics_derivatives(q, qd, tau), strict=True):
        assert block.shape == (7, 7)
        np.testing.assert_allclose(np.array(block), ours, rtol=1e-9, atol=1e-9)


def test_packages_with_derivatives_have_the_rk4_compositions():
    import generated.panda as pkg
    from generated.panda import linearize, rk4_step, rk4_step_jacobian
    from sim import rk4

    rng = np.random.default_rng(7)
    x, u = rng.uniform(-1, 1, 14), rng.uniform(-1, 1, 7)
    np.testing.assert_array_equal(rk4_step(x, u, 0.01), rk4.rk4_step(pkg, x, u, 0.01))
    for a, b in zip(rk4_step_jacobian(x, u, 0.01), rk4.rk4_step_jacobian(pkg, x, u, 0.01),
                    strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(linearize(x[:7], x[7:], u), pkg.PACKAGE.c.linearize(x[:7], x[7:], u),
                    strict=True):
        np.testing.assert_array_equal(a, b)
    # an RK4 step of the generated dynamics, against one assembled here
    def f(z):
        return np.concatenate([z[7:], pkg.forward_dynamics(z[:7], z[7:], u)])
    k1 = f(x)
    k2 = f(x + 0.005 * k1)
    k3 = f(x + 0.005 * k2)
    k4 = f(x + 0.01 * k3)
    np.testing.assert_allclose(rk4_step(x, u, 0.01), x + 0.01 / 6 * (k1 + 2 * k2 + 2 * k3 + k4),
                               rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("name", ["rk4_step", "linearize", "forward_dynamics_derivatives"])
def test_a_package_without_derivatives_names_the_flag(name):
    import generated.planar2 as pkg

    with pytest.raises(AttributeError, match=re.escape(
            "run `kanegen generate planar2 --derivatives`")):
        getattr(pkg, name)


def test_rk4_jacobian_of_a_package_without_derivatives_names_the_flag():
    import generated.planar2 as pkg
    from sim import rk4

    with pytest.raises(AttributeError, match="--derivatives"):
        rk4.rk4_step_jacobian(pkg, np.zeros(4), np.zeros(2), 0.01)
    with pytest.raises(AttributeError, match="has no attribute 'nosuch'"):
        pkg.nosuch  # noqa: B018


def test_urdf_tree_without_tip_is_the_whole_tree(tmp_path):
    """No leaf is picked silently: without --tip a URDF is its whole tree (issue 29), so
    panda's two fingers are both there; the mimic one is a one-line error naming the fix,
    and locked it leaves both branches' other joints."""
    tree = tmp_path / "tree.urdf"
    tree.write_bytes((REPO / "codegen" / "robots" / "panda.urdf").read_bytes())
    result = run_cli(["generate", "--urdf", str(tree), "--no-compile", "--out",
                      str(tmp_path / "out")], tmp_path)
    line = assert_one_line_error(result, "panda_finger_joint2")
    assert "mimic" in line and "lock" in line
    assert not (tmp_path / "out").exists()
    from codegen.loaders import load_robot

    robot = load_robot(tree, lock=["panda_finger_joint2"])
    assert [j.name for j in robot.joints][-1] == "panda_finger_joint1"
    assert robot.dof == 8


def test_first_import_says_it_compiles_once(tmp_path):
    """A fresh build cache: the first import prints one line on stderr; the next, which
    finds the extension cached, prints nothing."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "KANEGEN_CACHE": str(tmp_path / "cache")}
    code = "import generated.planar2 as p; assert p.BACKEND == 'c'"
    first, second = (subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                                    capture_output=True, text=True, timeout=600)
                     for _ in range(2))
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert first.stderr.splitlines() == [
        "kanegen: compiling generated.planar2 (first import of these sources, cached "
        "afterwards; seconds to a minute)…"]
    assert second.stderr == ""


def test_backend_views_are_attributes_of_the_package_too():
    """``planar2.numpy`` is ``planar2.PACKAGE.numpy``; a view the package was generated
    without names the command that writes it."""
    import generated.planar2 as pkg

    assert pkg.numpy is pkg.PACKAGE.numpy
    assert pkg.casadi_functions is pkg.PACKAGE.casadi_functions
    with pytest.raises(AttributeError, match=re.escape(
            "generate them with `kanegen generate planar2 --backend jax`")):
        pkg.jax  # noqa: B018
