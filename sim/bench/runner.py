"""Run the benchmark: every robot × function × backend × mode, checked, then timed.

The repeats are interleaved: per robot, each of ``repeats`` passes times every
backend and mode once (one repeat), and a record's median is over the passes.

Each measurement is a :class:`Record`. A backend is first evaluated at the first
``CHECK`` states and compared with the numeric path (:func:`sim.bench.cases.max_error`);
a mismatch is recorded with its error and no time; a backend that cannot run here is
recorded as unavailable with the reason.

A floating robot has no numeric path: its references are Pinocchio's Python calls
(:func:`sim.bench.cases.pinocchio_references`), and the ``numeric`` backend is left out
of its passes with a note.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from codegen.emit.functions import CORIOLIS_MATRIX, GRAVITY, MASS_MATRIX
from codegen.emit.regressor_programs import PASSIVITY_REGRESSOR, REGRESSOR
from codegen.robot import Robot
from sim import toolchain
from sim.bench import host, native
from sim.bench.backends import PYTHON_BACKENDS, Unavailable
from sim.bench.c_loop import LoopResult, run_c_loop
from sim.bench.cases import (
    CHECK,
    FUNCTIONS,
    POOL,
    RTOL,
    Case,
    load_case,
    max_error,
)
from sim.bench.description_package import generate_package
from sim.bench.rounds import REFERENCES, pass_ratios
from sim.bench.timing import Timing, time_batch, time_call

BACKENDS = ("jinja-c", "casadi-c", "casadi-vm", "numpy", "numeric", "lambdify", "pinocchio",
            "pinocchio-cpp", "trivial-ext")
MODES = ("python-call", "python-batch", "python-batch-simd", "python-batch-threads", "c-loop")
#: (backend, mode) in the order a pass times them: what is compared stands adjacent —
#: Pinocchio's C++ loop and ours, our Python call (minus the loop: the call overhead),
#: the trivial baseline, Pinocchio's Python call.
PASS = (("pinocchio-cpp", "c-loop"), ("jinja-c", "c-loop"), ("jinja-c", "python-call"),
        ("trivial-ext", "python-call"), ("pinocchio", "python-call"),
        ("jinja-c", "python-batch"), ("jinja-c", "python-batch-simd"),
        ("jinja-c", "python-batch-threads"), ("casadi-c", "c-loop"), ("casadi-c", "python-call"),
        ("casadi-c", "python-batch"), ("casadi-vm", "python-call"), ("numpy", "python-call"),
        ("numpy", "python-batch"), ("numeric", "python-call"), ("lambdify", "python-call"))
#: backend -> (mode, batch size) measured; python-batch sizes are those of the options.
PLAN = {
    "jinja-c": ("python-call", "python-batch", "python-batch-simd", "python-batch-threads",
                "c-loop"),
    "casadi-c": ("python-call", "python-batch", "c-loop"),
    "casadi-vm": ("python-call",),
    "numpy": ("python-call", "python-batch"),
    "numeric": ("python-call",),
    "lambdify": ("python-call",),
    "pinocchio": ("python-call",),
    "pinocchio-cpp": ("c-loop",),
    "trivial-ext": ("python-call",),
}
NUMPY_BATCH = 1000


@dataclass
class Options:
    robots: Sequence[str]
    functions: Sequence[str] = ()
    backends: Sequence[str] = BACKENDS
    repeats: int = 7
    quick: bool = False
    batches: Sequence[int] = (1000, 100000)
    target_ns: float = 20e6      # duration of one repeat
    generation: bool = True
    compile_pinocchio: bool = True
    rounds: int = 1              # whole-benchmark rounds, merged by merge_rounds
    #: Descriptions given as files (``--robot FILE``, ``--urdf``), by robot name: their
    #: packages are generated into a temporary folder instead of read from generated/.
    descriptions: Mapping[str, Robot] = field(default_factory=dict)


@dataclass
class Record:
    """One measurement; times are nanoseconds per evaluated state."""

    robot: str
    function: str
    backend: str
    mode: str
    batch: int
    median_ns: float | None
    min_ns: float | None
    max_ns: float | None
    repeats: int
    checked: bool
    max_error: float | None
    status: str = "ok"               # ok | mismatch | unavailable
    error: str | None = None
    operations: int | None = None
    calls: int | None = None
    note: str = ""
    #: Median thread CPU time per state (``c-loop`` and ``python-call``), as ``median_ns``
    #: is of the wall clock.
    cpu_ns: float | None = None
    #: ``c-loop`` and ``python-call`` rows at batch 1: the median and spread of the
    #: per-pass ratios to Pinocchio (:data:`sim.bench.rounds.REFERENCES`), by CPU time and
    #: wall clock (``{"cpu": RatioStat.as_dict(), "wall": ...}``).
    pinocchio_ratio: dict | None = None

    def as_dict(self) -> dict:
        d = dataclasses.asdict(self)
        for optional in ("error", "cpu_ns", "pinocchio_ratio"):
            if d[optional] is None:
                del d[optional]
        return d


@dataclass
class Result:
    records: list[Record] = field(default_factory=list)
    generation: dict[str, dict[str, float]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    cpu: str = ""
    compiler: str = ""
    #: The machine (:meth:`sim.bench.host.Host.as_dict`), its load when the run began.
    host: dict = field(default_factory=dict)
    #: The interleaved passes the records were merged from (the ratios' rounds).
    passes: list[list[Record]] = field(default_factory=list)


def _record(case: Case, fname: str, backend: str, mode: str, batch: int, repeats: int,
            **kw) -> Record:
    f = case.functions.get(fname)
    base = dict(median_ns=None, min_ns=None, max_ns=None, checked=False, max_error=None,
                operations=f.operations if f else None)
    base.update(kw)
    return Record(case.name, fname, backend, mode, batch, repeats=repeats, **base)


def _timed(case, fname, backend, mode, batch, err, timing: Timing, repeats, note) -> Record:
    return _record(case, fname, backend, mode, batch, repeats, median_ns=timing.median,
                   min_ns=timing.min, max_ns=timing.max, checked=True, max_error=err,
                   calls=timing.calls, note=note)


def _mismatch(case, fname, backend, mode, batch, err, repeats, note="") -> Record:
    reference = "Pinocchio's Python call" if case.robot.floating else "the numeric path"
    return _record(case, fname, backend, mode, batch, repeats, checked=True, max_error=err,
                   status="mismatch", note=note,
                   error=f"max error {err:.3g} > rtol {RTOL:g} against {reference}")


def _unavailable(case, fname, backend, mode, batch, why, repeats) -> Record:
    return _record(case, fname, backend, mode, batch, repeats, status="unavailable",
                   error=why)


def _check(backend, case: Case, f, fn, mode: str, n: int) -> tuple[float, np.ndarray | None]:
    """Max error of ``fn`` against the numeric path at the CHECK states, and the batch
    result (None for python-call)."""
    if mode == "python-call":
        values = [backend.output(case, f, fn(*case.args(f, k))) for k in range(CHECK)]
        return max_error(values, case.references[f.name]), None
    out = fn(*case.batch(f, n))
    out = tuple(map(np.asarray, out)) if isinstance(out, tuple) else np.asarray(out)
    values = [backend.output(case, f, tuple(o[k] for o in out) if isinstance(out, tuple)
                             else out[k]) for k in range(CHECK)]
    return max_error(values, case.references[f.name]), out


def _time(backend, case: Case, f, fn, mode: str, n: int, out: np.ndarray | None,
          opts: Options) -> Timing:
    if mode == "python-call":
        states = [tuple(case.args(f, k)) for k in range(POOL)]
        return time_call(fn, states, opts.repeats, opts.target_ns)
    # A preallocated out= where the backend takes one: the batch then measures
    # evaluation, not the page faults of a fresh 10 MB result.
    if backend.takes_out:   # several outputs: a tuple of arrays
        out = fn(*case.batch(f, n)) if out is None else out
        fn = functools.partial(fn, out=tuple(map(np.empty_like, out)) if isinstance(out, tuple)
                               else np.empty_like(out))
    return time_batch(fn, case.batch(f, n), n, opts.repeats, max(opts.target_ns, 1.0))


def python_records(case: Case, backend_name: str, mode: str, opts: Options) -> list[Record]:
    """Check (unless the backend is a baseline), then time one Python backend in one mode
    for every function of ``case``."""
    backend = PYTHON_BACKENDS[backend_name]
    sizes = [1] if mode == "python-call" else (
        [NUMPY_BATCH] if backend_name == "numpy" else list(opts.batches))
    records = []
    for fname, f in case.functions.items():
        try:
            fn = backend.callable(case, f, mode)
        except Unavailable as exc:
            records += [_unavailable(case, fname, backend_name, mode, n, str(exc), opts.repeats)
                        for n in sizes]
            continue
        note = backend.note(case, f)
        for n in sizes:
            err, out = None, None
            if backend.checked:
                try:
                    err, out = _check(backend, case, f, fn, mode, n)
                except Exception as exc:  # a backend failing at run time is reported
                    records.append(_mismatch(case, fname, backend_name, mode, n, float("inf"),
                                             opts.repeats, note))
                    records[-1].error = f"{type(exc).__name__}: {exc}"
                    continue
                if not err <= RTOL:
                    records.append(_mismatch(case, fname, backend_name, mode, n, err,
                                             opts.repeats, note))
                    continue
            timing = _time(backend, case, f, fn, mode, n, out, opts)
            records.append(_record(case, fname, backend_name, mode, n, opts.repeats,
                                   median_ns=timing.median, min_ns=timing.min,
                                   max_ns=timing.max, checked=backend.checked, max_error=err,
                                   calls=timing.calls, note=note,
                                   cpu_ns=timing.cpu_median if mode == "python-call" else None))
    return records


def loop_records(case: Case, backend: str, results: dict[str, LoopResult], opts: Options,
                 postprocess: Callable | None = None, note: str = "", batch: int = 1
                 ) -> list[Record]:
    """Records of one native loop; ``batch`` > 1 marks a loop over that many distinct states."""
    records = []
    for fname, f in case.functions.items():
        result = results.get(fname)
        if result is None:
            records.append(_unavailable(case, fname, backend, "c-loop", batch,
                                        "no counterpart", opts.repeats))
            continue
        outputs = result.outputs.reshape((-1, *f.output_shape))
        if postprocess is not None:
            outputs = np.array([postprocess(fname, o) for o in outputs])
        err = max_error(outputs, case.references[fname])
        if not err <= RTOL:
            records.append(_mismatch(case, fname, backend, "c-loop", batch, err, opts.repeats,
                                     note))
            continue
        timing = Timing(result.samples, result.calls)
        records.append(dataclasses.replace(
            _timed(case, fname, backend, "c-loop", batch, err, timing, opts.repeats, note),
            cpu_ns=statistics.median(result.cpu_samples)))
    return records


def native_records(case: Case, backend: str, opts: Options, state: dict) -> list[Record]:
    """The c-loop of jinja-c / casadi-c, or the pinocchio-cpp loop."""
    from sim.bench import cpp

    try:
        if backend == "pinocchio-cpp":
            if "pinocchio_exe" not in state:
                try:
                    state["pinocchio_exe"] = cpp.pinocchio_executable(
                        opts.compile_pinocchio, opts.functions or None)
                except toolchain.BuildError as exc:
                    state["pinocchio_exe"] = exc
            exe = state["pinocchio_exe"]
            if isinstance(exe, toolchain.NotCached):
                raise toolchain.NotCached("skipped in --quick: the header-only build takes "
                                      "minutes; not cached")
            if isinstance(exe, Exception):
                raise toolchain.BuildError(str(exe))
            results = cpp.run_pinocchio_loop(case, exe, opts.repeats, opts.target_ns)
            return loop_records(case, backend, results, opts, case.pinocchio_output,
                                "C++, header-only")
        results = run_c_loop(case, backend, opts.repeats, opts.target_ns, every_output=True)
        records = loop_records(case, backend, results, opts)
        # The same loop over as many distinct states as the largest batch: what a batched
        # call costs once its states no longer fit in cache, without any Python.
        count = max(opts.batches)
        if count > POOL:
            results = run_c_loop(case, backend, opts.repeats, opts.target_ns, count,
                                 every_output=True)
            records += loop_records(case, backend, results, opts,
                                    note=f"{count:,} distinct states", batch=count)
        return records
    except Exception as exc:  # a harness that cannot be built or run is reported, not fatal
        why = str(exc).strip() or type(exc).__name__
        return [_unavailable(case, f, backend, "c-loop", 1, why, opts.repeats)
                for f in case.functions]


def merge_records(rounds: Sequence[Sequence[Record]], note: str = "") -> list[Record]:
    """Per record key, the median of the rounds' medians and the min and max over all
    repeats (with one repeat per round: the median of the samples); a mismatch or an
    unavailable backend in any round makes the record so. ``note`` is appended."""
    groups: dict[tuple, list[Record]] = {}
    for records in rounds:
        for r in records:
            groups.setdefault((r.robot, r.function, r.backend, r.mode, r.batch), []).append(r)
    merged = []
    for records in groups.values():
        bad = [r for r in records if r.status != "ok"]
        if bad:
            merged.append(bad[0])
            continue
        first = records[0]
        errors = [r.max_error for r in records if r.max_error is not None]
        cpu = [r.cpu_ns for r in records if r.cpu_ns is not None]
        merged.append(dataclasses.replace(
            first,
            median_ns=statistics.median(r.median_ns for r in records),
            cpu_ns=statistics.median(cpu) if cpu else None,
            min_ns=min(r.min_ns for r in records),
            max_ns=max(r.max_ns for r in records),
            repeats=sum(r.repeats for r in records),
            max_error=max(errors) if errors else None,
            note="; ".join(filter(None, [first.note, note]))))
    return merged


def with_pinocchio_ratios(records: Sequence[Record], passes: Sequence[Sequence[Record]]
                          ) -> list[Record]:
    """``records`` with the statistic of their per-pass ratios to Pinocchio
    (:func:`sim.bench.rounds.pass_ratios`) on the ``c-loop`` and ``python-call`` rows at
    batch 1."""
    ratios = {mode: pass_ratios(passes, reference, mode) for mode, reference in REFERENCES.items()}
    out = []
    for r in records:
        stat = ratios[r.mode].get((r.robot, r.function, r.backend)) if (
            r.mode in ratios and r.batch == 1) else None
        out.append(r if stat is None else dataclasses.replace(
            r, pinocchio_ratio={clock: s.as_dict() for clock, s in stat.items()}))
    return out


def merge_rounds(rounds: Sequence[Result]) -> Result:
    """One result from several whole-benchmark rounds (:func:`merge_records`).

    Rounds run minutes apart, so a slow phase of a shared machine shifts one round's
    medians, not the merged one (with three or more rounds). The ratios to Pinocchio are
    those of every round's passes together.
    """
    note = f"median of {len(rounds)} rounds" if len(rounds) > 1 else ""
    passes = [p for r in rounds for p in r.passes]
    return dataclasses.replace(rounds[0], passes=passes, records=with_pinocchio_ratios(
        merge_records([r.records for r in rounds], note), passes))


def run(opts: Options, progress: Callable[[str, int], None] | None = None,
        on_robot: Callable[[Result], None] | None = None) -> Result:
    """Run the benchmark (``opts.rounds`` times, merged); ``progress(description,
    advance)`` is called as it goes, ``on_robot(result so far)`` as each robot of a
    round finishes (the first round's records, then each later round's own)."""
    if opts.rounds > 1:
        rounds = [run_once(opts, progress, on_robot)]
        later = dataclasses.replace(opts, generation=False)
        rounds += [run_once(later, progress, on_robot) for _ in range(opts.rounds - 1)]
        return merge_rounds(rounds)
    return run_once(opts, progress, on_robot)


def run_once(opts: Options, progress: Callable[[str, int], None] | None = None,
             on_robot: Callable[[Result], None] | None = None) -> Result:
    """One round of the benchmark; ``on_robot(result)`` after each robot."""
    machine = host.host()
    result = Result(cpu=machine.cpu, host=machine.as_dict())
    try:
        result.compiler = native.compiler_version(toolchain.compiler_command())
    except toolchain.CompilerUnavailable as exc:
        result.compiler = f"none ({exc})"
    state: dict = {}
    max_batch = max([NUMPY_BATCH, *opts.batches])
    for robot in opts.robots:
        if progress:
            progress(f"{robot}: states and numeric references", 0)
        description = opts.descriptions.get(robot)
        package = generate_package(description) if description is not None else None
        case = load_case(robot, list(opts.functions) or None, max_batch, description, package)
        for fname, why in case.skipped.items():
            result.notes.append(f"{robot} {fname}: skipped, {why}")
        backends = list(opts.backends)
        if case.robot.floating and "numeric" in backends:
            backends.remove("numeric")
            result.notes.append(f"{robot}: numeric left out (sim.numeric has fixed bases "
                                "only); every backend is checked against Pinocchio's Python "
                                "call instead")
        # Interleaved: each of ``repeats`` passes times every backend once, so a slow
        # phase of the machine falls on all backends alike, not on one.
        single = dataclasses.replace(opts, repeats=1, backends=backends)
        passes = [robot_pass(case, single, state, progress, f"{k + 1}/{opts.repeats}")
                  for k in range(opts.repeats)]
        result.records += with_pinocchio_ratios(merge_records(passes), passes)
        result.passes += passes
        result.notes += passivity_notes(result.records, robot)
        if opts.generation:
            if progress:
                progress(f"{robot}: generation cost", 0)
            from sim.bench.generation import generation_cost

            result.generation[robot] = generation_cost(robot, description)
        if progress:
            progress(robot, 1 if opts.generation else 0)
        if on_robot:
            on_robot(result)
    exe = state.get("pinocchio_exe")
    if isinstance(exe, Exception):
        why = ("skipped in --quick unless cached (the header-only build takes minutes)"
               if isinstance(exe, toolchain.NotCached) else f"unavailable: {exe}")
        result.notes.append(f"pinocchio-cpp {why}")
    elif exe is not None:
        result.notes.append(f"pinocchio-cpp: {'compiled' if exe.artefact.compiled else 'cached'} "
                            f"binary {exe.path} ({len(exe.functions)} functions)")
    return result


def passivity_notes(records: Sequence[Record], robot: str) -> list[str]:
    """``passivity_torque`` (no Pinocchio counterpart) against our ``inverse_dynamics``
    and against M q̈_r + C q̇_r + G assembled from our M, C, G calls (the sum of their
    times), and ``passivity_regressor`` (none either) against our ``regressor`` and
    Pinocchio's ``computeJointTorqueRegressor``, per backend timed in the C loop at batch
    1."""
    ns = {(r.function, r.backend): r.median_ns for r in records if r.robot == robot
          and r.mode == "c-loop" and r.batch == 1 and r.median_ns is not None}
    notes = []
    for (fname, backend), t in ns.items():
        if fname != "passivity_torque":
            continue
        parts = [f"{robot} passivity_torque ({backend} C loop) {t:.0f} ns"]
        tau = ns.get(("inverse_dynamics", backend))
        if tau:
            parts.append(f"{t / tau:.2f}x inverse_dynamics (goal <= 1.2x)")
        mcg = [ns.get((s.name, backend)) for s in (MASS_MATRIX, CORIOLIS_MATRIX, GRAVITY)]
        if all(mcg):
            parts.append(f"{t / sum(mcg):.2f}x M + C + G called apart ({sum(mcg):.0f} ns)")
        notes.append(", ".join(parts))
    for (fname, backend), t in ns.items():
        if fname != PASSIVITY_REGRESSOR.name:
            continue
        parts = [f"{robot} {fname} ({backend} C loop) {t:.0f} ns"]
        if y := ns.get((REGRESSOR.name, backend)):
            parts.append(f"{t / y:.2f}x regressor")
        if pin := ns.get((REGRESSOR.name, "pinocchio-cpp")):
            parts.append(f"{t / pin:.2f}x Pinocchio's computeJointTorqueRegressor ({pin:.0f} ns)")
        notes.append(", ".join(parts))
    return notes


def robot_pass(case: Case, opts: Options, state: dict,
               progress: Callable[[str, int], None] | None, label: str) -> list[Record]:
    """Every backend and mode of ``case`` once, ``opts.repeats`` repeats each.

    In the order of PASS, so what is compared is timed within a second or so; the
    records come in table order (BACKENDS, then PLAN).
    """
    records = []
    for backend, mode in (step for step in PASS if step[0] in opts.backends):
        if progress:
            progress(f"{case.name} pass {label}: {backend} {mode}", 0)
        if mode == "c-loop":
            records += native_records(case, backend, opts, state)
        else:
            records += python_records(case, backend, mode, opts)
        if progress:
            progress(f"{case.name} pass {label}: {backend} {mode}", 1)
    return sorted(records, key=lambda r: (BACKENDS.index(r.backend),
                                          PLAN[r.backend].index(r.mode)))


def check_names(opts: Options) -> None:
    """Raise ValueError for unknown backends or functions."""
    for b in opts.backends:
        if b not in BACKENDS:
            raise ValueError(f"unknown backend {b!r}; choose from {', '.join(BACKENDS)}")
    for f in opts.functions:
        if f not in FUNCTIONS:   # the list is long: the nearest names, and where all are
            near = difflib.get_close_matches(f, FUNCTIONS, n=3) or FUNCTIONS[:3]
            raise ValueError(f"unknown function {f!r}; did you mean {', '.join(near)}? "
                             f"(all {len(FUNCTIONS)}: kanegen bench --help)")

