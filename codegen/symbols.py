"""The SymPy symbols of the generated code's inputs, built in one place.

Their names come from :func:`codegen.names.joint_symbol_name` (``q1``, ``qd1``,
``s_q1``, ``gain_c1``, ...), so the names a description may not use
(:data:`codegen.names.JOINT_SYMBOL_PREFIXES`) and the names the derivations and
the function set give their inputs cannot drift apart. Every symbol is real.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

from codegen.names import joint_symbol_name
from codegen.robot import Robot


def vector(prefix: str, n: int) -> tuple[sp.Symbol, ...]:
    """``prefix1 .. prefixn``: one symbol per joint, e.g. ``vector("tau", 2) == (tau1, tau2)``."""
    return tuple(sp.Symbol(joint_symbol_name(prefix, i), real=True) for i in range(n))


def joint_symbols(n: int) -> tuple[tuple[sp.Symbol, ...], ...]:
    """(q, q̇, q̈) symbols ``q1..qn``, ``qd1..``, ``qdd1..``: the documented input names."""
    return tuple(vector(name, n) for name in ("q", "qd", "qdd"))


def sincos(i: int) -> tuple[sp.Symbol, sp.Symbol]:
    """The symbols ``s_qi``, ``c_qi`` standing for sin and cos of joint ``i`` (0-based)."""
    return (sp.Symbol(joint_symbol_name("s_q", i), real=True),
            sp.Symbol(joint_symbol_name("c_q", i), real=True))


def trig_definitions(robot: Robot, q: Sequence[sp.Symbol], first: int = 0
                     ) -> list[tuple[sp.Symbol, sp.Expr]]:
    """``s_qi = sin(qi)``, ``c_qi = cos(qi)`` for each joint whose kind is trigonometric
    (revolute): computed once. ``q`` are the joints' coordinates, named from index
    ``first`` of the configuration (7 on a floating base: ``s_q8 = sin(q8)`` for the first
    joint)."""
    return [(symbol, fn(q[i]))
            for i, joint in enumerate(robot.joints) if joint.kind.trigonometric
            for symbol, fn in zip(sincos(first + i), (sp.sin, sp.cos), strict=True)]
