"""Where the JAX backend cuts a straight line into pieces that XLA compiles apart.

XLA's CPU compiler fuses elementwise operations into loop kernels and duplicates a value
into every kernel that reads it rather than storing it once: on a straight line of
thousands of shared subexpressions (the common subexpressions kanegen's CSE found), the
compiled program evaluates each of them many times. panda's mass matrix, 208
multiplications in the jitted program's StableHLO, became 1148 in the compiled HLO, and
each sin/cos of a joint angle was evaluated 16 times (issue 31). XLA does not fuse
across a ``lax.cond``, so the generated function passes the values live at a cut
through ``_kg_barrier`` (the module's helper: a ``lax.cond`` whose two branches return
its operands unchanged, ``x`` and ``x * 1.0``, exact) after the sines and cosines and
every :data:`EVERY` assignments:
each piece is then compiled on its own, its inputs read from memory. The cut changes no
value and no derivative (``cond`` is differentiable and ``jax.vmap`` makes it a select
of two equal values).
"""

from __future__ import annotations

import sympy as sp

from codegen.emit.program import Program

__all__ = ["EVERY", "cuts"]

#: Assignments between two cuts. Measured on 1000 states (busy AMD EPYC, float64): every
#: 40 or 100 beat no cut by 4-25x on panda, 100 the faster of the two; of 50, 100 and 200
#: none was best for every function (solo12's q̈: 200, panda's: 50; docs/benchmarks.md).
EVERY = 100


def cuts(program: Program, every: int = EVERY) -> dict[int, tuple[sp.Symbol, ...]]:
    """The cuts of ``program``'s straight line: index k of an assignment -> the symbols
    to pass through the barrier after it, those assigned at or before k that a later
    assignment, an output or a solve reads (in assignment order), constants left out
    (they are Python floats in the printed code, not arrays). Cuts come after the last
    sin/cos assignment (the joints' sines and cosines, the costliest values to
    duplicate) and after assignments ``every - 1``, ``2 every - 1``, ... before the
    last; one with nothing live is left out."""
    if every < 1:
        raise ValueError(f"cuts: every must be at least 1, got {every}")
    assignments = program.assignments
    end = len(assignments)
    assigned = {symbol: k for k, (symbol, _) in enumerate(assignments)}
    last_use: dict[sp.Symbol, int] = {}
    for k, (_, expr) in enumerate(assignments):
        for s in expr.free_symbols:
            if s in assigned:
                last_use[s] = k
    tail = [e for _, out in program.outputs for e in out]
    tail += [e for s in program.solves for e in s.exprs]
    for expr in tail:
        for s in sp.sympify(expr).free_symbols:
            if s in assigned:
                last_use[s] = end
    found: dict[int, tuple[sp.Symbol, ...]] = {}
    trig = [k for k, (_, expr) in enumerate(assignments) if isinstance(expr, (sp.sin, sp.cos))]
    for k in sorted({*trig[-1:], *range(every - 1, end - 1, every)} - {end - 1}):
        live = tuple(symbol for symbol, expr in assignments[:k + 1]
                     if expr.free_symbols and last_use.get(symbol, -1) > k)
        if live:
            found[k] = live
    return found
