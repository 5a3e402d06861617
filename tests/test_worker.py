"""codegen.emit.worker: a call in a worker process, its value, error and end."""

from __future__ import annotations

import math
import os
import time

import pytest
from generation import GENERATED, diff_folders, folder_bytes

import codegen.emit.pipeline as pipeline
from codegen.emit import generate
from codegen.emit.worker import Pending
from codegen.loaders import load_robot


def test_the_value_comes_from_another_process():
    pending = Pending(os.getpid, in_worker=True)
    assert pending.in_worker
    assert pending.result() != os.getpid()
    assert not pending.in_worker   # gone after its result


def test_here_without_a_worker():
    pending = Pending(math.sqrt, 4.0, in_worker=False)
    assert not pending.in_worker
    assert pending.result() == 2.0


def test_what_the_call_raises_is_raised_here():
    with pytest.raises(ValueError, match="math domain error"):
        Pending(math.sqrt, -1.0, in_worker=True).result()


def test_a_worker_that_dies_without_an_answer_is_one_error():
    with pytest.raises(RuntimeError, match=r"_exit ended without a result \(exit code 3\)"):
        Pending(os._exit, 3, in_worker=True).result()


def test_close_stops_a_running_call():
    pending = Pending(time.sleep, 600, in_worker=True)
    pid = pending._process.pid
    os.kill(pid, 0)   # running
    pending.close()   # would wait 600 s if it did not stop the worker
    assert not pending.in_worker
    with pytest.raises(ProcessLookupError):   # killed and reaped, not left running
        os.kill(pid, 0)


def test_the_regressor_family_from_a_worker_gives_the_same_package(tmp_path, monkeypatch):
    """generate(parallel=True) builds the regressor family in a worker (here from one
    joint on): the package is byte for byte the checked-in one (made in-process by the
    up-to-date test's generation, and by `kanegen generate` in a worker)."""
    workers = []

    class Spy(Pending):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            workers.append(self.in_worker)

    monkeypatch.setattr(pipeline, "PARALLEL_FROM_DOF", 1)
    monkeypatch.setattr(pipeline, "usable_cpus", lambda: 2)
    monkeypatch.setattr(pipeline, "Pending", Spy)
    report = generate(load_robot("qianjiang3"), tmp_path, parallel=True)
    assert workers == [True]
    assert diff_folders(folder_bytes(GENERATED / "qianjiang3"),
                        folder_bytes(report.folder)) == ""


def test_a_script_without_a_main_guard_is_not_run_again(tmp_path):
    """The worker is no multiprocessing child: the caller's script does not run in it."""
    import subprocess
    import sys

    from generation import REPO

    script = tmp_path / "script.py"
    marks = tmp_path / "marks"
    script.write_text(
        "import os\n"
        "from codegen.emit.worker import Pending\n"
        f"open({str(marks)!r}, 'a').write('run\\n')\n"
        "print(Pending(os.getpid, in_worker=True).result() != os.getpid())\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)}, timeout=120)
    assert done.stdout.strip() == "True", done.stderr
    assert marks.read_text() == "run\n"


def test_sympy_sums_and_products_come_back_equal():
    import sympy as sp

    x, y, z = sp.symbols("x y z", real=True)
    expr = (x + 2 * y - z / 3) ** 3 * sp.sin(x * y) + x * y * z
    back = Pending(sp.expand, expr, in_worker=True).result()
    assert back == sp.expand(expr) and hash(back) == hash(sp.expand(expr))
    assert sp.srepr(back) == sp.srepr(sp.expand(expr))
