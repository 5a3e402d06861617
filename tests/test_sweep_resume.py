"""A sweep killed with SIGKILL and run again resumes: only missing chunks run, and the table
equals the uninterrupted one bit for bit. Also: the store refuses another study's folder."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from sim.sweep.chunks import run_chunk
from sim.sweep.runner import prepare
from sim.sweep.store import Store, StoreError
from sim.sweep.study import load_study

ROOT = Path(__file__).resolve().parents[1]

STUDY = """\
name = "resume"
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
[parameters]
m2 = { spread = 0.2, distribution = "normal" }
[initial]
offset = { values = [-1.0, 0.5, 2.0] }
"""


def sweep(study: Path, out: Path, **kwargs) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return subprocess.Popen([sys.executable, "-m", "codegen.cli", "sweep", str(study), "--out",
                             str(out), "--workers", "2"], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, **kwargs)


def finish(process: subprocess.Popen) -> None:
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err.decode()


def test_sigkill_then_rerun_equals_uninterrupted(tmp_path):
    study = tmp_path / "resume.toml"
    study.write_text(STUDY, encoding="utf-8")
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    folder, store = prepare(load_study(study), whole)   # uninterrupted, in this process
    for k, (start, stop) in enumerate(store.ranges):
        store.write(k, run_chunk(store.study, folder, start, stop))
    store.finish()

    process = sweep(study, resumed)
    chunks = resumed / "chunks"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and process.poll() is None:
        if len(list(chunks.glob("chunk-*.parquet"))) >= 2:
            break
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)   # the driver and its worker processes
    process.wait(timeout=60)
    before = sorted(p.name for p in chunks.glob("chunk-*.parquet"))
    assert 2 <= len(before) < 12, before   # killed in the middle (12 chunks in all)
    assert not (resumed / "results.parquet").exists()
    stamps = {name: (chunks / name).stat().st_mtime_ns for name in before}

    finish(sweep(study, resumed))
    a = pq.read_table(resumed / "results.parquet")
    assert a.column("run").to_pylist() == list(range(48))
    assert (whole / "results.parquet").read_bytes() == (resumed / "results.parquet").read_bytes()
    # the chunks finished before the kill were not run again
    assert all((chunks / name).stat().st_mtime_ns == stamps[name] for name in before)
    assert not list(chunks.glob(".*.tmp"))
    summary = json.loads((resumed / "summary.json").read_text())   # the command's outputs
    assert summary["ntsm"]["runs"] == summary["fntsm"]["runs"] == 24
    assert (resumed / "settling.png").is_file()


def test_store_refuses_a_folder_of_another_study(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(STUDY, encoding="utf-8")
    Store.open(tmp_path / "out", load_study(path), 4)
    path.write_text(STUDY.replace("seed = 5", "seed = 6"), encoding="utf-8")
    with pytest.raises(StoreError, match="another study"):
        Store.open(tmp_path / "out", load_study(path), 4)


DRIVER = """\
import os
import sys
from pathlib import Path

if __name__ != "__main__":   # imported again: spawn's __mp_main__ in a worker
    with open(os.environ["KANEGEN_TEST_MARK"], "a", encoding="utf-8") as mark:
        mark.write(__name__ + "\\n")
else:
    from sim.sweep.engines import LocalEngine
    from sim.sweep.runner import run_sweep
    from sim.sweep.study import load_study

    run_sweep(load_study(sys.argv[1]), Path(sys.argv[2]), LocalEngine(2))
"""


def test_local_workers_do_not_import_the_drivers_main_module(tmp_path):
    """spawn re-imports the driver's ``__main__`` in every worker (for the command line,
    codegen.cli with click and rich); the local engine's workers do not."""
    script, mark = tmp_path / "driver.py", tmp_path / "mark.txt"
    script.write_text(DRIVER, encoding="utf-8")
    study = tmp_path / "study.toml"
    study.write_text(STUDY.replace("samples = 24", "samples = 8").replace(
        "duration = 4.0", "duration = 0.05"), encoding="utf-8")
    env = {**os.environ, "KANEGEN_TEST_MARK": str(mark), "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, str(script), str(study), str(tmp_path / "out")],
                   env=env, check=True, timeout=300, cwd=ROOT)
    assert (tmp_path / "out" / "results.parquet").is_file()
    assert not mark.exists()


def _short_study(tmp_path: Path, seed: int = 5) -> Path:
    path = tmp_path / f"short-{seed}.toml"
    path.write_text(STUDY.replace("duration = 4.0", "duration = 0.05").replace(
        "seed = 5", f"seed = {seed}"), encoding="utf-8")
    return path


def _run_all(study_path: Path, out: Path) -> Store:
    folder, store = prepare(load_study(study_path), out)
    for k in store.pending():
        store.write(k, run_chunk(store.study, folder, *store.ranges[k]))
    store.finish()
    return store


def test_bad_chunks_are_verified_set_aside_and_rerun(tmp_path):
    """An empty, a truncated, a garbage chunk, one of another study and one holding other
    runs: reopening names each, sets it aside (.bad) and reruns its runs only; the
    results equal the uninterrupted sweep's bit for bit."""
    study = _short_study(tmp_path)
    whole, damaged = tmp_path / "whole", tmp_path / "damaged"
    _run_all(study, whole)
    _run_all(study, damaged)
    _run_all(_short_study(tmp_path, seed=6), tmp_path / "other")
    chunks = damaged / "chunks"
    path = chunks / "chunk-000000.parquet"
    intact = {p.name: p.stat().st_mtime_ns for p in chunks.glob("chunk-*.parquet")}
    (chunks / "chunk-000000.parquet").write_bytes(b"")
    data = (chunks / "chunk-000001.parquet").read_bytes()
    (chunks / "chunk-000001.parquet").write_bytes(data[: len(data) // 2])
    (chunks / "chunk-000002.parquet").write_bytes(bytes(range(256)) * 8)
    (chunks / "chunk-000003.parquet").write_bytes(
        (tmp_path / "other" / "chunks" / "chunk-000003.parquet").read_bytes())
    (chunks / "chunk-000004.parquet").write_bytes((chunks / "chunk-000005.parquet").read_bytes())
    (damaged / "results.parquet").unlink()

    folder, store = prepare(load_study(study), damaged)
    problems = {p.name: problem for p, problem in store.rerun}
    assert sorted(problems) == [f"chunk-00000{k}.parquet" for k in range(5)], problems
    assert all(problems[f"chunk-00000{k}.parquet"].startswith("unreadable") for k in range(3))
    assert "another study" in problems["chunk-000003.parquet"]
    assert "not runs 16..19" in problems["chunk-000004.parquet"]
    assert store.pending() == [0, 1, 2, 3, 4]
    assert (chunks / "chunk-000000.parquet.bad").is_file() and not path.exists()
    for k in store.pending():
        store.write(k, run_chunk(store.study, folder, *store.ranges[k]))
    store.finish()
    assert (whole / "results.parquet").read_bytes() == (damaged / "results.parquet").read_bytes()
    for name, stamp in intact.items():   # the good chunks were not run again
        if int(name[6:12]) > 4:
            assert (chunks / name).stat().st_mtime_ns == stamp
    assert prepare(load_study(study), damaged)[1].rerun == []   # now all good


def test_the_cli_says_which_chunks_it_reruns(tmp_path):
    study = _short_study(tmp_path)
    out = tmp_path / "out"
    _run_all(study, out)
    (out / "chunks" / "chunk-000002.parquet").write_bytes(b"PAR1 garbage")
    env = {**os.environ, "PYTHONPATH": str(ROOT), "COLUMNS": "300"}
    result = subprocess.run([sys.executable, "-m", "codegen.cli", "sweep", str(study), "--out",
                             str(out), "--workers", "1"], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    assert "chunk-000002.parquet: unreadable" in result.stdout
    assert "its runs run again" in result.stdout
    assert pq.read_table(out / "results.parquet").column("run").to_pylist() == list(range(48))


@pytest.mark.parametrize("header", [b"", b"{", b"[1, 2]", b'{"chunk": "x"}', bytes(range(256))])
def test_a_damaged_header_is_written_again(tmp_path, header):
    """sweep.json unreadable: written again and said so; the chunks, which carry the
    study's fingerprint, are kept."""
    study = _short_study(tmp_path)
    out = tmp_path / "out"
    _run_all(study, out)
    (out / "sweep.json").write_bytes(header)
    _, store = prepare(load_study(study), out)
    assert [(p.name, problem.split(" (")[0]) for p, problem in store.rerun] == [
        ("sweep.json", "unreadable")]
    assert store.pending() == []
    assert json.loads((out / "sweep.json").read_text())["chunk"] == 4
