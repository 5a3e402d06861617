"""The tanh of a C function's inputs, evaluated together on vectors (issue 13).

A robot with smooth Coulomb friction has one F_c tanh(q̇ᵢ/ε) per joint in every
function that includes τ_f. Each scalar ``kg_tanh`` is ~40 instructions (a 12-term
polynomial and a division); seven of them cost a panda's ``inverse_dynamics`` about
as much as a fifth of its rigid-body work. Their arguments depend on the inputs only,
so they are all known at the top of the function: :func:`batch_tanh` replaces each
such tanh(arg) by a symbol ``_kg_tanh<k>`` and returns the C lines that compute them
with one ``kg_tanh_array`` call (``templates/c/kg_tanh.h``: W-lane vectors, W = 8 with
AVX-512F, else 4; the same formula lane-wise, so the values are kg_tanh's)::

    double _kg_tanh[7] = {2.559*qd1, ..., 5.168*qd7};
    kg_tanh_array(_kg_tanh, 7);
    const double _kg_tanh0 = _kg_tanh[0];
    ...

A function with fewer than two such tanh is left as it is.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import sympy as sp

from codegen.emit.program import Program

ARRAY = "_kg_tanh"


def batch_tanh(program: Program, value: Callable[[sp.Expr], str]
               ) -> tuple[Program, tuple[str, ...]]:
    """``program`` with its input-only tanh replaced by symbols, and the C lines (printed
    with ``value``) that define those symbols; ``(program, ())`` when there are < 2."""
    inputs = {s for _, symbols in program.inputs for s in symbols}
    exprs = [e for _, e in program.assignments] + [e for _, out in program.outputs for e in out]
    found: dict[sp.Expr, None] = {}
    for expr in exprs:   # first appearance order: deterministic output
        for node in sp.preorder_traversal(expr):
            if isinstance(node, sp.tanh) and node.args[0].free_symbols <= inputs:
                found.setdefault(node, None)
    if len(found) < 2:
        return program, ()
    symbols = {t: sp.Symbol(f"{ARRAY}{k}", real=True) for k, t in enumerate(found)}
    assignments = tuple((s, e.xreplace(symbols)) for s, e in program.assignments)
    output, *more = ((arg, tuple(e.xreplace(symbols) for e in out))
                     for arg, out in program.outputs)
    n = len(found)
    lines = (f"double {ARRAY}[{n}] = {{{', '.join(value(t.args[0]) for t in found)}}};",
             f"kg_tanh_array({ARRAY}, {n});",
             *(f"const double {s} = {ARRAY}[{k}];" for k, s in enumerate(symbols.values())))
    return (replace(program, assignments=assignments, output=output,
                    more_outputs=tuple(more)), lines)
