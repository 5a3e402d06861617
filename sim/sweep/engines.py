"""Engines: who runs the chunks. Local processes on this machine, or Ray tasks on a cluster.

Both call the same :func:`sim.sweep.chunks.run_chunk` and hand each finished chunk's table
to ``on_chunk`` in the driver, which stores it (:mod:`sim.sweep.store`); an engine never
writes results itself, so a chunk lost with its worker is simply run again.

- :class:`LocalEngine`: a :class:`concurrent.futures.ProcessPoolExecutor` of one process
  per available CPU (``spawn``: no state inherited from the driver); each process imports
  :mod:`sim.sweep.chunks` only (not the driver's ``__main__``, for the command line
  ``codegen.cli`` and its dependencies, a second of start-up per process) and loads the
  kernel once (compiled once per machine into the kanegen cache).
- :class:`RayEngine`: one Ray task per chunk on the cluster at ``address`` (``ray.init``'s
  address, e.g. ``auto`` or ``ray://head:10001``), or on a local Ray instance without one.
  The code reaches the workers through the job's runtime environment, with no shared file
  system: ``py_modules`` ships the ``codegen`` and ``sim`` packages and the robot's
  generated folder (its C sources and manifest; each node compiles them on first use
  into its own kanegen cache). The nodes need the third-party dependencies (numpy, scipy,
  pyarrow, ray) and a C compiler. A task whose worker dies is retried by Ray
  (``max_retries``); the driver stores a chunk once, when its result arrives.
"""

from __future__ import annotations

import concurrent.futures as futures
import contextlib
import importlib.util
import multiprocessing
import os
import signal
import sys
import types
from collections.abc import Callable, Sequence
from pathlib import Path

import pyarrow as pa

from sim.sweep.chunks import run_chunk
from sim.sweep.study import Study


class EngineError(RuntimeError):
    """A chunk failed for good (its error, on one line, naming the chunk)."""


#: ``on_chunk(k, table)``: chunk k finished.
OnChunk = Callable[[int, pa.Table], None]
#: Ray retries of a chunk whose worker died (system failures; exceptions are not retried).
MAX_RETRIES = 5


def available_cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:   # not Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def _bare_main():
    """While workers are spawned, ``__main__`` is an empty module: ``spawn`` re-imports the
    driver's main module in every child (``python -m codegen.cli`` / ``kanegen``: the
    whole command line with click and rich), which a worker never uses."""
    main = sys.modules.get("__main__")
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        if main is not None:
            sys.modules["__main__"] = main


def _ignore_interrupt() -> None:
    """A worker leaves Ctrl-C (SIGINT, sent to the whole process group) to the driver,
    which stops the sweep and says how to resume it; the chunks running then finish."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextlib.contextmanager
def _spawned_ignoring_interrupts():
    """Processes started in this block ignore SIGINT from their first instruction: the
    driver ignores it while they are spawned (an ignored signal stays ignored across
    ``exec``, and Python then installs no handler of its own). :func:`_ignore_interrupt`
    alone acts only once a worker has imported its modules: a Ctrl-C while one was still
    starting printed its KeyboardInterrupt traceback. A Ctrl-C within the block itself
    is not seen; outside the main thread (no signal handlers there) nothing changes."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class LocalEngine:
    """Chunks on ``workers`` local processes (default: every available CPU)."""

    name = "local"

    def __init__(self, workers: int | None = None):
        self.workers = workers or available_cpus()

    def run(self, study: Study, folder: Path, chunks: Sequence[tuple[int, int, int]],
            on_chunk: OnChunk) -> None:
        """Run ``chunks`` (``(k, start, stop)``) and call ``on_chunk`` as each finishes."""
        if not chunks:
            return
        context = multiprocessing.get_context("spawn")
        with futures.ProcessPoolExecutor(min(self.workers, len(chunks)), mp_context=context,
                                         initializer=_ignore_interrupt) as pool:
            # the workers start on the first submissions
            with _bare_main(), _spawned_ignoring_interrupts():
                pending = {pool.submit(run_chunk, study, str(folder), start, stop): k
                           for k, start, stop in chunks}
            try:
                for done in futures.as_completed(pending):
                    k = pending[done]
                    try:
                        table = done.result()
                    except Exception as exc:   # the chunk's error, or a worker that died
                        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                        raise EngineError(f"chunk {k}: {message}") from None
                    on_chunk(k, table)
            except BaseException:
                for future in pending:
                    future.cancel()
                raise


def _shipped_folder(name: str, robot: str, fallback: str) -> str:
    """The generated folder shipped as the py_module ``name`` (on a Ray worker), else
    ``fallback`` (the driver's path, e.g. on the driver's own node)."""
    spec = importlib.util.find_spec(name)
    for location in (spec.submodule_search_locations or []) if spec else []:
        manifest = Path(location) / "manifest.json"
        if manifest.is_file() and f'"robot": "{robot}"' in manifest.read_text("utf-8"):
            return location
    return fallback


def _ray_chunk(study: Study, name: str, robot: str, folder: str, start: int,
               stop: int) -> pa.Table:
    return run_chunk(study, _shipped_folder(name, robot, folder), start, stop)


def runtime_env(folder: Path) -> dict:
    """The Ray runtime environment that carries kanegen and the robot's generated folder."""
    import codegen
    import sim

    return {"py_modules": [str(Path(codegen.__file__).parent), str(Path(sim.__file__).parent),
                           str(Path(folder).resolve())],
            "env_vars": {k: os.environ[k] for k in ("KANEGEN_CC", "KANEGEN_CACHE")
                         if k in os.environ}}


class RayEngine:
    """Chunks as Ray tasks on the cluster at ``address`` (a local instance without one).

    ``num_cpus`` applies to a local instance only. The engine connects on first use and
    disconnects in :meth:`close` (a local instance is stopped then).
    """

    name = "ray"

    def __init__(self, address: str | None = None, num_cpus: int | None = None):
        self.address = address
        self.num_cpus = num_cpus
        self.workers = 0
        self._connected_folder: Path | None = None

    def connect(self, folder: Path) -> None:
        import ray

        if self._connected_folder is not None:
            return
        options = {"address": self.address} if self.address else {
            "num_cpus": self.num_cpus or available_cpus(), "include_dashboard": False}
        ray.init(**options, runtime_env=runtime_env(folder), log_to_driver=False,
                 logging_level="ERROR", configure_logging=True)
        self.workers = int(ray.cluster_resources().get("CPU", 1))
        self._connected_folder = Path(folder)

    def run(self, study: Study, folder: Path, chunks: Sequence[tuple[int, int, int]],
            on_chunk: OnChunk) -> None:
        import ray

        self.connect(folder)
        task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(
            _ray_chunk)
        study_ref = ray.put(study)
        folder = Path(folder).resolve()
        pending = {task.remote(study_ref, folder.name, study_robot(folder), str(folder),
                               start, stop): k for k, start, stop in chunks}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    k = pending.pop(ref)
                    try:
                        table = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:   # the chunk's own error
                        cause = exc.cause if isinstance(exc.cause, Exception) else exc
                        raise EngineError(f"chunk {k}: {str(cause).splitlines()[-1]}") from None
                    except ray.exceptions.RayError as exc:   # retries exhausted, cluster gone
                        raise EngineError(f"chunk {k}: {type(exc).__name__}: "
                                          f"{str(exc).splitlines()[0]}") from None
                    on_chunk(k, table)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise

    def close(self) -> None:
        import ray

        if self._connected_folder is not None:
            ray.shutdown()
            self._connected_folder = None


def study_robot(folder: Path) -> str:
    """The robot name recorded in a generated folder's manifest."""
    from sim.loader import read_manifest

    return read_manifest(Path(folder)).robot


#: What to install for :class:`RayEngine` (the package's ``ray`` extra).
RAY_INSTALL = 'pip install "kanegen[ray]"'


def ray_missing() -> str | None:
    """Why the Ray engine cannot run here (Ray is not installed, with the fix), or None."""
    try:
        import ray  # noqa: F401
    except ImportError as exc:
        return f"the ray engine needs Ray ({exc}): {RAY_INSTALL}"
    return None


def make_engine(name: str, address: str | None = None, workers: int | None = None):
    """``"local"`` or ``"ray"``; :class:`EngineError` when Ray is not installed."""
    if name == "local":
        if address:
            raise ValueError("--address: only with --engine ray")
        return LocalEngine(workers)
    if name == "ray":
        missing = ray_missing()
        if missing:
            raise EngineError(missing)
        return RayEngine(address, workers)
    raise ValueError(f"--engine: expected local or ray, got {name!r}")
