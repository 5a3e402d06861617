"""``kanegen cache`` and :func:`sim.toolchain.prune.prune`: old entries go, new and busy stay."""

from __future__ import annotations

import fcntl
import os
import time

from click.testing import CliRunner

from codegen.cli import main
from sim.toolchain import cached_build
from sim.toolchain.compiler import Kind
from sim.toolchain.key import SourceText
from sim.toolchain.prune import entries, prune

DAY = 86400.0


def _build(root, name, body):
    src = SourceText("unit.c", f"int kanegen_test_{name}(void) {{ return {body}; }}\n")
    return cached_build(name, [src], kind=Kind.SHARED, cache_dir=root)


def _age(artefact, days):
    """Make ``artefact``'s entry look built ``days`` ago."""
    stamp = time.time() - days * DAY
    for p in artefact.path.parent.iterdir():
        os.utime(p, (stamp, stamp))


def test_prune_removes_only_the_old_entries_and_skips_a_busy_one(tmp_path):
    old, busy, new = (_build(tmp_path, n, i) for i, n in enumerate(["old", "busy", "new"]))
    _age(old, 40)
    _age(busy, 40)
    listed = entries(tmp_path)
    assert {e.name for e in listed} == {"old", "busy", "new"}
    assert all(e.size > 0 for e in listed)
    fd = os.open(busy.path.parent / ".lock", os.O_RDWR | os.O_CREAT, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX)   # a build of that key under way
    try:
        removed = prune(30, tmp_path)
    finally:
        os.close(fd)
    assert [e.name for e in removed] == ["old"]
    assert not old.path.parent.exists()
    assert busy.path.exists() and new.path.exists()
    assert not [p for p in (tmp_path / "old").iterdir()]       # nothing left aside
    again = _build(tmp_path, "old", 0)                          # rebuilt on next use
    assert again.path.exists()


def test_the_cache_command_lists_and_prunes(tmp_path, monkeypatch):
    monkeypatch.setenv("KANEGEN_CACHE", str(tmp_path))
    _age(_build(tmp_path, "stale", 1), 10)
    _build(tmp_path, "fresh", 2)
    run = CliRunner().invoke(main, ["cache"])
    assert run.exit_code == 0, run.output
    text = " ".join(run.output.split())   # rich wraps at the terminal's width
    assert "2 entries" in text and "stale" in text and "fresh" in text
    run = CliRunner().invoke(main, ["cache", "--prune-older-than", "7"])
    assert run.exit_code == 0, run.output
    assert "removed 1 entries built more than 7 days ago" in " ".join(run.output.split())
    assert [e.name for e in entries(tmp_path)] == ["fresh"]


def test_an_unsafe_cache_is_one_error_line(tmp_path, monkeypatch):
    kept = _build(tmp_path, "x", 3)
    os.chmod(tmp_path, 0o777)
    monkeypatch.setenv("KANEGEN_CACHE", str(tmp_path))
    run = CliRunner().invoke(main, ["cache", "--prune-older-than", "0"])
    assert run.exit_code == 1
    assert "writable by others" in run.output and "Traceback" not in run.output
    assert kept.path.exists()                                   # nothing removed
