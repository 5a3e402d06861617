"""C99 backend: one ``<robot>.c`` and ``<robot>.h`` per robot, from Jinja templates.

Each function is ``void <robot>_<name>(const double *in..., double *out)``: flat
row-major arrays, no heap, no static state (re-entrant), ``-std=c99 -pedantic`` clean;
the header also compiles as C++11..20 (``KG_RESTRICT``, ``extern "C"``, from the plain
``kg_common.h``). The sine and cosine of one argument are computed together by the
branch-free ``kg_sincos`` of the plain ``templates/runtime/kg_sincos.h``; the tanh of the
inputs (smooth friction) together on vectors, in stages spread among the statements
(:mod:`.tanh_batch`). A :class:`~codegen.emit.program.Solve` or
:class:`~codegen.emit.program.RowSolve` epilogue is a vector kernel of the plain
``templates/runtime/kg_solve.h`` (``kg_ldlt_solve``, ``kg_ltdl_solve``, ``kg_rows_solve``),
its right-hand sides written as vectors of 8 as soon as they are known (:func:`_early`).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence

import sympy as sp

from codegen.emit.backends.c.chunks import chunked
from codegen.emit.backends.c.tanh_batch import batch_tanh, interleave
from codegen.emit.context import Printed
from codegen.emit.program import Program, RowSolve, Solve
from codegen.manifest import Function
from codegen.printers import CPrinter, StraightLinePrinter

#: One printer for every function: shared definitions are printed once (the SIMD
#: backend's reuses its arithmetic).
C_PRINTER = StraightLinePrinter(CPrinter(), c_trig=True)
#: Row stride unit of a solve's right-hand side (``KG_SOLVE_PAD`` of kg_solve.h).
PAD = 8


def statements(assignments, value: Callable[[sp.Expr], str], real: str = "double",
               sincos: str = "kg_sincos") -> tuple[str, ...]:
    """``const <real> x = value(expr);`` per assignment; a ``sin(a)`` and a ``cos(a)`` of the
    same argument become one ``sincos`` call where the first of them stood (the scalar C
    and, with a vector type, the SIMD backend); in the scalar C, two or more such pairs
    become one ``kg_sincos_n`` call (:func:`_sincos_batch`), which the compiler runs on
    SIMD lanes: general7's M 6 % faster, bitwise the same results."""
    trig: dict[sp.Expr, dict[str, sp.Symbol]] = {}
    for symbol, expr in assignments:
        if isinstance(expr, (sp.sin, sp.cos)):
            trig.setdefault(expr.args[0], {})[type(expr).__name__] = symbol
    lines, done = [], set()
    # the scalar C: the sincos of two or more arguments in one kg_sincos_n call
    batched, at = _sincos_batch(assignments, trig) if real == "double" else ([], -1)
    done.update(batched)
    for k, (symbol, expr) in enumerate(assignments):
        if k == at:
            lines.extend(_batch_lines(batched, trig, value))
        if isinstance(expr, (sp.sin, sp.cos)):
            arg = expr.args[0]
            pair = trig[arg]
            if len(pair) == 2:
                if arg not in done:
                    done.add(arg)
                    sin, cos = pair["sin"].name, pair["cos"].name
                    lines.append(f"{real} {sin}, {cos};")
                    lines.append(f"{sincos}({value(arg)}, &{sin}, &{cos});")
                continue
        lines.append(f"const {real} {symbol.name} = {value(expr)};")
    if at == len(assignments):
        lines.extend(_batch_lines(batched, trig, value))
    return tuple(lines)


def _sincos_batch(assignments, trig) -> tuple[list[sp.Expr], int]:
    """The arguments whose sin and cos one ``kg_sincos_n`` call computes, and the index of
    the assignment it stands before: the first that uses one of their sines or cosines,
    every argument defined before it (at least two arguments, else none)."""
    defined = {symbol: k for k, (symbol, _) in enumerate(assignments)}
    args = [a for a, pair in trig.items() if len(pair) == 2]
    while True:
        outputs = {pair[f] for a in args for pair in [trig[a]] for f in ("sin", "cos")}
        first = next((k for k, (symbol, expr) in enumerate(assignments)
                      if symbol not in outputs and expr.free_symbols & outputs),
                     len(assignments))
        kept = [a for a in args if all(defined.get(s, -1) < first for s in a.free_symbols)]
        if kept == args:
            break
        args = kept
    return (args, first) if len(args) >= 2 else ([], -1)


def _batch_lines(args, trig, value) -> list[str]:
    """One ``kg_sincos_n`` over ``args`` (its loop runs on SIMD lanes), then the sines and
    cosines by their symbols."""
    n = len(args)
    lines = [f"double kg_trig_x[{n}], kg_trig_s[{n}], kg_trig_c[{n}];"]
    lines += [f"kg_trig_x[{k}] = {value(a)};" for k, a in enumerate(args)]
    lines.append(f"kg_sincos_n({n}, kg_trig_x, kg_trig_s, kg_trig_c);")
    for k, a in enumerate(args):
        lines.append(f"const double {trig[a]['sin'].name} = kg_trig_s[{k}];")
        lines.append(f"const double {trig[a]['cos'].name} = kg_trig_c[{k}];")
    return lines


def c_function(signature: Function, program: Program) -> Printed:
    """Print ``program`` (whose manifest entry is ``signature``) as a C function body."""
    printer = C_PRINTER
    used = set().union(*(e.free_symbols for _, e in program.assignments),
                       *(e.free_symbols for _, out in program.outputs for e in out),
                       *(e.free_symbols for s in program.solves for e in s.exprs))
    unpack = tuple(
        f"const double {symbol.name} = {arg.name}[{k}];"
        for arg, symbols in program.inputs
        for k, symbol in enumerate(symbols)
        if symbol in used
    ) + tuple(f"(void) {arg.name};" for arg, symbols in program.inputs
              if not used.intersection(symbols))
    program, tanh_stages = batch_tanh(program, printer.doprint)   # after `used`: args stay
    body = interleave(tanh_stages, statements(program.assignments, printer.doprint))
    targets = [arg.name for arg, _ in program.outputs] if program.more_outputs else ["out"]
    solved = {t for s in program.solves for t in s.targets}
    store = tuple(line for j, (target, (_, exprs)) in enumerate(zip(targets, program.outputs,
                                                                    strict=True))
                  if j not in solved for line in zero_runs(target, exprs, printer.doprint))
    declarations, early = [], []
    for number, solve in enumerate(program.solves):
        lines = _solve_lines(program, solve, targets, printer.doprint, f"kg_{number}")
        declarations += lines[0]
        early += lines[1]
        # the kernel as soon as its inputs are known (M⁻¹ long before ∂q̈/∂x)
        ready = sp.Add(*(e for e, _ in lines[1]), evaluate=False)
        early += [(ready, line) for line in lines[2]]
    if early:
        body = (*declarations, *_early(body, early))
    size = program.operations + sum(len(exprs) for _, exprs in program.outputs)
    return chunked(Printed(signature, unpack, body, store), size)


#: Runs of at least this many zeros in an output are one ``memset``: a tree's regressor
#: (talos_reduced: 9685 of its 12 540 entries) took gcc 31 s as single stores.
ZERO_RUN = 8


def zero_runs(target: str, exprs, value: Callable[[sp.Expr], str]) -> list[str]:
    """``target[k] = expr;`` per entry, a run of :data:`ZERO_RUN` or more zeros as one
    ``memset``."""
    lines, k = [], 0
    while k < len(exprs):
        end = k
        while end < len(exprs) and exprs[end] == 0:
            end += 1
        if end - k >= ZERO_RUN:
            lines.append(f"memset({target} + {k}, 0, {end - k} * sizeof *{target});")
            k = end
        else:
            lines.append(f"{target}[{k}] = {value(exprs[k])};")
            k += 1
    return lines


def _layout(program: Program, solve: Solve | RowSolve) -> tuple[int, int, list[int], int]:
    """(n, m, starts, ld) of ``solve``'s B in ``kg_solve.h``: n rows ld apart (a multiple
    of ``PAD``), target t's m columns from ``starts[t]`` on; targets of one shape. A
    chain's targets each start at a multiple of ``PAD`` (m rounded up), a tree's and a
    :class:`RowSolve`'s follow each other (one vector may hold the end of one and the
    start of the next)."""
    blocks = program.solve_blocks(solve)
    m = blocks[0][2]
    if any(w != m for _, _, w in blocks):
        raise ValueError(f"{program.name}: the targets of a solve must have one shape")
    packed = isinstance(solve, RowSolve) or solve.parents is not None
    span = m if packed else -(-m // PAD) * PAD
    count = len(blocks)
    return solve.rows, m, [k * span for k in range(count)], -(-span * count // PAD) * PAD


def solve_size(program: Program) -> int:
    """The largest n · ld (B's doubles, ``KG_SOLVE_MAX`` of kg_solve.h) of ``program``'s
    solves; 0 without."""
    sizes = [0]
    for solve in program.solves:
        n, _, _, ld = _layout(program, solve)
        sizes.append(n * ld)
    return max(sizes)


def _rhs_stores(program: Program, solve: Solve | RowSolve, value, name: str):
    """The stores of B (:func:`_layout`, the padding zero): by vectors of 8
    (``KG_SOLVE_ROW8``), a vector that holds two targets' entries entry by entry, each as
    soon as it is known."""
    n, m, starts, ld = _layout(program, solve)
    blocks = program.solve_blocks(solve)
    stores = []
    for i in range(n):
        row: list[sp.Expr] = [sp.S.Zero] * ld
        for (t, b, _), start in zip(blocks, starts, strict=True):
            source, r = (t, i) if i < solve.split else (b, i - solve.split)
            row[start:start + m] = program.outputs[source][1][r * m:(r + 1) * m]
        for j in range(0, ld, PAD):
            group = row[j:j + PAD]
            owners = {t for k in range(j, j + PAD) for t, start in enumerate(starts)
                      if start <= k < start + m}
            if len(owners) > 1:
                stores += [(e, f"{name}_b[{i * ld + j + k}] = {value(e)};")
                           for k, e in enumerate(group)]
                continue
            stores.append((sp.Add(*group, evaluate=False), f"KG_SOLVE_ROW8({name}_b + "
                           f"{i * ld + j}, {', '.join(value(e) for e in group)});"))
    return stores


def _int_array(name: str, values: Sequence[int]) -> str:
    return f"  static const int {name}[{len(values)}] = {{{', '.join(map(str, values))}}};"


def _solve_lines(program: Program, solve: Solve | RowSolve, targets, value, name: str):
    """A :class:`Solve` or :class:`RowSolve` epilogue (``kg_solve.h``): (declarations,
    stores, tail). The stores (each with the expression it writes) put the factors and B
    (:func:`_rhs_stores`) into local arrays; the tail is ``kg_ldlt_solve`` (a chain),
    ``kg_ltdl_solve`` (a tree: with the parent array, and L's entries stored at the
    ancestors only) or ``kg_rows_solve`` (a row program: its tables of rows and one
    factor per operation), which writes the targets, scaled. Targets of one shape."""
    n, m, _, ld = _layout(program, solve)
    count = len(solve.targets)
    outs = ", ".join(targets[t] for t in (*solve.targets, *solve.below))
    head = f"{{ double *const {name}_out[{count + len(solve.below)}] = {{{outs}}};"
    if isinstance(solve, RowSolve):
        steps = solve.program
        declarations = (f"double {name}_f[{len(steps)}];",
                        f"KG_SOLVE_ALIGNED double {name}_b[{n * ld}];")
        stores = [(solve.factors[f], f"{name}_f[{s}] = {value(solve.factors[f])};")
                  for s, (_, _, f) in enumerate(steps)]
        stores += _rhs_stores(program, solve, value, name)
        tail = (head, _int_array(f"{name}_dst", [i for i, _, _ in steps]),
                _int_array(f"{name}_src", [-1 if k is None else k for _, k, _ in steps]),
                f"  kg_rows_solve({n}, {solve.split}, {m}, {ld}, {float(solve.scale)!r}, "
                f"{count}, {len(steps)}, {name}_dst, {name}_src, {name}_f, {name}_b, "
                f"{name}_out); }}")
        return declarations, stores, tail
    packed = iter(solve.lower)
    lower = {(i, k): next(packed) for i in range(n) for k in range(i)}
    declarations = (f"double {name}_l[{n * n}], {name}_d[{n}];",
                    f"KG_SOLVE_ALIGNED double {name}_b[{n * ld}];")
    stores = [(lower[i, k], f"{name}_l[{i * n + k}] = {value(lower[i, k])};")
              for i in range(n) for k in sorted(solve.ancestors(i))]
    stores += [(e, f"{name}_d[{i}] = {value(e)};") for i, e in enumerate(solve.inv_d)]
    stores += _rhs_stores(program, solve, value, name)
    arguments = f"{n}, {m}, {ld}, {float(solve.scale)!r}, "
    if solve.parents is None:
        call = f"kg_ldlt_solve({arguments}{name}_l, {name}_d, {name}_b, {name}_out);"
        tree = ()
    else:
        ends = subtree_ends(solve.parents)
        end = f"{name}_end" if ends is not None else "NULL"
        call = (f"kg_ltdl_solve({arguments}{count}, {name}_parent, {end}, "
                f"{name}_l, {name}_d, {name}_b, {name}_out);")
        tree = (_int_array(f"{name}_parent", solve.parents),)
        if ends is not None:
            tree += (_int_array(f"{name}_end", ends),)
    return declarations, stores, (head, *tree, f"  {call} }}")


def subtree_ends(parents: Sequence[int]) -> list[int] | None:
    """One past the last row of each row's subtree, when every subtree is a contiguous
    range of rows (a depth-first order); else None."""
    n = len(parents)
    ends = list(range(1, n + 1))
    for i in reversed(range(n)):   # children after parents: a subtree's end is its max
        if parents[i] >= 0:
            ends[parents[i]] = max(ends[parents[i]], ends[i])
    size = [1] * n
    for i in reversed(range(n)):
        if parents[i] >= 0:
            size[parents[i]] += size[i]
    if any(ends[i] - i != size[i] for i in range(n)):
        return None
    return ends


_DEFINES = re.compile(r"^const double (\w+) =|^kg_sincos\(.*, &(\w+), &(\w+)\);$")


def _early(body: tuple[str, ...], stores) -> tuple[str, ...]:
    """``body`` with each (expression, line) of ``stores`` right after the statement that
    defines the last symbol it reads (first, if it reads none). Written as soon as it is
    known, a local array a vector kernel then loads is in the cache by then, not in the
    store buffer (a vector load of recent scalar stores waits for them to retire)."""
    defined: dict[str, int] = {}
    for k, line in enumerate(body):
        match = _DEFINES.match(line)
        if match:
            defined.update((name, k) for name in match.groups() if name)
    after: dict[int, list[str]] = {}
    for expr, line in stores:
        at = max((defined.get(s.name, -1) for s in expr.free_symbols), default=-1)
        after.setdefault(at, []).append(line)
    lines = list(after.get(-1, ()))
    for k, line in enumerate(body):
        lines.append(line)
        lines += after.get(k, ())
    return tuple(lines)
