"""The output folder OUT/<robot>: what is replaced, what is refused, staging cleanup,
a killed writer, concurrent writers (issue 12, class 4)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from generation import REPO

from codegen.emit import writer
from codegen.emit.writer import OutputFolderError, atomic_folder

PYTHON = sys.executable


def write_package(out: Path, name: str = "robo", payload: str = "new") -> Path:
    """Write a minimal generated package OUT/name through the atomic writer."""
    with atomic_folder(out / name) as staging:
        (staging / "manifest.json").write_text(json.dumps({"robot": name, "functions": []}))
        (staging / "payload.txt").write_text(payload)
    return out / name


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


# --------------------------------------------------------------------------- what is replaced
def test_previous_package_is_replaced(tmp_path):
    write_package(tmp_path, payload="old")
    write_package(tmp_path, payload="new")
    assert (tmp_path / "robo" / "payload.txt").read_text() == "new"
    assert listing(tmp_path) == ["robo"]


def test_previous_package_is_replaced_without_rename_exchange(tmp_path, monkeypatch):
    """The two-rename fallback (kernels or file systems without RENAME_EXCHANGE)."""
    monkeypatch.setattr(writer, "_exchange", lambda a, b: False)
    write_package(tmp_path, payload="old")
    write_package(tmp_path, payload="new")
    assert (tmp_path / "robo" / "payload.txt").read_text() == "new"
    assert listing(tmp_path) == ["robo"]


def test_empty_folder_is_replaced(tmp_path):
    (tmp_path / "robo").mkdir()
    write_package(tmp_path)
    assert (tmp_path / "robo" / "payload.txt").read_text() == "new"


def test_swap_cut_short_is_repaired(tmp_path):
    """A crash between the two renames leaves only .robo.old: the next run restores it."""
    write_package(tmp_path, payload="old")
    os.rename(tmp_path / "robo", tmp_path / ".robo.old")
    writer.recover(tmp_path / "robo")
    assert (tmp_path / "robo" / "payload.txt").read_text() == "old"
    assert listing(tmp_path) == ["robo"]


def test_error_in_body_leaves_previous_package_and_no_staging(tmp_path):
    write_package(tmp_path, payload="old")
    with pytest.raises(RuntimeError, match="injected"), atomic_folder(tmp_path / "robo") as st:
        (st / "half.txt").write_text("x")
        raise RuntimeError("injected")
    assert (tmp_path / "robo" / "payload.txt").read_text() == "old"
    assert listing(tmp_path) == ["robo"]


# --------------------------------------------------------------------------- what is refused
def _refused(tmp_path: Path, match: str) -> str:
    with pytest.raises(OutputFolderError, match=match) as info:
        write_package(tmp_path)
    message = str(info.value)
    assert "\n" not in message and str(tmp_path / "robo") in message
    return message


def test_file_at_target_is_refused_not_moved(tmp_path):
    (tmp_path / "robo").write_text("mine")
    assert "is a file" in _refused(tmp_path, "remove it or choose another --out")
    assert (tmp_path / "robo").read_text() == "mine"
    assert listing(tmp_path) == ["robo"], "moved aside or staging left"
    # and it stays refused, with the same message, on every later run (no .robo.old state)
    _refused(tmp_path, "is a file")


def test_symlink_at_target_is_refused_and_left(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "keep.txt").write_text("keep")
    out = tmp_path / "out"
    out.mkdir()
    (out / "robo").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(OutputFolderError, match="is a symlink"):
        write_package(out)
    assert (out / "robo").is_symlink() and listing(elsewhere) == ["keep.txt"]
    assert listing(out) == ["robo"]


def test_dangling_symlink_at_target_is_refused(tmp_path):
    (tmp_path / "robo").symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputFolderError, match="is a symlink"):
        write_package(tmp_path)
    assert not (tmp_path / "nowhere").exists()


def test_foreign_folder_at_target_is_refused(tmp_path):
    (tmp_path / "robo").mkdir()
    (tmp_path / "robo" / "thesis.tex").write_text("years of work")
    _refused(tmp_path, "not a generated package")
    assert listing(tmp_path / "robo") == ["thesis.tex"]


def test_package_of_another_robot_at_target_is_refused(tmp_path):
    write_package(tmp_path, "other")
    os.rename(tmp_path / "other", tmp_path / "robo")
    _refused(tmp_path, "not a generated package of 'robo'")


@pytest.mark.parametrize("name", ["../escape", "a/b", ".hidden", "..", "", "x\0y"])
def test_robot_name_must_be_one_plain_component(tmp_path, name):
    out = tmp_path / "out"
    with pytest.raises(OutputFolderError, match="not a plain folder name"):
        writer.package_folder(out, name)
    if name and "\0" not in name and "/" not in name:
        with pytest.raises(OutputFolderError, match="not a plain folder name"):
            write_package(out, name)
    assert listing(tmp_path) == [], "something was created"


def test_out_is_a_file(tmp_path):
    (tmp_path / "out").write_text("")
    with pytest.raises(OutputFolderError, match=r"out is a file, not a folder"):
        write_package(tmp_path / "out")


def test_out_below_a_file(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputFolderError, match=r"is below .*file, which is a file"):
        write_package(tmp_path / "file" / "deeper" / "out")


def test_out_not_writable_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(writer.os, "access", lambda path, mode: False)
    with pytest.raises(OutputFolderError, match="is not writable; choose another --out"):
        write_package(tmp_path)
    assert listing(tmp_path) == []


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_read_only_for_real(tmp_path):
    (tmp_path / "ro").mkdir(mode=0o555)
    with pytest.raises(OutputFolderError, match="not writable"):
        write_package(tmp_path / "ro")


# --------------------------------------------------------------------------- staging cleanup
def test_stale_staging_is_removed_and_live_staging_is_kept(tmp_path):
    dead = tmp_path / ".robo.staging-999999-abcd"
    dead.mkdir()
    (dead / "manifest.json").write_text(json.dumps({"robot": "robo", "functions": []}))
    live = tmp_path / ".other.staging-1-efgh"
    live.mkdir()
    with writer._flock(live):   # as its (live) writer holds it
        write_package(tmp_path)
        assert listing(tmp_path) == [".other.staging-1-efgh", "robo"]
    write_package(tmp_path)
    assert listing(tmp_path) == ["robo"]


def test_staging_is_never_taken_for_a_package(tmp_path):
    with atomic_folder(tmp_path / "robo") as staging:
        (staging / "manifest.json").write_text(json.dumps({"robot": "robo", "functions": []}))
        assert staging.name.startswith(".robo.staging-")
        assert not (tmp_path / "robo").exists()
    assert listing(tmp_path) == ["robo"]


# --------------------------------------------------------------------------- processes
CHILD = """
import os, signal, sys, time
from pathlib import Path
import codegen.emit.pipeline as pipeline
from codegen.cli import main

out, mode = Path(sys.argv[1]), sys.argv[2]
real = pipeline.programs_of

def slow(model, *args):
    (out.parent / f"ready-{os.getpid()}").write_text("")
    if mode == "hang":
        if os.environ.get("SIGTERM_DEFAULT"):
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
        time.sleep(600)
    else:   # barrier: wait until both writers are inside their staging folders
        deadline = time.monotonic() + 120
        while len(list(out.parent.glob("ready-*"))) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
    return real(model, *args)

pipeline.programs_of = slow
main(["generate", "planar2", "--no-compile", "--no-casadi", "--out", str(out)])
"""


def _child(out: Path, mode: str, **env_vars: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO), **env_vars)
    return subprocess.Popen([PYTHON, "-c", CHILD, str(out), mode], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(predicate, what: str, seconds: float = 120) -> None:
    deadline = time.monotonic() + seconds
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _generate(out: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([PYTHON, "-m", "codegen.cli", "generate", "planar2", "--no-compile",
                           "--no-casadi", "--out", str(out)], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=600)


def _start_hanging_child(out: Path, **env_vars: str) -> subprocess.Popen:
    child = _child(out, "hang", **env_vars)
    _wait_for(lambda: any(out.parent.glob("ready-*")) or child.poll() is not None,
              "the child to start generating")
    assert child.poll() is None, child.communicate()
    return child


def test_sigterm_unwinds_and_removes_its_staging(tmp_path):
    out = tmp_path / "out"
    child = _start_hanging_child(out)
    assert any(p.name.startswith(".planar2.staging-") for p in out.iterdir())
    child.send_signal(signal.SIGTERM)
    stdout, stderr = child.communicate(timeout=60)
    assert child.returncode == 128 + signal.SIGTERM, stderr
    assert "Traceback" not in stdout + stderr
    assert [line for line in stderr.splitlines() if line.strip()] == [
        "Error: terminated (SIGTERM)"]
    assert listing(out) == [], "staging left behind"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_killed_generate_leaves_staging_that_the_next_run_removes(tmp_path, sig):
    """Killed with no chance to clean up (SIGKILL; SIGTERM with the default action, as
    for a process that is not the CLI's main): the next run removes the staging."""
    out = tmp_path / "out"
    child = _start_hanging_child(out, SIGTERM_DEFAULT="1")
    try:
        staging = [p.name for p in out.iterdir() if p.name.startswith(".planar2.staging-")]
        assert len(staging) == 1, listing(out)
        # a run while the writer is alive keeps its staging folder
        done = _generate(out)
        assert done.returncode == 0, done.stderr
        assert listing(out) == sorted([*staging, "planar2"])
    finally:
        child.send_signal(sig)
        child.communicate(timeout=60)
    assert child.returncode == -sig
    assert listing(out) == sorted([*staging, "planar2"]), "the kill left no staging folder?"
    done = _generate(out)
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert listing(out) == ["planar2"]
    assert writer.is_package(out / "planar2", "planar2")


def test_two_concurrent_writers_of_one_robot(tmp_path):
    out = tmp_path / "out"
    children = [_child(out, "barrier") for _ in range(2)]
    results = [c.communicate(timeout=600) for c in children]
    for child, (stdout, stderr) in zip(children, results, strict=True):
        assert child.returncode == 0, stderr
        assert "Traceback" not in stderr + stdout
    assert len(list(tmp_path.glob("ready-*"))) == 2, "the writers did not overlap"
    assert listing(out) == ["planar2"], "stray folder left"
    assert writer.is_package(out / "planar2", "planar2")
    files = listing(out / "planar2")
    assert {"__init__.py", "manifest.json", "planar2.c", "planar2.h"} <= set(files)
