"""codegen.sympy_speedups: Float.is_zero answers what SymPy's assumptions answer, and
Float's cached hash is SymPy's."""

from __future__ import annotations

import math

import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from codegen import sympy_speedups
from codegen.symbols import vector


def sympy_answer(x: sp.Float) -> bool | None:
    """SymPy's own answer: its assumptions system's property, asked of ``x``."""
    return sympy_speedups.SYMPY_IS_ZERO.fget(x)


def test_installed_by_the_symbols_module():
    assert vector("q", 1)   # codegen.symbols imported
    assert isinstance(sp.Float.is_zero, property)
    assert sp.Float.is_zero.fget is sympy_speedups._float_is_zero
    assert sympy_speedups.SYMPY_IS_ZERO is sp.Basic.is_zero
    assert sp.Float.__hash__ is sympy_speedups._float_hash


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_the_same_answer_as_sympy_for_any_float(value):
    x = sp.Float(value)
    if not isinstance(x, sp.Float):   # SymPy's own singletons (none for finite floats)
        return
    assert x.is_zero is sympy_answer(x) is (value == 0.0)


def test_floats_of_arithmetic_and_other_assumptions_unchanged():
    a, b = sp.Float(0.1), sp.Float(-0.3)
    for x in (a * 3 + b, a - a, b * b, sp.Float(-0.0), sp.Float(5e-324), sp.Float(1e308)):
        assert x.is_zero is sympy_answer(x)
        v = float(x)   # the other facts, asked first after is_zero, against the value
        assert (x.is_positive, x.is_negative, x.is_nonzero) == (v > 0, v < 0, v != 0)
        assert x.is_real is True and x.is_finite is True
    assert (a - a).is_zero and not math.isnan(float(a - a))
    s = sp.Symbol("s", real=True)
    assert (sp.Float(2.0) * s).is_zero is None and (sp.Float(0.0) * s) == 0


@given(st.floats(allow_nan=False))
def test_the_cached_hash_is_sympys(value):
    x = sp.Float(value)
    if not isinstance(x, sp.Float):   # infinities are SymPy's singletons
        return
    expected = sympy_speedups.SYMPY_FLOAT_HASH(x)
    assert hash(x) == expected == hash(x)   # computed, then cached
    assert hash(sp.Float(value)) == expected and {x: 1}[sp.Float(value)] == 1
    if value == int(value) and abs(value) < 2 ** 53:   # equal numbers, equal hashes
        assert hash(x) == hash(float(value))
