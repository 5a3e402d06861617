"""``kanegen bench``: speed of every backend of the generated code, each checked first.

Modules: :mod:`~sim.bench.cases` (states, numeric references, the check),
:mod:`~sim.bench.backends` (Python-called backends), :mod:`~sim.bench.timing`,
:mod:`~sim.bench.c_loop` and :mod:`~sim.bench.cpp` (native loops, via
:mod:`~sim.bench.native`), :mod:`~sim.bench.generation` (generation cost),
:mod:`~sim.bench.runner` (the run, :class:`Record`), :mod:`~sim.bench.report`.
"""

from sim.bench.runner import BACKENDS, Options, Record, Result, run

__all__ = ["BACKENDS", "Options", "Record", "Result", "run"]
