"""A faster ``Float.is_zero`` for the pinned SymPy (pyproject.toml: sympy 1.14.0).

SymPy answers ``x.is_zero`` of a new Float through its assumptions system: the first
query copies the class's default facts into the object, which deduces all of them again
(``StdFactKB.copy``), and then deduces from the answer. ``Mul`` and ``Add`` ask it of
every coefficient they build, and the derivations of robots with numeric geometry and
inertias build a new Float in nearly every product: of about 7650 assumption queries in
general7's derivation, 7373 are of Floats, 6586 of them ``is_zero``. The property here
answers what ``Float._eval_is_zero`` answers (the value's mpmath tuple is zero's) without
storing it among the object's facts; every other assumption is SymPy's. general7's
derivation, kinematics and regressor family: 5.71-5.95 → 4.85-4.97 CPU s.
tests/test_sympy_speedups.py compares the answers with SymPy's own.

Importing this module installs it (:mod:`codegen.symbols` does, so every process that
derives, the regressor worker too, has it).
"""

from __future__ import annotations

import sympy as sp
from mpmath.libmp import fzero

#: SymPy's own property, for the tests' comparison.
SYMPY_IS_ZERO = sp.Basic.is_zero


def _float_is_zero(self: sp.Float) -> bool:
    return self._mpf_ == fzero


def install() -> None:
    """Give ``sympy.Float`` the direct ``is_zero`` (idempotent)."""
    sp.Float.is_zero = property(_float_is_zero, doc="Whether this Float is 0 (direct).")


install()
