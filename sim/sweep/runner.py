"""A sweep end to end: the robot's package, the chunking, the engine, the store.

:func:`run_sweep` opens (or resumes) the results folder, runs the chunks that have no
file on the engine, stores each as it arrives, and writes ``results.parquet``. The same
command after a kill resumes: only the missing chunks run, and the table is the same
(each run's values depend on the study and its index only, :mod:`sim.sweep.sampling`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

from codegen.paths import GENERATED
from sim.loader import read_manifest
from sim.sweep.store import Store
from sim.sweep.study import Study, StudyError, _error, check_against_robot

#: Work per chunk: steps × dof² (a kernel step costs roughly dof² operations). 5e7 is a
#: few seconds of one core: Ray's per-task cost (milliseconds) is well under 1 %.
CHUNK_WORK = 5e7
#: At least this many chunks per sweep when the runs allow: the last wave of chunks
#: leaves cores idle for up to one chunk's time, ≤ 1/64 of the sweep on 2 cores with 64
#: chunks (16 chunks left a ~6 % idle tail); also the progress bar's resolution.
MIN_CHUNKS = 64
#: ... but no fewer runs per chunk than this (full SIMD batches, per-chunk costs < 1 %).
MIN_RUNS = 32
MAX_CHUNK = 2000


def resolve_package(study: Study, out: Path) -> Path:
    """The generated folder of the study's robot.

    A name with a folder ``generated/<name>/`` is that; otherwise ``robot`` is a
    description file relative to the study file, generated (once, atomically) into
    ``OUT/package/<name>/``; a stale one is generated again.
    """
    shipped = GENERATED / study.robot
    if (shipped / "manifest.json").is_file():
        return shipped
    description = Path(study.folder) / study.robot
    if not description.is_file():
        raise _error(study.source, "robot", f"{study.robot!r} is neither a generated robot "
                                            f"(generated/<name>/) nor a file beside the study; "
                                            "give a shipped name or a description's path")
    from codegen.loaders import RobotSpecError, load_robot
    from codegen.manifest import ManifestError
    from sim.loader import StaleGenerationError, check_fresh

    try:
        robot = load_robot(str(description))
    except RobotSpecError as exc:
        raise StudyError(str(exc)) from None
    folder = out / "package" / robot.name
    if (folder / "manifest.json").is_file():
        try:
            check_fresh(folder, read_manifest(folder))
            return folder
        except (StaleGenerationError, ManifestError):   # changed, or a corrupted manifest
            pass
    from codegen.emit import generate

    generate(robot, out / "package", backends=())
    return folder


def base_columns(manifest) -> int | None:
    """The width of the package's ``base_passivity_regressor`` (None without one)."""
    if "base_passivity_regressor" not in manifest.function_names:
        return None
    return int(manifest.function("base_passivity_regressor").outputs[0].shape[-1])


def auto_chunk(study: Study, dof: int) -> int:
    """Runs per chunk: the study's ``chunk``, else about :data:`CHUNK_WORK` of work, at
    least :data:`MIN_CHUNKS` chunks of at least :data:`MIN_RUNS` runs where the runs
    allow. Depends on the study only (and a resumed sweep keeps its recorded size)."""
    if study.chunk:
        return study.chunk
    size = max(1, min(MAX_CHUNK, round(CHUNK_WORK / (study.steps * dof * dof))))
    return max(1, min(size, max(MIN_RUNS, math.ceil(study.runs / MIN_CHUNKS))))


def prepare(study: Study, out: Path) -> tuple[Path, Store]:
    """The package folder and the opened store, the study checked against the robot."""
    out = Path(out)
    folder = resolve_package(study, out)
    manifest = read_manifest(folder)
    check_against_robot(study, manifest.dof, list(manifest.param_names),
                        base_columns(manifest))
    return folder, Store.open(out, study, auto_chunk(study, manifest.dof))


def run_sweep(study: Study, out: Path, engine, on_progress: Callable[[int, int], None]
              | None = None, prepared: tuple[Path, Store] | None = None) -> Path:
    """Run (or finish) ``study`` into ``out``; the path of ``results.parquet``.

    ``on_progress(done_runs, total_runs)`` is called at the start and after each chunk.
    """
    folder, store = prepared or prepare(study, out)
    done_runs = sum(stop - start for k, (start, stop) in enumerate(store.ranges)
                    if k in store.done())
    if on_progress:
        on_progress(done_runs, study.runs)
    chunks = [(k, *store.ranges[k]) for k in store.pending()]

    def on_chunk(k: int, table) -> None:
        nonlocal done_runs
        store.write(k, table)
        done_runs += table.num_rows
        if on_progress:
            on_progress(done_runs, study.runs)

    engine.run(study, folder, chunks, on_chunk)
    return store.finish()
