"""SymEngine's CSE behind SymPy's interface (codegen.emit.cse_engine) against sympy.cse.

References: the expressions themselves (the replacements substituted back give the
input exactly; evaluated at random points, to 1e-12), sympy.cse's operation counts (no
more), and a second run in a fresh interpreter with another hash seed (same text).
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
from pathlib import Path

import sympy as sp

from codegen.emit.cse_engine import cse
from codegen.emit.program import count_operations

ROOT = Path(__file__).resolve().parents[1]
x, y, z = sp.symbols("x y z", real=True)
c = sp.Float(0.12345678901234567, 17)
EXPRS = [
    (x + y) ** 2 * sp.sin(x + y) + c * sp.sign(z),
    sp.sin(x + y) * x - sp.tanh((x + y) / 3) * c,
    sp.Rational(1, 3) * (x * y * z + sp.cos(z)) / (x ** 2 + 1),
    sp.sqrt(x ** 2 + y ** 2) * (x * y * z + sp.cos(z)) + sp.Abs(y) * sp.pi,
]


def _total(replacements, reduced) -> int:
    return sum(count_operations(e) for _, e in replacements) + sum(
        count_operations(e) for e in reduced)


def _substituted(replacements, reduced):
    back = {}
    for symbol, expr in replacements:
        back[symbol] = expr.xreplace(back)
    return [e.xreplace(back) for e in reduced]


def test_cse_gives_back_the_expressions_and_their_atoms():
    replacements, reduced = cse(EXPRS, sp.numbered_symbols("_t", real=True))
    assert replacements, "nothing shared was found"
    whole = _substituted(replacements, reduced)
    rng = random.Random(1)
    for _ in range(5):
        point = {s: rng.uniform(-2, 2) for s in (x, y, z)}
        for got, want in zip(whole, EXPRS, strict=True):
            assert abs(float(got.subs(point)) - float(want.subs(point))) < 1e-12
    atoms = set().union(*(e.atoms(sp.Float) for e in whole))
    assert c in atoms and all(a._prec == c._prec for a in atoms if a == c)  # 17 digits kept
    calls = {type(f) for e in whole for f in e.atoms(sp.Function)}
    assert {sp.sin, sp.cos, sp.tanh, sp.sign, sp.Abs} <= calls


def test_cse_operations_no_more_than_sympy():
    ours = cse(EXPRS, sp.numbered_symbols("_t", real=True))
    theirs = sp.cse(EXPRS, symbols=sp.numbered_symbols("_t", real=True), order="canonical")
    assert _total(*ours) <= _total(*theirs)


def test_cse_empty_and_without_sharing():
    assert cse([], sp.numbered_symbols("_t")) == ([], [])
    replacements, reduced = cse([x + y, x * z], sp.numbered_symbols("_t"))
    assert replacements == [] and reduced == [x + y, x * z]


def test_cse_same_text_under_another_hash_seed():
    code = ("import sympy as sp; from tests.test_cse_engine import EXPRS; "
            "from codegen.emit.cse_engine import cse; "
            "print(cse(EXPRS, sp.numbered_symbols('_t', real=True)))")
    runs = {subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                           text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": seed,
                                "PYTHONPATH": str(ROOT)}).stdout
            for seed in ("1", "2")}
    assert len(runs) == 1
