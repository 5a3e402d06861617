"""The CLI never prints a traceback for bad input (issue 12).

Every ``kanegen`` command is run in a subprocess (``python -m codegen.cli``) with bad
arguments; each run must exit != 0, print no traceback, print exactly one line on
stderr, ``Error: ...``, naming the option, file or variable, and create nothing
(the values are checked before any work).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from generation import REPO


def case(cmd: str, expect: str, *, env: dict | None = None, xfail: str | None = None):
    """One bad invocation: ``cmd`` (``{tmp}`` is the scratch folder) and a fragment the
    error line must contain."""
    marks = [pytest.mark.xfail(strict=True, reason=xfail)] if xfail else []
    label = " ".join([*(f"{k}=..." for k in env or {}), cmd.replace("{tmp}/", "")])
    return pytest.param(cmd, expect, env or {}, marks=marks, id=label[:60])


CASES = [
    # --- the group
    case("nosuchcommand", "nosuchcommand"),
    case("--bogus", "--bogus"),
    # --- derive
    case("derive nosuch", "nosuch"),
    case("derive {tmp}/missing.toml", "missing.toml"),
    case("derive {tmp}/folder", "folder"),
    case("derive {tmp}/binary.toml", "binary.toml"),
    # --- cache
    case("cache --prune-older-than -1", "--prune-older-than"),
    case("cache --prune-older-than nan", "--prune-older-than"),
    case("cache --prune-older-than inf", "--prune-older-than"),
    case("cache --prune-older-than 1e308", "--prune-older-than"),
    case("cache --prune-older-than 1", "KANEGEN_CACHE", env={"KANEGEN_CACHE": "{tmp}/file"}),
    # --- sweep (its study file's keys: tests/test_sweep_study.py)
    case("sweep", "STUDY_FILE"),
    case("sweep {tmp}/missing.toml", "missing.toml"),
    case("sweep {tmp}/binary.toml --out {tmp}/out", "binary.toml"),
    case("sweep {tmp}/folder --out {tmp}/out", "folder"),
    case("sweep {tmp}/binary.toml --address auto", "--address"),
    case("sweep {tmp}/binary.toml --engine ray --address head", "--address"),
    case("sweep {tmp}/binary.toml --engine ray --address http://head:1", "--address"),
    # --- generate: the robot
    case("generate nosuch --out {tmp}/out", "nosuch"),
    case("generate {tmp}/missing.toml --out {tmp}/out", "missing.toml"),
    case("generate {tmp}/folder --out {tmp}/out", "folder"),
    case("generate {tmp}/folder.toml --out {tmp}/out", "folder.toml"),
    case("generate {tmp}/binary.toml --out {tmp}/out", "binary.toml"),
    case("generate {tmp}/binary.urdf --out {tmp}/out", "binary.urdf"),
    case("generate --urdf {tmp}/binary.urdf --out {tmp}/out", "binary.urdf"),
    case("generate --urdf {tmp}/latin1.urdf --out {tmp}/out", "latin1.urdf"),
    case("generate --urdf {tmp}/missing.urdf --out {tmp}/out", "--urdf"),
    case("generate --urdf {tmp}/folder --out {tmp}/out", "--urdf"),
    case("generate --tip x", "--urdf"),
    case("generate --lock j1 planar2", "--urdf"),
    case("generate --frame link1 planar2", "--urdf"),
    # --- generate: the output folder
    case("generate planar2 --no-compile --out {tmp}/file", "--out"),
    case("generate planar2 --no-compile --out {tmp}/file/below", "--out"),
    case("generate planar2 --no-compile --out {tmp}/taken", "taken/planar2"),
    case("generate planar2 --no-compile --out {tmp}/linked", "linked/planar2"),
    case("generate planar2 --no-compile --out {tmp}/foreign", "foreign/planar2"),
    # --- generate: the environment (build toolchain)
    case("generate planar2 --no-casadi --out {tmp}/out", "KANEGEN_CACHE",
         env={"KANEGEN_CACHE": "{tmp}/file"}),
    case("generate planar2 --no-casadi --out {tmp}/out", "KANEGEN_CC",
         env={"KANEGEN_CC": 'gcc "-O2'}),
    # --- bench (every error before any timing)
    case("bench --repeats 0", "--repeats"),
    case("bench --repeats many", "--repeats"),
    case("bench --rounds -1", "--rounds"),
    case("bench --rounds 0", "--rounds"),
    case("bench --robot nosuch", "--robot"),
    case("bench --robot ../generated", "--robot"),
    case("bench --backend nosuch", "--backend"),
    case("bench --function nosuch", "--function"),
    case("bench --json {tmp}/folder", "--json"),
    case("bench --json {tmp}/file/below.json", "--json"),
    case("bench --markdown {tmp}/file/below.md", "--markdown"),
    # --- paper (every error before any simulation)
    case("paper --dt nan", "--dt"),
    case("paper --dt inf", "--dt"),
    case("paper --dt 0", "--dt"),
    case("paper --dt -1e-4", "--dt"),
    case("paper --dt abc", "--dt"),
    case("paper --dt 30", "--dt"),
    case("paper --dt 1e-9", "--dt"),
    case("paper --duration nan", "--duration"),
    case("paper --duration inf", "--duration"),
    case("paper --duration 1e9", "--duration"),
    case("paper --duration 0", "--duration"),
    case("paper --duration -5", "--duration"),
    case("paper --band nan", "--band"),
    case("paper --band -1", "--band"),
    case("paper --band 0", "--band"),
    case("paper --initial-offset nan", "--initial-offset"),
    case("paper --initial-offset inf", "--initial-offset"),
    case("paper --disturbance-amplitude inf", "--disturbance-amplitude"),
    case("paper --sweep-offsets ,", "--sweep-offsets"),
    case("paper --sweep-offsets ''", "--sweep-offsets"),
    case("paper --sweep-offsets 1,,2", "--sweep-offsets"),
    case("paper --sweep-offsets 1,x", "--sweep-offsets"),
    case("paper --sweep-offsets 1,nan", "--sweep-offsets"),
    case("paper --sweep-duration inf", "--sweep-duration"),
    case("paper --sweep-duration 1e9", "--sweep-duration"),
    case("paper --dt 0.01 --sweep-duration 0.001", "--dt"),
    case("paper --switching sat", "switching"),
    case("paper --switching sat:nan", "switching"),
    case("paper --switching bang", "switching"),
    case("paper --surface-units furlong", "--surface-units"),
    case("paper --out {tmp}/file", "--out"),
    case("paper --out {tmp}/file/below", "--out"),
    case("paper --json {tmp}/folder", "--json"),
    case("paper --json {tmp}/file/below.json", "--json"),
    # --- show
    case("show nosuch --out {tmp}/p.png", "nosuch"),
    case("show planar2 --tip link2 --out {tmp}/p.png", "URDF files only"),
    case("show panda --frame nolink --out {tmp}/p.png", "--frame nolink: no link 'nolink'"),
    case("show planar2 --q 1 --out {tmp}/p.png", "--q"),
    case("show planar2 --q 1,inf --out {tmp}/p.png", "--q"),
    case("show planar2 --q 1,x --out {tmp}/p.png", "--q"),
    case("show planar2 --out {tmp}/folder", "--out"),
    case("show planar2 --out {tmp}/file/below.png", "--out"),
    # --- excite, identify (the data's own errors: tests/test_identification_data.py)
    case("excite planar2 --out {tmp}/x.csv", "no position limits"),
    case("excite planar2 --out {tmp}/folder", "--out"),
    case("excite planar2 --harmonics 0", "--harmonics"),
    case("excite planar2 --periods 1000000 --rate 1e6 --out {tmp}/x.csv", "--periods"),
    case("excite planar2 --period 0 --out {tmp}/x.csv", "--period"),
    case("excite planar2 --seed -1 --out {tmp}/x.csv", "--seed"),
    case("identify planar2 {tmp}/file --regularization 1e300", "--regularization"),
    case("identify planar2 {tmp}/missing.csv", "missing.csv"),
    case("identify planar2 {tmp}/file", "file"),
    case("identify planar2 {tmp}/file --cutoff 0", "--cutoff"),
]


@pytest.fixture
def scratch(tmp_path: Path) -> Path:
    """Files and folders the bad invocations point at."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder.toml").mkdir()
    (tmp_path / "file").write_text("a file\n")
    (tmp_path / "binary.toml").write_bytes(bytes(range(256)))
    (tmp_path / "binary.urdf").write_bytes(b"\x00\xff\xfe<robot" + bytes(range(128, 256)))
    (tmp_path / "latin1.urdf").write_bytes('<robot name="bras_robotisé"><link name="à"/>'
                                           '</robot>'.encode("latin-1"))
    for name in ("taken", "linked", "foreign"):
        (tmp_path / name).mkdir()
    (tmp_path / "taken" / "planar2").write_text("not a package\n")
    (tmp_path / "linked" / "planar2").symlink_to(tmp_path / "folder", target_is_directory=True)
    (tmp_path / "foreign" / "planar2").mkdir()
    (tmp_path / "foreign" / "planar2" / "notes.txt").write_text("mine\n")
    return tmp_path


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if "__pycache__" not in p.parts}


def run_cli(argv: list[str], cwd: Path, env: dict[str, str] | None = None
            ) -> subprocess.CompletedProcess:
    full_env = dict(os.environ, PYTHONPATH=str(REPO), COLUMNS="200", **(env or {}))
    return subprocess.run([sys.executable, "-m", "codegen.cli", *argv], cwd=cwd, env=full_env,
                          capture_output=True, text=True, timeout=300)


def assert_one_line_error(result: subprocess.CompletedProcess, expect: str) -> str:
    """Exit != 0, no traceback, stderr is exactly one ``Error:`` line containing ``expect``."""
    output = result.stdout + result.stderr
    assert result.returncode != 0, f"exit 0 for bad input:\n{output}"
    assert "Traceback" not in output, output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, f"expected one error line, got:\n{result.stderr}"
    assert lines[0].startswith("Error: "), lines[0]
    assert expect in lines[0], f"{expect!r} not named in: {lines[0]}"
    assert len(lines[0]) < 400, f"error line too long ({len(lines[0])} chars)"
    return lines[0]


@pytest.mark.parametrize(("cmd", "expect", "env"), CASES)
def test_bad_input_is_one_line_and_no_work(scratch, cmd, expect, env):
    import shlex

    before = tree(scratch)
    argv = shlex.split(cmd.format(tmp=scratch))
    result = run_cli(argv, scratch, {k: v.format(tmp=scratch) for k, v in env.items()})
    assert_one_line_error(result, expect.format(tmp=scratch))
    assert tree(scratch) == before, f"files created: {sorted(tree(scratch) - before)}"


def test_every_command_is_covered():
    """A new command must get bad-input cases here."""
    from codegen.cli import main

    covered = {c.values[0].split()[0] for c in CASES}
    assert set(main.commands) <= covered, set(main.commands) - covered


def test_error_handler_keeps_exit_codes_and_help(tmp_path):
    ok = run_cli(["paper", "--help"], tmp_path)
    assert ok.returncode == 0 and "--sweep-offsets" in ok.stdout and not ok.stderr
    usage = run_cli(["generate", "--tip"], tmp_path)
    assert usage.returncode == 2
    assert_one_line_error(usage, "--tip")


def test_memory_estimate_bounds_a_paper_run(sim):
    """The estimate the paper command refuses on (before any work) is an upper bound of
    the memory a run really takes, and not a wild one (traced numpy allocations)."""
    import tracemalloc

    from sim import paper

    scenario = paper.PaperScenario(duration=0.5, dt=1e-4, disturbance_amplitude=1.0)
    steps = round(scenario.duration / scenario.dt)
    tracemalloc.start()
    try:
        result = paper.run_paper(scenario, sim)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(result.trajectories["ntsm"]) == steps + 1
    estimate = paper.simulation_bytes(steps, sim.dof)
    assert estimate / 8 < peak <= estimate, (peak, estimate)


def test_check_options_names_the_option():
    from sim import paper

    scenario = paper.PaperScenario()
    paper.check_options(scenario, 60.0, paper.SWEEP_OFFSETS)   # the defaults pass
    cases = {("dt",): dict(dt=float("nan")), ("band",): dict(band=0.0),
             ("duration", "dt"): dict(duration=1e6),
             ("initial_offset",): dict(initial_offset=float("inf"))}
    for options, change in cases.items():
        with pytest.raises(paper.OptionError) as info:
            paper.check_options(paper.PaperScenario(**change))
        assert info.value.options == options
    with pytest.raises(paper.OptionError, match="no offset") as info:
        paper.check_options(scenario, 60.0, ())
    assert info.value.option == "sweep_offsets"
    with pytest.raises(paper.OptionError) as info:
        paper.check_options(scenario, 1e7)
    assert info.value.options == ("sweep_duration", "dt")
