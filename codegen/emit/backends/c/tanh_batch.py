"""The tanh of a C function's inputs, evaluated together on vectors (issue 13).

A robot with smooth Coulomb friction has one F_c tanh(q̇ᵢ/ε) per joint in every
function that includes τ_f. Each scalar ``kg_tanh`` is ~40 instructions (a 12-term
polynomial and a division); seven of them cost a panda's ``inverse_dynamics`` about
as much as a fifth of its rigid-body work. Their arguments depend on the inputs only:
:func:`batch_tanh` replaces each such tanh(arg) by a symbol ``_kg_tanh<k>`` and
returns the C statements that compute them four at a time on 4-lane vectors
(``templates/runtime/kg_tanh.h``: the same formula lane-wise, so the values are kg_tanh's),
in :data:`STAGES` stages::

    KG_TANH4_REDUCE(_kg_t0, 2.559*qd1, 4.533*qd2, 5.068*qd3, 2.795*qd4);
    ...                                   (the function's own statements)
    KG_TANH4_POLY(_kg_t0);
    ...
    KG_TANH4_FINISH(_kg_t0);
    const double _kg_tanh0 = KG_TANH4_LANE(_kg_t0, 0);

:func:`interleave` spreads the stages over the statements before the first use,
from :data:`SPREAD` [0] to [1] of the way. A tanh is a chain of ~20 dependent steps
(~100 cycles with its division). At the top of the function, the chain's waiting
steps hold scheduler entries and take ports ahead of the sin/cos every later
statement needs; spread out, each stage arrives about when its inputs are ready and
runs in the ports' idle slots. Measured on panda_friction (7 tanh, c-loop):
``inverse_dynamics`` +22 % over panda with the former stored array at the top (its
4-wide reloads of 7 scalar stores cannot be store-forwarded), +13 % with vectors built
in registers at the top, +5 % spread (docs/passivity_and_tanh_timings.md).

A function with fewer than two such tanh is left as it is (``kg_tanh``).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import replace

import sympy as sp

from codegen.emit.program import Program

SYMBOL = "_kg_tanh"
VECTOR = "_kg_t"
LANES = 4
#: The statements of one 4-lane tanh, in order (kg_tanh.h's KG_TANH4_<stage>).
STAGES = ("REDUCE", "POLY", "EXPM1", "DIVIDE", "FINISH")
#: The first and last stage sit this far (fractions) into the statements before the
#: first use of a tanh; the others evenly between. Panda_friction τ / panda τ for
#: (0.2, 0.8): 1.07, (0.5, 0.9): 1.05, others (0.1-0.6 to 0.7-1.0) 1.06-1.08; q̈ 1.00-1.05.
SPREAD = (0.5, 0.9)
_USE = re.compile(rf"\b{SYMBOL}\d+\b")


def batch_tanh(program: Program, value: Callable[[sp.Expr], str]
               ) -> tuple[Program, tuple[tuple[str, ...], ...]]:
    """``program`` with its input-only tanh replaced by symbols ``_kg_tanh<k>``, and the
    C statements (arguments printed with ``value``) that define them: one tuple per
    stage of :data:`STAGES`, the last also reading the lanes into the symbols;
    ``(program, ())`` when there are fewer than two."""
    inputs = {s for _, symbols in program.inputs for s in symbols}
    exprs = [e for _, e in program.assignments] + [e for _, out in program.outputs for e in out]
    found: dict[sp.Expr, None] = {}
    for expr in exprs:   # first appearance order: deterministic output
        for node in sp.preorder_traversal(expr):
            if isinstance(node, sp.tanh) and node.args[0].free_symbols <= inputs:
                found.setdefault(node, None)
    if len(found) < 2:
        return program, ()
    symbols = {t: sp.Symbol(f"{SYMBOL}{k}", real=True) for k, t in enumerate(found)}
    assignments = tuple((s, e.xreplace(symbols)) for s, e in program.assignments)
    output, *more = ((arg, tuple(e.xreplace(symbols) for e in out))
                     for arg, out in program.outputs)
    args = [value(t.args[0]) for t in found]
    groups = [args[i:i + LANES] + ["0.0"] * (LANES - len(args[i:i + LANES]))
              for i in range(0, len(args), LANES)]
    names = [f"{VECTOR}{g}" for g in range(len(groups))]
    stages = [tuple(f"KG_TANH4_{stage}({name});" for name in names) for stage in STAGES]
    stages[0] = tuple(f"KG_TANH4_REDUCE({name}, {', '.join(group)});"
                      for name, group in zip(names, groups, strict=True))
    stages[-1] += tuple(f"const double {s} = KG_TANH4_LANE({names[k // LANES]}, {k % LANES});"
                        for k, s in enumerate(symbols.values()))
    return (replace(program, assignments=assignments, output=output,
                    more_outputs=tuple(more)), tuple(stages))


def interleave(stages: Sequence[Sequence[str]], body: Sequence[str]) -> tuple[str, ...]:
    """``body`` (C statements) with the stage statements of :func:`batch_tanh` placed in
    order among its lines before the first one that reads a ``_kg_tanh<k>``: stage s of
    S before line ⌊F (a + (b − a) s/(S − 1))⌋, F that line's index, (a, b) = SPREAD."""
    if not stages:
        return tuple(body)
    first = next((i for i, line in enumerate(body) if _USE.search(line)), len(body))
    start, end = SPREAD
    at = [int(first * (start + (end - start) * s / (len(stages) - 1)))
          for s in range(len(stages))]
    lines: list[str] = []
    for i in range(len(body) + 1):
        for s, stage in enumerate(stages):
            if at[s] == i:
                lines.extend(stage)
        if i < len(body):
            lines.append(body[i])
    return tuple(lines)
