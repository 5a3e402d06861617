"""Present benchmark results: a rich table, Markdown for docs/benchmarks.md, JSON records.

One convention everywhere: cost ratios, this row's time over the reference's (ours /
theirs, < 1 is cheaper), as the goals are stated. Per robot, ``/ numeric`` is against
``numeric`` python-call and ``/ pinocchio`` against ``pinocchio-cpp`` for ``c-loop`` rows
and against ``pinocchio`` (Python) python-call for the others; the summaries' ``A / B``
columns are the same ratio of their A and B columns.
The summary's ``C loop / pinocchio-cpp`` and ``Python / pinocchio`` are the median of the
per-pass CPU-time ratios with their min–max (:mod:`sim.bench.rounds`) where the passes
recorded it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

from rich.table import Table

from sim.atomic import atomic_write_text
from sim.bench.generation import STAGES
from sim.bench.rounds import RatioStat
from sim.bench.runner import Record, Result

COLUMNS = ("function", "ops", "backend", "mode", "batch", "median", "min – max", "/ numeric",
           "/ pinocchio", "note")


def format_ns(ns: float | None) -> str:
    if ns is None:
        return "-"
    if ns < 1e3:
        return f"{ns:.3g} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.3g} µs"
    if ns < 1e9:
        return f"{ns / 1e6:.3g} ms"
    return f"{ns / 1e9:.3g} s"


def _lookup(records: list[Record]) -> dict[tuple[str, str, str, str], float]:
    return {(r.robot, r.function, r.backend, r.mode): r.median_ns for r in records
            if r.median_ns is not None and r.batch == 1}


def rows(result: Result, robot: str) -> list[tuple[str, ...]]:
    """The table rows of one robot (strings, in COLUMNS order)."""
    ref = _lookup(result.records)
    out = []
    for r in result.records:
        if r.robot != robot:
            continue
        numeric = ref.get((r.robot, r.function, "numeric", "python-call"))
        if r.mode == "c-loop":
            pin = ref.get((r.robot, r.function, "pinocchio-cpp", "c-loop"))
        else:
            pin = ref.get((r.robot, r.function, "pinocchio", "python-call"))
        if r.median_ns is None:
            timing = ("mismatch" if r.status == "mismatch" else "n/a", "-")
            note = r.error or ""
        else:
            timing = (format_ns(r.median_ns), f"{format_ns(r.min_ns)} – {format_ns(r.max_ns)}")
            note = r.note
        out.append((r.function, str(r.operations or "-"), r.backend, r.mode,
                    f"{r.batch:,}", *timing, format_cost(r.median_ns, numeric),
                    format_cost(r.median_ns, pin), note))
    return out


def format_cost(ns: float | None, reference: float | None) -> str:
    """``ns / reference`` as a plain number (a cost ratio: < 1 is cheaper): two decimals,
    or two significant digits below 0.1 (``0.00069``, ``6.9e-05``)."""
    if reference is None or ns is None or reference <= 0:
        return "-"
    ratio = ns / reference
    return f"{ratio:.2f}" if ratio >= 0.1 else f"{ratio:.2g}"


SUMMARY = (("jinja-c", "c-loop"), ("casadi-c", "c-loop"), ("pinocchio-cpp", "c-loop"),
           ("jinja-c", "python-call"), ("pinocchio", "python-call"), ("numeric", "python-call"))
SUMMARY_COLUMNS = ("robot", "function", "ops", "jinja-c C loop", "casadi-c C loop",
                   "pinocchio-cpp", "C loop / pinocchio-cpp", "jinja-c from Python",
                   "pinocchio from Python", "Python / pinocchio", "numeric",
                   "C loop / numeric")
CALL_COLUMNS = ("robot", "function", "python-call", "c-loop", "call overhead", "trivial-ext",
                "overhead / trivial", "batch", "per state", "batch / c-loop",
                "c-loop, distinct states", "batch / distinct")


def format_pinocchio_ratio(record: Record | None, ns: float | None, reference: float | None
                           ) -> str:
    """A row's cost ratio to Pinocchio: the median of its per-pass CPU-time ratios and
    their min–max, else ``ns / reference``."""
    if record is not None and record.pinocchio_ratio is not None:
        return RatioStat(**record.pinocchio_ratio["cpu"]).format()
    return format_cost(ns, reference)


def summary_rows(result: Result) -> list[tuple[str, ...]]:
    """One row per robot and function: the headline medians and cost ratios (ours over
    theirs: Pinocchio's, the numeric path's)."""
    ref = _lookup(result.records)
    ours = {(r.robot, r.function, r.mode): r for r in result.records
            if r.backend == "jinja-c" and r.batch == 1}
    out = []
    seen = dict.fromkeys((r.robot, r.function, r.operations) for r in result.records)
    for robot, function, ops in seen:
        t = [ref.get((robot, function, b, m)) for b, m in SUMMARY]
        loop, call = (ours.get((robot, function, m)) for m in ("c-loop", "python-call"))
        out.append((robot, function, str(ops or "-"), format_ns(t[0]), format_ns(t[1]),
                    format_ns(t[2]), format_pinocchio_ratio(loop, t[0], t[2]),
                    format_ns(t[3]), format_ns(t[4]), format_pinocchio_ratio(call, t[3], t[4]),
                    format_ns(t[5]), format_cost(t[0], t[5])))
    return out


def call_rows(result: Result, backend: str = "jinja-c") -> list[tuple[str, ...]]:
    """Per robot and function of ``backend``: the call overhead (python-call − c-loop)
    against the trivial extension's call, and the largest batch's cost per state against
    the C loop (cached states) and the C loop over as many distinct states."""
    ref = _lookup(result.records)
    batches = {}
    for r in result.records:
        if r.backend == backend and r.median_ns is not None and r.batch > 1:
            key = (r.robot, r.function, r.mode)
            if r.batch >= batches.get(key, (0, None))[0]:
                batches[key] = (r.batch, r.median_ns)
    out = []
    seen = dict.fromkeys((r.robot, r.function) for r in result.records if r.backend == backend)
    for robot, function in seen:
        call = ref.get((robot, function, backend, "python-call"))
        loop = ref.get((robot, function, backend, "c-loop"))
        trivial = ref.get((robot, function, "trivial-ext", "python-call"))
        overhead = call - loop if call is not None and loop is not None else None
        n, batch = batches.get((robot, function, "python-batch"), (None, None))
        distinct = batches.get((robot, function, "c-loop"), (None, None))[1]
        out.append((robot, function, format_ns(call), format_ns(loop), format_ns(overhead),
                    format_ns(trivial), format_cost(overhead, trivial),
                    f"{n:,}" if n else "-", format_ns(batch), format_cost(batch, loop),
                    format_ns(distinct), format_cost(batch, distinct)))
    return out


LANES_COLUMNS = ("robot", "function", "batch", "c-loop, distinct states",
                 "python-batch (scalar)", "python-batch-simd", "simd / c-loop",
                 "python-batch-threads", "threads / c-loop", "simd states/s/core")


def lanes_rows(result: Result, backend: str = "jinja-c") -> list[tuple[str, ...]]:
    """The simd helper's block: per robot and function, the largest batch's cost per state
    on SIMD lanes (one thread, and every CPU) against the scalar C loop over as many
    distinct states (the goals are these cost ratios), and the SIMD evaluations per second
    on one core."""
    timed: dict[tuple[str, str, str], tuple[int, float]] = {}
    for r in result.records:
        if r.backend == backend and r.median_ns is not None and r.batch > 1:
            key = (r.robot, r.function, r.mode)
            if r.batch >= timed.get(key, (0, 0.0))[0]:
                timed[key] = (r.batch, r.median_ns)
    out = []
    for robot, function in dict.fromkeys((k[0], k[1]) for k in timed):
        n, simd = timed.get((robot, function, "python-batch-simd"), (0, None))
        if simd is None:
            continue
        loop = timed.get((robot, function, "c-loop"), (0, None))[1]
        scalar = timed.get((robot, function, "python-batch"), (0, None))[1]
        threads = timed.get((robot, function, "python-batch-threads"), (0, None))[1]
        rate = f"{1e3 / simd:.3g} M" if simd > 0 else "-"
        out.append((robot, function, f"{n:,}", format_ns(loop), format_ns(scalar),
                    format_ns(simd), format_cost(simd, loop), format_ns(threads),
                    format_cost(threads, loop), rate))
    return out


def robots_of(result: Result) -> list[str]:
    return list(dict.fromkeys(r.robot for r in result.records))


def rich_tables(result: Result) -> list[Table]:
    tables = []
    for robot in robots_of(result):
        table = Table(title=f"kanegen bench: {robot} (ns per evaluated state; cost ratios "
                            "/ numeric, / pinocchio < 1: cheaper)")
        for column in COLUMNS:
            table.add_column(column, justify="left" if column in (
                "function", "backend", "mode", "note") else "right",
                overflow="fold", max_width=48 if column == "note" else None)
        previous = None
        for row in rows(result, robot):
            if previous is not None and row[0] != previous:
                table.add_section()
            previous = row[0]
            style = "red" if row[5] == "mismatch" else ("dim" if row[5] == "n/a" else None)
            table.add_row(*row, style=style)
        tables.append(table)
    tables.append(_summary_table("kanegen bench summary (median ns per state; cost ratios "
                                 "A / B < 1: A is cheaper)", SUMMARY_COLUMNS,
                                 summary_rows(result)))
    tables.append(_summary_table("jinja-c from Python: call overhead and batches (cost "
                                 "ratios)", CALL_COLUMNS, call_rows(result)))
    lanes = lanes_rows(result)
    if lanes:
        tables.append(_summary_table("jinja-c batches on SIMD lanes and threads (ns per state; "
                                     "cost ratios to the scalar C loop)", LANES_COLUMNS, lanes))
    if result.generation:
        table = Table(title="generation cost (seconds)")
        for column in ("robot", *STAGES, "total"):
            table.add_column(column, justify="right")
        for robot, seconds in result.generation.items():
            table.add_row(robot, *_seconds(seconds))
        tables.append(table)
    return tables


def _summary_table(title: str, columns, rows_) -> Table:
    table = Table(title=title)
    for column in columns:
        table.add_column(column, justify="left" if column in ("robot", "function") else "right")
    for row in rows_:
        table.add_row(*row)
    return table


def _seconds(seconds: dict[str, float]) -> list[str]:
    values = [seconds.get(s, math.nan) for s in STAGES]
    total = sum(v for v in values if not math.isnan(v))
    return [f"{v:.2f}" for v in values] + [f"{total:.2f}"]


def machine_note(result: Result) -> str:
    """The CPU, its vector width, the load when the run began, the C compiler."""
    machine = result.host
    if not machine:
        return f"CPU: {result.cpu}; C compiler: {result.compiler}"
    load = " ".join(f"{x:.2f}" for x in machine["load"])
    return (f"CPU: {machine['cpu']} ({machine['vector_width']}, {machine['cpus']} CPUs); "
            f"load {load}; C compiler: {result.compiler}")


def markdown(result: Result) -> str:
    """The results as Markdown tables (one per robot, then the generation cost)."""
    lines = [machine_note(result) + ".", "",
             "Times are per evaluated state: median over the repeats, then min – max. The "
             "repeats are interleaved: each pass over a robot times every backend once. "
             "Every ratio is a cost ratio, ours over the reference's (< 1: ours is "
             "cheaper): `A / B` columns; per robot `/ numeric` and `/ pinocchio` (`c-loop` "
             "rows against `pinocchio-cpp`, the others against Pinocchio from Python). The "
             "summary's `C loop / pinocchio-cpp` and `Python / pinocchio` are the median of "
             "the per-pass ratios of the threads' CPU times, then their min – max.", "",
             "### summary", "", "| " + " | ".join(SUMMARY_COLUMNS) + " |",
             "|---|---|" + "---:|" * (len(SUMMARY_COLUMNS) - 2)]
    lines += ["| " + " | ".join(row) + " |" for row in summary_rows(result)]
    lines += ["", "### jinja-c from Python: call overhead and batches", "",
              "Call overhead = `python-call` − `c-loop`; `trivial-ext` is a FASTCALL function "
              "taking the same arrays and returning the output shape without computing.", "",
              "| " + " | ".join(CALL_COLUMNS) + " |",
              "|---|---|" + "---:|" * (len(CALL_COLUMNS) - 2)]
    lines += ["| " + " | ".join(row) + " |" for row in call_rows(result)]
    lines.append("")
    lanes = lanes_rows(result)
    if lanes:
        lines += ["### jinja-c batches on SIMD lanes and threads", "",
                  "`python-batch` is the scalar code on one thread, `python-batch-simd` the "
                  "SIMD lanes on one thread, `python-batch-threads` the lanes on every CPU "
                  "available; ratios are to the scalar C loop over as many distinct states.",
                  "", "| " + " | ".join(LANES_COLUMNS) + " |",
                  "|---|---|" + "---:|" * (len(LANES_COLUMNS) - 2)]
        lines += ["| " + " | ".join(row) + " |" for row in lanes] + [""]
    for robot in robots_of(result):
        lines += [f"### {robot}", "", "| " + " | ".join(COLUMNS) + " |",
                  "|" + "|".join("---" if c in ("function", "backend", "mode", "note")
                                 else "---:" for c in COLUMNS) + "|"]
        lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |"
                  for row in rows(result, robot)]
        lines.append("")
    if result.generation:
        lines += ["### generation cost (seconds)", "",
                  "| robot | " + " | ".join(STAGES) + " | total |",
                  "|---|" + "---:|" * (len(STAGES) + 1)]
        lines += [f"| {robot} | " + " | ".join(_seconds(s)) + " |"
                  for robot, s in result.generation.items()]
        lines.append("")
    if result.notes:
        lines += [f"- {note}" for note in result.notes] + [""]
    return "\n".join(lines)


def write_json(result: Result, path: Path) -> None:
    """``{"host": the machine and its load, "compiler", "records": [Record.as_dict()]}``."""
    records = [r.as_dict() for r in result.records]
    for rec in records:
        if rec["max_error"] is not None and not math.isfinite(rec["max_error"]):
            rec["max_error"] = None
    document = {"host": result.host, "compiler": result.compiler, "records": records}
    atomic_write_text(path, json.dumps(document, indent=1) + "\n")


def write_markdown(result: Result | None, path: Path, extra: Sequence[str] = ()) -> None:
    """The results as Markdown (:func:`markdown`; none without ``result``), then the
    ``extra`` sections."""
    parts = ([markdown(result)] if result else []) + list(extra)
    atomic_write_text(path, "\n\n".join(parts) + ("\n" if extra else ""))
