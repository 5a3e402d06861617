"""A faster ``Float.is_zero`` and a cached ``Float.__hash__`` for the pinned SymPy
(pyproject.toml: sympy 1.14.0).

SymPy answers ``x.is_zero`` of a new Float through its assumptions system: the first
query copies the class's default facts into the object, which deduces all of them again
(``StdFactKB.copy``), and then deduces from the answer. ``Mul`` and ``Add`` ask it of
every coefficient they build, and the derivations of robots with numeric geometry and
inertias build a new Float in nearly every product: of about 7650 assumption queries in
general7's derivation, 7373 are of Floats, 6586 of them ``is_zero``. The property here
answers what ``Float._eval_is_zero`` answers (the value's mpmath tuple is zero's) without
storing it among the object's facts; every other assumption is SymPy's. general7's
derivation, kinematics and regressor family: 5.71-5.95 → 4.85-4.97 CPU s.

``Float.__hash__`` converts the value to a Python float on every call (``hash(float(x))``),
and every dictionary and set of expressions hashes their Floats again: general7's
generation hashed about 95000 Floats (cProfile: 0.8 of 14.2 s). The hash here is
SymPy's, computed once and kept in the ``_mhash`` slot every Basic has for its own
cached hash (a Float never changes). general7's derivation, kinematics and regressor
family with both: 4.13-4.77 → 3.72-4.33 CPU s (three runs each, the hash alone).

tests/test_sympy_speedups.py compares the answers with SymPy's own.

Importing this module installs it (:mod:`codegen.symbols` does, so every process that
derives, the regressor worker too, has it).
"""

from __future__ import annotations

import sympy as sp
from mpmath.libmp import fzero

#: SymPy's own property and hash, for the tests' comparison.
SYMPY_IS_ZERO = sp.Basic.is_zero
SYMPY_FLOAT_HASH = sp.Float.__dict__["__hash__"]


def _float_is_zero(self: sp.Float) -> bool:
    return self._mpf_ == fzero


def _float_hash(self: sp.Float) -> int:
    h = self._mhash
    if h is None:
        h = self._mhash = SYMPY_FLOAT_HASH(self)
    return h


def install() -> None:
    """Give ``sympy.Float`` the direct ``is_zero`` and the cached hash (idempotent)."""
    sp.Float.is_zero = property(_float_is_zero, doc="Whether this Float is 0 (direct).")
    sp.Float.__hash__ = _float_hash


install()
