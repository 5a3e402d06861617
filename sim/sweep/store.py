"""A sweep's results folder: one atomic Parquet file per finished chunk, resumable.

Layout of ``OUT/``::

    sweep.json                 the study's fingerprint, run count and chunk size
    chunks/chunk-000042.parquet   runs [42·size, 43·size), written atomically
    results.parquet            every run, sorted by run index (after the last chunk)

A chunk file is written to a temporary name in the same folder, flushed to disk and
renamed over its final name (``os.replace`` is atomic on POSIX), so a file under its final
name is always complete: a killed sweep leaves whole chunks and at most a temporary file,
which the next run deletes. Resuming = running the chunks that have no file. The folder
belongs to one study: a different fingerprint (another seed, another spread, ...) is an
error naming the folder, not a silent mix.

A disk fault or an interrupted copy can still leave a chunk file empty, truncated or
garbage. On reopening, every chunk file is verified (:func:`chunk_problem`: readable as
Parquet, exactly its runs, the study's fingerprint in its metadata); a bad one is renamed
to ``chunk-….parquet.bad``, its runs are run again, and :attr:`Store.rerun` says why. An
unreadable ``sweep.json`` is written again (the chunks' own fingerprints keep another
study's results out), and said so alike.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from sim.atomic import atomic_write
from sim.sweep.study import Study

FORMAT = 1
#: The Parquet metadata key of a chunk's study fingerprint.
FINGERPRINT = b"kanegen.fingerprint"


class StoreError(RuntimeError):
    """The results folder cannot serve this study (one line naming the folder and the fix)."""


def chunk_problem(path: Path, start: int, stop: int, fingerprint: str) -> str | None:
    """None if ``path`` is a complete chunk of runs [start, stop) of the study with
    ``fingerprint``, else what is wrong with it (one phrase)."""
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        first = (str(exc).splitlines() or [""])[0][:120]
        return f"unreadable ({type(exc).__name__}: {first})"
    metadata = table.schema.metadata or {}
    if metadata.get(FINGERPRINT) != fingerprint.encode():
        return "written for another study (fingerprint differs)"
    if "run" not in table.column_names:
        return "has no run column"
    runs = table.column("run").to_pylist()
    if runs != list(range(start, stop)):
        return f"holds {len(runs)} rows, not runs {start}..{stop - 1}"
    return None


def chunk_ranges(runs: int, size: int) -> list[tuple[int, int]]:
    """``[(start, stop)]`` of every chunk: runs [k·size, min((k + 1)·size, runs))."""
    return [(k, min(k + size, runs)) for k in range(0, runs, size)]


class Store:
    """The results folder of one study with chunks of ``chunk`` runs."""

    def __init__(self, folder: str | Path, study: Study, chunk: int):
        self.folder = Path(folder)
        self.chunks = self.folder / "chunks"
        self.study = study
        self.header = {"format": FORMAT, "study": study.name, "fingerprint":
                       study.fingerprint(), "runs": study.runs, "chunk": chunk}
        self.chunk = chunk
        self.ranges = chunk_ranges(study.runs, chunk)
        #: (chunk file, what was wrong) of each bad chunk found on reopening: rerun.
        self.rerun: list[tuple[Path, str]] = []

    @classmethod
    def open(cls, folder: str | Path, study: Study, chunk: int) -> Store:
        """Create the folder, or reopen it for the same study (its recorded chunk size wins)."""
        folder = Path(folder)
        header_path = folder / "sweep.json"
        damaged = None
        if header_path.is_file():
            try:
                old = json.loads(header_path.read_text(encoding="utf-8"))
                if not isinstance(old, dict) or not isinstance(old.get("chunk"), int) \
                        or old["chunk"] < 1:
                    raise ValueError("not a sweep header")
            except (OSError, ValueError) as exc:   # rewritten: the chunks carry fingerprints
                damaged = f"unreadable ({str(exc)[:120]})"
                header_path.unlink()
        if header_path.is_file():
            if old.get("fingerprint") != study.fingerprint() or old.get("format") != FORMAT:
                raise StoreError(f"{folder}: holds results of another study or of a changed "
                                 f"{study.source} (fingerprint differs); choose another --out "
                                 "or delete the folder")
            chunk = int(old["chunk"])
        store = cls(folder, study, chunk)
        if damaged:
            store.rerun.append((header_path, f"{damaged}; written again"))
        store.chunks.mkdir(parents=True, exist_ok=True)
        for stale in store.chunks.glob(".*.tmp"):
            stale.unlink(missing_ok=True)
        store.verify()
        if not header_path.is_file():
            atomic_write(header_path, lambda tmp: Path(tmp).write_text(
                json.dumps(store.header, indent=1) + "\n", encoding="utf-8"))
        return store

    def path(self, k: int) -> Path:
        return self.chunks / f"chunk-{k:06d}.parquet"

    def verify(self) -> None:
        """Set aside (``.bad``) every chunk file that :func:`chunk_problem` refuses, so that
        its runs are pending again; each is recorded in :attr:`rerun`."""
        fingerprint = self.study.fingerprint()
        for k, (start, stop) in enumerate(self.ranges):
            path = self.path(k)
            if not path.is_file():
                continue
            problem = chunk_problem(path, start, stop, fingerprint)
            if problem is not None:
                path.replace(path.with_name(path.name + ".bad"))
                self.rerun.append((path, problem))

    def done(self) -> set[int]:
        """The chunks with a (complete, by construction) file."""
        return {k for k in range(len(self.ranges)) if self.path(k).is_file()}

    def pending(self) -> list[int]:
        done = self.done()
        return [k for k in range(len(self.ranges)) if k not in done]

    def write(self, k: int, table: pa.Table) -> None:
        """Store chunk ``k`` atomically; checks that it holds exactly its runs."""
        start, stop = self.ranges[k]
        runs = table.column("run").to_pylist()
        if runs != list(range(start, stop)):
            raise StoreError(f"chunk {k}: expected runs {start}..{stop - 1}, got "
                             f"{len(runs)} rows")
        metadata = {**(table.schema.metadata or {}),
                    FINGERPRINT: self.study.fingerprint().encode()}
        table = table.replace_schema_metadata(metadata)
        atomic_write(self.path(k), lambda tmp: pq.write_table(table, tmp))

    def table(self) -> pa.Table:
        """Every chunk, concatenated in run order; every run exactly once."""
        missing = self.pending()
        if missing:
            raise StoreError(f"{self.folder}: {len(missing)} chunks are missing (first "
                             f"{missing[0]}); rerun the sweep to finish them")
        table = pa.concat_tables([pq.read_table(self.path(k))
                                  for k in range(len(self.ranges))])
        table = table.sort_by("run")
        runs = table.column("run").to_numpy()
        if len(runs) != self.study.runs or (runs != np.arange(self.study.runs)).any():
            raise StoreError(f"{self.folder}: the chunks hold {len(runs)} rows for "
                             f"{self.study.runs} runs; delete the folder and rerun")
        return table

    def finish(self) -> Path:
        """Write ``results.parquet`` (atomically) and return its path."""
        table = self.table()
        path = self.folder / "results.parquet"
        atomic_write(path, lambda tmp: pq.write_table(table, tmp))
        return path
