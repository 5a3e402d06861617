"""One function run in a worker process while the generator goes on (the second core).

:func:`generate <codegen.emit.pipeline.generate>` builds the regressor family, which needs
the robot description only, in a worker while it derives the model and builds the other
functions: on two cores the cse stage no longer waits for it (general7: its 2.1 s of
the 4.9 s of derive and cse). The worker is a fresh interpreter (``spawn``: no fork of a
process with threads, the same on every platform); its arguments and result travel
pickled. The result is the same object the call would return here: the generated
bytes do not depend on where it ran (tests/test_generation.py).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


def usable_cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _run(conn, fn: Callable, args: tuple) -> None:
    """The worker's side: send ``("value", fn(*args))`` or ``("error", exception)``."""
    try:
        message = ("value", fn(*args))
    except BaseException as exc:   # sent to the caller, which raises it
        message = ("error", exc)
    try:
        try:
            conn.send(message)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:   # unpicklable
            conn.send(("error", RuntimeError(f"{message[1]!r} ({exc})")))
    except OSError:   # the caller is gone (killed): nobody to answer
        pass
    finally:
        conn.close()


class Pending(Generic[T]):
    """``fn(*args)``, running in a worker process, or computed on :meth:`result` here."""

    def __init__(self, fn: Callable[..., T], *args: object, in_worker: bool) -> None:
        self._call = (fn, args)
        self._process = self._conn = None
        if in_worker:
            context = multiprocessing.get_context("spawn")
            self._conn, child = context.Pipe(duplex=False)
            self._process = context.Process(target=_run, args=(child, fn, args),
                                            name=f"kanegen {fn.__name__}", daemon=True)
            self._process.start()
            child.close()

    @property
    def in_worker(self) -> bool:
        """Whether a worker process computes it (until :meth:`result` or :meth:`close`)."""
        return self._process is not None

    def result(self) -> T:
        """The value (what the call raised is raised here); call it once: the worker is
        gone after."""
        if self._conn is None:
            fn, args = self._call
            return fn(*args)
        try:
            kind, value = self._conn.recv()
        except EOFError:   # the worker died without an answer (killed, out of memory)
            self._process.join(5)
            code = self._process.exitcode
            raise RuntimeError(f"the worker of {self._call[0].__name__} ended without a "
                               f"result (exit code {code})") from None
        finally:
            self.close()
        if kind == "error":
            raise value
        return value

    def close(self) -> None:
        """Stop the worker if it still runs, and release it."""
        if self._process is None:
            return
        process, self._process = self._process, None
        if process.is_alive():
            process.terminate()
        process.join()
        self._conn.close()
