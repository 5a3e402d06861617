"""The engines give the same table bit for bit; a Ray worker killed mid-chunk costs a retry.

One local Ray instance (2 CPUs, started by the fixture) serves the module. No timing
assertion: the waits are generous and only bound a hang.
"""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

pytest.importorskip("ray")

from sim.sweep.chunks import run_chunk
from sim.sweep.engines import LocalEngine, RayEngine
from sim.sweep.runner import prepare, run_sweep
from sim.sweep.study import load_study

# 10 s runs (1e5 steps) in chunks of 6: each chunk takes long enough to be caught running.
STUDY = """\
name = "engines"
robot = "planar2"
seed = 11
samples = 9
duration = 10.0
dt = 1e-4
band = 0.1
chunk = 6
[gains]
c = [55.0, 58.0]
beta = [22.0, 15.0]
k = 10.0
units = "deg"
[parameters]
m1 = { spread = 0.2 }
m2 = { spread = 0.2 }
[initial]
offset = { spread = 3.0 }
[disturbance]
amplitude = { center = 2.0, spread = 2.0 }
"""


# One chunk of 8 runs of 20 s (2·10⁵ steps each): long enough to be caught running even
# with the SIMD kernel on a quiet machine.
KILL_STUDY = STUDY.replace('name = "engines"', 'name = "kill"').replace(
    "samples = 9", "samples = 4").replace("duration = 10.0", "duration = 20.0").replace(
    "chunk = 6", "chunk = 8")


def identical(a: pa.Table, b: pa.Table) -> bool:
    """Same schema and the same bits in every column (NaN included)."""
    if a.schema != b.schema or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x = a.column(name).to_numpy(zero_copy_only=False)
        y = b.column(name).to_numpy(zero_copy_only=False)
        if x.dtype == np.float64:
            x, y = x.view(np.int64), y.view(np.int64)
        if not np.array_equal(x, y):
            return False
    return True


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "engines.toml"
    path.write_text(STUDY, encoding="utf-8")
    return load_study(path)


@pytest.fixture(scope="module")
def local_table(study, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    return pq.read_table(run_sweep(study, out, LocalEngine(2)))


@pytest.fixture(scope="module")
def ray_engine():
    engine = RayEngine(num_cpus=2)
    yield engine
    engine.close()


def test_local_engine_equals_one_process(study, local_table, tmp_path):
    folder, store = prepare(study, tmp_path)
    chunks = [run_chunk(study, folder, start, stop) for start, stop in store.ranges]
    assert identical(pa.concat_tables(chunks), local_table)
    assert local_table.num_rows == study.runs == 18
    assert local_table.column("run").to_pylist() == list(range(18))
    assert not any(local_table.column("diverged").to_pylist())
    e_max = local_table.column("e_max_joint2").to_numpy()
    offsets = np.abs(local_table.column("offset_joint2").to_numpy())
    assert np.all(e_max >= offsets - 1e-9)   # the error starts at the offset


def test_ray_engine_equals_local_bit_for_bit(study, local_table, ray_engine, tmp_path):
    path = run_sweep(study, tmp_path, ray_engine)
    assert identical(pq.read_table(path), local_table)


def _busy_ray_workers() -> list[int]:
    """PIDs of Ray workers executing a chunk (their process title is ray::_ray_chunk)."""
    listing = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True,
                             check=True).stdout
    return [int(line.split(None, 1)[0]) for line in listing.splitlines()
            if "ray::_ray_chunk" in line and "ps -eo" not in line]


def test_killed_ray_worker_costs_a_retry_not_a_row(ray_engine, tmp_path):
    path = tmp_path / "kill.toml"
    path.write_text(KILL_STUDY, encoding="utf-8")
    study = load_study(path)
    folder, store = prepare(study, tmp_path / "reference")
    assert store.ranges == [(0, 8)]
    reference = run_chunk(study, folder, 0, 8)
    killed: list[int] = []
    stop = threading.Event()

    def killer() -> None:
        deadline = time.monotonic() + 120
        while not stop.is_set() and time.monotonic() < deadline and not killed:
            busy = _busy_ray_workers()
            if busy:
                os.kill(busy[0], signal.SIGKILL)
                killed.append(busy[0])
            time.sleep(0.02)

    thread = threading.Thread(target=killer)
    thread.start()
    try:
        path = run_sweep(study, tmp_path / "ray", ray_engine)
    finally:
        stop.set()
        thread.join()
    assert killed, "no Ray worker was seen running a chunk"
    table = pq.read_table(path)
    runs = table.column("run").to_pylist()
    assert runs == list(range(study.runs))   # complete, no duplicates
    assert identical(table, reference)


def test_ray_workers_use_the_package_shipped_in_the_runtime_env(ray_engine, study, tmp_path):
    import ray

    from sim.sweep.engines import _shipped_folder

    folder, _ = prepare(study, tmp_path)
    ray_engine.connect(folder)
    where = ray.get(ray.remote(_shipped_folder).remote("planar2", "planar2", str(folder)))
    assert Path(where).resolve() != Path(folder).resolve()
    assert (Path(where) / "manifest.json").is_file() and "runtime_resources" in where


def test_workers_are_spawned_ignoring_interrupts():
    """A process started while the local engine spawns its workers ignores SIGINT from its
    start (Python keeps an inherited SIG_IGN), so a Ctrl-C while a worker still imports
    prints no traceback from it; outside the block, a new interpreter handles SIGINT, and
    the driver's own handler is back."""
    import sys

    from sim.sweep.engines import _spawned_ignoring_interrupts

    probe = [sys.executable, "-c", "import signal; h = signal.getsignal(signal.SIGINT); "
             "print('ignored' if h == signal.SIG_IGN else h.__name__)"]
    before = signal.getsignal(signal.SIGINT)
    with _spawned_ignoring_interrupts():
        inside = subprocess.run(probe, capture_output=True, text=True, check=True).stdout
    outside = subprocess.run(probe, capture_output=True, text=True, check=True).stdout
    assert inside.strip() == "ignored" and outside.strip() == "default_int_handler"
    assert signal.getsignal(signal.SIGINT) is before
