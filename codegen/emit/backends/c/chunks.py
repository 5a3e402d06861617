"""A large C function as a chain of smaller ones, which gcc compiles in linear time.

gcc's time on one straight-line function grows about with the square of its length
(register allocation, scheduling and the store passes over one huge block): solo12's
``contact_dynamics_derivatives`` (82 825 operations) took 84 s of ``gcc -O3`` alone.
:func:`chunked` cuts the printed statements of a function of more than
:data:`SPLIT_OPERATIONS` operations and output entries into pieces of about
:data:`CHUNK_OPERATIONS` operations, each a ``static`` non-inlined function
(``KG_PIECE``, ``kg_common.h``) of the same arguments plus a workspace: the values one
piece defines and a later one reads pass through the workspace's slots (a slot is reused
once its last reader has run), and the local arrays (the ``kg_sincos_n`` batch, a solve's
factors) live in it. An output entry is stored in the piece that computes its last
operand. Measured on solo12 (Zen 5, one thread, medians of 21 interleaved rounds):
``contact_dynamics_derivatives`` compiles in 7.6 s and takes 0.91 × the time of the
whole function, ``inverse_dynamics_derivatives`` 0.56 ×, ``coriolis_matrix`` 0.63-0.84 ×,
``forward_dynamics_derivatives`` 0.94 ×, the others 0.98-1.04 × (the compiler spills
most of a large function's values to the stack anyway, and allocates registers better
in small ones). Values are the same to rounding: a multiply-add no longer fuses across a
cut (solo12: 2e-13 of 2e3).

Cuts fall only between complete statements: never inside a ``{ ... }`` block, between a
``double s, c;`` and the ``kg_sincos`` that defines them, or inside the staged tanh
(``KG_TANH4_*``, whose vector locals the macros declare). Every generated name this
reads is one the C printer wrote (:mod:`codegen.emit.backends.c.printer`).
"""

from __future__ import annotations

import heapq
import re
from dataclasses import dataclass, replace
from functools import cached_property

from codegen.emit.context import Printed
from codegen.manifest import Function
from codegen.templating import c_signature

#: Functions of more operations and output entries than this are cut (the manifest's
#: count; an output entry is a store, which costs gcc's store passes about as much).
SPLIT_OPERATIONS = 3000
#: Operations per piece (counted on the printed text: one per arithmetic operator).
CHUNK_OPERATIONS = 1500

_NAME = re.compile(r"(?<![\w.])[A-Za-z_]\w*")
_ARRAYS = re.compile(r"^(KG_SOLVE_ALIGNED )?double (\w+\[\d+\](?:, \w+\[\d+\])*);$")
_ARRAY = re.compile(r"(\w+)\[(\d+)\]")
_OPERATOR = re.compile(r"[-+*/](?!=)")


@dataclass(frozen=True)
class Flavour:
    """What the pieces of one kind of function look like.

    Attributes
    ----------
    real
        The type of a value: ``double`` (the scalar C) or ``kg_vd`` (the SIMD variants).
    name
        The function's name; the pieces are ``kg_<name>_<k>``, the workspace
        ``struct kg_<name>_ws``.
    parameters
        The function's parameter list (C text), the pieces' first parameters.
    arguments
        The parameters' names, in order.
    """

    real: str
    name: str
    parameters: str
    arguments: tuple[str, ...]

    @cached_property
    def const(self) -> re.Pattern[str]:
        """``const <real> x = ...``: defines x."""
        return re.compile(rf"^const {re.escape(self.real)} (\w+) = ")

    @cached_property
    def pair(self) -> re.Pattern[str]:
        """``<real> s, c;``: declares the two values the next statement defines."""
        return re.compile(rf"^{re.escape(self.real)} (\w+), (\w+);$")

    @cached_property
    def unpack(self) -> re.Pattern[str]:
        """``const <real> x = in[k];``: reads an input."""
        return re.compile(rf"^const {re.escape(self.real)} (\w+) = \w+\[\d+\];$")


def parameter_list(signature: str) -> str:
    """The parameter list of a C function's signature: the text between its parentheses."""
    return signature[signature.index("(") + 1:signature.rindex(")")]


def scalar_flavour(sig: Function) -> Flavour:
    """The scalar C's pieces of ``sig`` (its signature: :func:`codegen.templating.c_signature`)."""
    return Flavour("double", sig.c_name, parameter_list(c_signature(sig)),
                   (*(a.name for a in sig.inputs), *sig.output_names))


def chunked(printed: Printed, size: int, flavour: Flavour | None = None) -> Printed:
    """``printed`` as pieces when its function's ``size`` (operations and output entries)
    is more than :data:`SPLIT_OPERATIONS`, else unchanged. The workspace's type and the
    pieces are the lines of ``extra["pieces"]`` (printed before the function); the
    function declares the workspace and calls the pieces in order. ``flavour``: the
    scalar C's (default) or the SIMD variants'."""
    if size <= SPLIT_OPERATIONS:
        return printed
    flavour = scalar_flavour(printed.sig) if flavour is None else flavour
    statements = _statements(printed.body, flavour)
    groups = _cut(_early_stores(statements, printed.store, flavour))
    if len(groups) < 2:
        return printed
    return _assemble(printed, groups, [a for s in statements for a in s.arrays], flavour)


class _Statement:
    """Lines that go together, the scalars they define and the names they read."""

    def __init__(self, lines: list[str], flavour: Flavour) -> None:
        self.lines = lines
        self.defines: list[str] = []
        for line in lines:
            match = flavour.const.match(line) or flavour.pair.match(line)
            if match:
                self.defines.extend(match.groups())
        self.arrays: list[tuple[str, str]] = []   # declarations: (qualifier, "name[n]")
        if len(lines) == 1 and (match := _ARRAYS.match(lines[0])):
            self.arrays = [(match.group(1) or "", a) for a in match.group(2).split(", ")]
        text = " ".join(lines)
        self.reads = set(_NAME.findall(text)) - set(self.defines)
        self.operations = len(_OPERATOR.findall(text))


def _statements(lines: tuple[str, ...], flavour: Flavour) -> list[_Statement]:
    """``lines`` grouped so that no cut falls inside a group (see the module's text)."""
    tanh = [k for k, line in enumerate(lines) if "KG_TANH4_" in line]
    groups: list[list[str]] = []
    current: list[str] = []
    depth = 0
    for k, line in enumerate(lines):
        current.append(line)
        depth += line.count("{") - line.count("}")
        inside_tanh = bool(tanh) and tanh[0] <= k < tanh[-1]
        if depth == 0 and not flavour.pair.match(line) and not inside_tanh:
            groups.append(current)
            current = []
    if current:
        groups.append(current)
    return [_Statement(g, flavour) for g in groups]


def _early_stores(body: list[_Statement], store: tuple[str, ...], flavour: Flavour
                  ) -> list[_Statement]:
    """``body`` with each output store right after the statement that defines the last
    value it reads (first, if none), so that no value passes through the workspace only
    to be stored at the end."""
    defined_at = {d: k for k, s in enumerate(body) for d in s.defines}
    after: dict[int, list[_Statement]] = {}
    for line in store:
        statement = _Statement([line], flavour)
        at = max((defined_at.get(r, -1) for r in statement.reads), default=-1)
        after.setdefault(at, []).append(statement)
    out = list(after.get(-1, ()))
    for k, statement in enumerate(body):
        out.append(statement)
        out += after.get(k, ())
    return out


def _cut(statements: list[_Statement]) -> list[list[_Statement]]:
    """Consecutive pieces of about :data:`CHUNK_OPERATIONS` operations; the array
    declarations are left out (they become the workspace's)."""
    groups: list[list[_Statement]] = [[]]
    load = 0
    for statement in statements:
        if statement.arrays:
            continue
        if load >= CHUNK_OPERATIONS:
            groups.append([])
            load = 0
        groups[-1].append(statement)
        load += statement.operations
    return [g for g in groups if g]


def _assemble(printed: Printed, groups: list[list[_Statement]],
              arrays: list[tuple[str, str]], flavour: Flavour) -> Printed:
    """The pieces, their workspace (its slots, and ``arrays``, the body's local arrays as
    (qualifier, declarator)) and the function that calls them."""
    name, real = flavour.name, flavour.real
    inputs = {}   # input value -> its read line
    for line in printed.unpack:
        match = flavour.unpack.match(line)
        if match:
            inputs[match.group(1)] = line
    array_names = {_ARRAY.match(a).group(1) for _, a in arrays}
    defined_in: dict[str, int] = {}
    for k, group in enumerate(groups):
        for statement in group:
            defined_in.update((d, k) for d in statement.defines)
    last_read: dict[str, int] = {}
    for k, group in enumerate(groups):
        for statement in group:
            for r in statement.reads:
                if r in defined_in and defined_in[r] < k:
                    last_read[r] = k
    slots = _slots(last_read, defined_in, groups)
    workspace = f"kg_{name}_ws"
    lines = [f"/* {name} in {len(groups)} pieces (codegen/emit/backends/c/chunks.py). */",
             f"struct {workspace} {{",
             f"    {real} v[{max(1, max(slots.values(), default=0) + 1)}];",
             *(f"    {qualifier}double {a};" for qualifier, a in arrays),
             "};"]
    for k, group in enumerate(groups):
        reads = set().union(*(s.reads for s in group))
        body = [inputs[r] for r in inputs if r in reads]
        body += [f"double *const {a} = kg_w->{a};" for a in sorted(array_names & reads)]
        body += [f"const {real} {r} = kg_w->v[{slots[r]}];"
                 for r in sorted((r for r in reads if r in slots and defined_in[r] < k),
                                 key=slots.__getitem__)]
        for statement in group:
            body += statement.lines
            body += [f"kg_w->v[{slots[d]}] = {d};" for d in statement.defines
                     if d in slots and defined_in[d] == k]
        used = set(_NAME.findall(" ".join(body)))
        body = [f"(void) {p};" for p in (*flavour.arguments, "kg_w") if p not in used] + body
        lines += ["", f"static KG_PIECE void kg_{name}_{k}({flavour.parameters}, "
                      f"struct {workspace} *KG_RESTRICT kg_w)", "{",
                  *(f"    {line}" for line in body), "}"]
    arguments = ", ".join((*flavour.arguments, "&kg_w"))
    calls = tuple(f"kg_{name}_{k}({arguments});" for k in range(len(groups)))
    return replace(printed, unpack=(), body=(f"struct {workspace} kg_w;", *calls), store=(),
                   extra={**printed.extra, "pieces": tuple(lines)})


def _slots(last_read: dict[str, int], defined_in: dict[str, int],
           groups: list[list[_Statement]]) -> dict[str, int]:
    """A workspace slot for each value read by a later piece; a slot is free again for a
    value defined in a piece after its last reader (deterministic: definition order)."""
    order = [d for group in groups for s in group for d in s.defines if d in last_read]
    slots: dict[str, int] = {}
    free: list[int] = []                # heap: the lowest free slot first
    live: list[tuple[int, int]] = []    # heap of (last reader, slot)
    count = 0                           # slots so far
    for value in order:
        k = defined_in[value]
        while live and live[0][0] < k:
            heapq.heappush(free, heapq.heappop(live)[1])
        if free:
            slot = heapq.heappop(free)
        else:
            slot, count = count, count + 1
        slots[value] = slot
        heapq.heappush(live, (last_read[value], slot))
    return slots
