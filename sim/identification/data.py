"""Identification data as CSV: reading, checking, writing.

Columns (a header row, then one sample per row; SI units, radians):

    t, q1..qn, tau1..taun         required (joints numbered from 1, base to tip)
    qd1..qdn, qdd1..qdn           optional, both or neither (else estimated, :mod:`.filtering`)

Every problem is one :class:`IdentificationError` line naming the file and the column
or the row (rows counted as in the file, the header being row 1): a missing column, an
unknown one (with the closest expected name), a value that is not a finite number or
lies beyond ±:data:`MAX_MAGNITUDE`, a time that does not increase or steps by less
than :data:`MIN_STEP`.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.atomic import atomic_write
from sim.identification import IdentificationError

#: The largest magnitude of a value in SI units (rad, rad/s, N m, s).
MAX_MAGNITUDE = 1e12
#: The shortest time step [s] (1 GHz sampling).
MIN_STEP = 1e-9


@dataclass(frozen=True)
class Samples:
    """N samples of an n-joint robot; ``qd``/``qdd`` None when not recorded, ``tau`` None
    for a trajectory (the output of ``kanegen excite``)."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    qdd: np.ndarray | None
    tau: np.ndarray | None
    source: str = "<memory>"

    def __len__(self) -> int:
        return len(self.t)


def columns(n: int, prefix: str) -> list[str]:
    return [f"{prefix}{i + 1}" for i in range(n)]


def read_samples(path: str | Path, n: int, need_tau: bool = True) -> Samples:
    """Read and check the CSV at ``path`` for an ``n``-joint robot."""
    source = str(path)
    try:
        raw = Path(path).read_bytes()
        first = raw.split(b"\n", 1)[0].decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise IdentificationError(f"{source}: cannot read ({exc.__class__.__name__}: "
                                  f"{exc}); give a UTF-8 CSV file") from None
    rows = list(csv.reader(io.StringIO(first)))
    if not rows or not any(cell.strip() for cell in rows[0]):
        raise IdentificationError(f"{source}: row 1: no header; the first row names the "
                                  f"columns t, q1..q{n}, tau1..tau{n}")
    header = [cell.strip() for cell in rows[0]]
    required = ["t", *columns(n, "q"), *(columns(n, "tau") if need_tau else [])]
    optional = [*columns(n, "qd"), *columns(n, "qdd")] + ([] if need_tau else
                                                          columns(n, "tau"))
    known = set(required) | set(optional)
    for k, name in enumerate(header):
        if name not in known:
            close = difflib.get_close_matches(name, sorted(known), n=1)
            hint = f"did you mean {close[0]!r}?" if close else \
                f"expected t, q1..q{n}, tau1..tau{n} (qd1.., qdd1.. optional)"
            raise IdentificationError(f"{source}: column {k + 1} {name!r}: unknown column "
                                      f"for a {n}-joint robot; {hint}")
        if header.index(name) != k:
            raise IdentificationError(f"{source}: column {k + 1} {name!r}: given twice; "
                                      "remove one")
    missing = [c for c in required if c not in header]
    if missing:
        raise IdentificationError(f"{source}: missing column(s) {', '.join(missing)}; the "
                                  f"header needs t, q1..q{n}" +
                                  (f", tau1..tau{n}" if need_tau else ""))
    has_qd = [c in header for c in columns(n, "qd")]
    has_qdd = [c in header for c in columns(n, "qdd")]
    if any(has_qd) or any(has_qdd):
        absent = [c for c, h in zip(columns(n, "qd") + columns(n, "qdd"), has_qd + has_qdd,
                                    strict=True) if not h]
        if absent:
            raise IdentificationError(f"{source}: missing column(s) {', '.join(absent)}; "
                                      "give all of qd1.., qdd1.. or none of them")
    values = _fast_numbers(raw, len(header))
    if values is None:   # something to report: the row-by-row scan names it
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise IdentificationError(f"{source}: cannot read ({exc.__class__.__name__}: "
                                      f"{exc}); give a UTF-8 CSV file") from None
        values = _numbers(list(csv.reader(io.StringIO(text)))[1:], header, source)
    _check_magnitudes(values, header, source)
    t = values[:, header.index("t")]
    _check_time(t, source)

    def block(prefix: str) -> np.ndarray | None:
        names = columns(n, prefix)
        if names[0] not in header:
            return None
        return values[:, [header.index(c) for c in names]]

    return Samples(t, block("q"), block("qd"), block("qdd"), block("tau"), source)


def _fast_numbers(raw: bytes, width: int) -> np.ndarray | None:
    """All rows after the header parsed by Arrow's multithreaded C++ CSV reader, or None
    when any row is not ``width`` finite numbers (then :func:`_numbers` finds and names
    it)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [f"c{k}" for k in range(width)]
    try:
        table = pacsv.read_csv(
            pa.py_buffer(raw),
            read_options=pacsv.ReadOptions(skip_rows=1, column_names=names),
            parse_options=pacsv.ParseOptions(delimiter=","),
            convert_options=pacsv.ConvertOptions(
                column_types={c: pa.float64() for c in names}, strings_can_be_null=False,
                quoted_strings_can_be_null=False, null_values=[]))
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return None
    if table.num_rows == 0 or table.num_columns != width:
        return None
    values = np.column_stack([table.column(c).to_numpy() for c in names])
    if not np.isfinite(values).all():
        return None
    return values


def _numbers(rows: list[list[str]], header: list[str], source: str) -> np.ndarray:
    data = []
    for r, row in enumerate(rows, start=2):
        if not row or not any(cell.strip() for cell in row):
            continue   # blank line
        if len(row) != len(header):
            raise IdentificationError(f"{source}: row {r}: {len(row)} values for "
                                      f"{len(header)} columns; give one value per column")
        out = []
        for name, cell in zip(header, row, strict=True):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise IdentificationError(f"{source}: row {r}, column {name!r}: "
                                          f"{cell.strip()!r} is not a finite number; fix or "
                                          "drop the row")
            out.append(value)
        data.append(out)
    if not data:
        raise IdentificationError(f"{source}: no samples (only a header); record some")
    return np.array(data)


def _check_magnitudes(values: np.ndarray, header: list[str], source: str) -> None:
    """Every value within ±:data:`MAX_MAGNITUDE` (else the squares summed by the least
    squares overflow), naming the first row and column beyond it."""
    rows, cols = np.nonzero(np.abs(values) > MAX_MAGNITUDE)
    if len(rows):
        r, c = int(rows[0]), int(cols[0])
        raise IdentificationError(f"{source}: row {r + 2}, column {header[c]!r}: "
                                  f"{values[r, c]:g} is beyond ±{MAX_MAGNITUDE:g}; give SI "
                                  "units (rad, N m, s)")


def _check_time(t: np.ndarray, source: str) -> None:
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if len(bad):
        r = int(bad[0]) + 3     # header is row 1, the first sample row 2
        raise IdentificationError(f"{source}: row {r}, column 't': time {t[bad[0] + 1]:g} "
                                  f"does not increase (previous {t[bad[0]]:g}); sort the "
                                  "samples or drop duplicates")
    short = np.flatnonzero(steps < MIN_STEP)
    if len(short):
        r = int(short[0]) + 3
        raise IdentificationError(f"{source}: row {r}, column 't': time step "
                                  f"{steps[short[0]]:g} s is below {MIN_STEP:g} s (faster "
                                  "than any recording); give t in seconds")


def write_samples(path: str | Path, samples: Samples, digits: int = 17) -> None:
    """Write ``samples`` as CSV, atomically (a temporary file renamed)."""
    n = samples.q.shape[1]
    blocks = [("q", samples.q), ("qd", samples.qd), ("qdd", samples.qdd),
              ("tau", samples.tau)]
    header = ["t"]
    arrays = [samples.t[:, None]]
    for prefix, array in blocks:
        if array is not None:
            header += columns(n, prefix)
            arrays.append(array)
    table = np.hstack(arrays)

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="") as f:
            f.write(",".join(header) + "\n")
            np.savetxt(f, table, delimiter=",", fmt=f"%.{digits}g")

    atomic_write(path, write)
