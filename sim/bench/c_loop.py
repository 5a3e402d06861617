"""The ``c-loop`` mode: generated C timed by a C harness (``sim/bench/templates/bench_loop.c.j2``).

The harness is compiled with the generated sources and the extension's flags
(-O3 -march=native -ffp-contract=fast -fvisibility=hidden: the generated parts' objects
are the extension's, shared through :mod:`sim.toolchain.objects`), cached by content
(:mod:`sim.bench.native`), fed the benchmark's states through a binary file, and prints,
per function, ns per call over the repeats (wall clock and the thread's CPU time) and its
outputs at the first states, which are checked against the numeric path like every other
backend.
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from codegen.emit.context import Context
from codegen.manifest import Argument
from codegen.templating import render
from sim import toolchain
from sim.bench import native
from sim.bench.cases import CHECK, POOL, Case

#: backend -> (C name prefix, header, sources) of a generated folder (``{c_sources}``: the
#: parts of the scalar C that define the timed functions).
SOURCES = {
    "jinja-c": ("", "{robot}.h", ("{c_sources}",)),
    "casadi-c": ("casadi_", "{robot}_casadi_adapter.h",
                 ("{robot}_casadi_adapter.c", "{robot}_casadi.c")),
}
FLAGS = (*toolchain.OPT_FLAGS, *toolchain.STD_FLAGS, "-fvisibility=hidden")


@dataclass(frozen=True)
class LoopResult:
    """One function's timing from a native loop: ns per call per repeat by the wall
    clock (``samples``) and by the thread's CPU time (``cpu_samples``), outputs."""

    samples: tuple[float, ...]
    calls: int
    outputs: np.ndarray
    cpu_samples: tuple[float, ...] = ()


def loop_results(data: dict) -> dict[str, LoopResult]:
    """The :class:`LoopResult` of each function in a harness's JSON."""
    return {f["name"]: LoopResult(tuple(f["ns"]), int(f["calls"]),
                                  np.asarray(f["outputs"], dtype=float), tuple(f["cpu_ns"]))
            for f in data["functions"]}


def harness_spec(case: Case, backend: str, every_output: bool = False) -> Context:
    """The one spec object of ``bench_loop.c.j2``: the manifest of ``case``'s functions
    (C names of ``backend``) and, in ``extra``, the arrays of the states file and whether
    a function with several outputs prints them all (``every_output``, concatenated) or
    its first only."""
    prefix, header, _ = SOURCES[backend]
    manifest = case.package.manifest
    if prefix:
        manifest = manifest.with_c_prefix(prefix)
    functions = tuple(manifest.function(name) for name in case.functions)
    arrays: dict[str, Argument] = {}
    for f in functions:
        for a in f.inputs:
            arrays.setdefault(a.name, a)
    order = [a for a in ("q", "qd", "qdd", "tau", "q_ref", "qd_ref", "qdd_ref", "qd_r", "qdd_r",
                         "gains", "correction", "x", "u", "dt", "p")
             if a in arrays]
    return Context(dataclasses.replace(manifest, functions=functions),
                   header=header.format(robot=case.name),
                   extra={"backend": backend, "states": POOL, "check": CHECK,
                          "arrays": [arrays[a] for a in order], "every_output": every_output})


def run_c_loop(case: Case, backend: str, repeats: int, target_ns: float, count: int = POOL,
               every_output: bool = False) -> dict[str, LoopResult]:
    """Build (or reuse) and run the harness of ``case``'s functions for ``backend``.

    The loop cycles over the first ``count`` states: the default pool stays in cache;
    a batch-sized count streams its states from memory as a batched call does. The
    outputs checked are a function's first, or with ``every_output`` all of them,
    concatenated (``kanegen bench``'s rows of ``contact_dynamics``: q̈ and λ).
    """
    spec = harness_spec(case, backend, every_output)
    source = render("bench_loop.c.j2", spec, native.TEMPLATES)
    folder = Path(case.package.folder)
    needed = case.package.manifest.c_sources_of([f.c_name for f in spec.manifest.functions])
    sources = [folder / name for s in SOURCES[backend][2]
               for name in (needed if s == "{c_sources}" else (s.format(robot=case.name),))]
    exe = native.executable(f"{case.name}_{backend.replace('-', '_')}_loop", source, ".c",
                            FLAGS, inputs=sources, include_dirs=[folder], libs=["-lm"])
    with tempfile.TemporaryDirectory(prefix="kanegen-bench-") as tmp:
        states = Path(tmp) / "states.bin"
        with open(states, "wb") as fh:
            for a in spec.extra["arrays"]:
                np.ascontiguousarray(case.states[a.name][:count], dtype=np.float64).tofile(fh)
        data = native.run_json([exe.path, states, f"{target_ns:.0f}", str(repeats), str(count)])
    return loop_results(data)
