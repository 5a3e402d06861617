"""The straight-line printer and the shared CSE of build_program (codegen/emit).

The printer must print the same arithmetic as SymPy's printers (values compared, since
the order of a sum's terms may differ); the shared CSE must give programs that evaluate
like their definitions, with or without a block reused from an earlier program.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from codegen.emit.program import Argument, build_program
from codegen.printers import CPrinter, NumpyPrinter, StraightLinePrinter

x, y, z = sp.symbols("x y z", real=True)
EXPRESSIONS = [
    x / 2, -x / 2, 1 / x, 1 / (x * y), 2 / x, x / (y * z), (x + y) ** 2, 1 / (x + y) ** 2,
    -3 * x * y**3 / (z + 1), sp.Rational(3, 7) * x - y, sp.sqrt(x), sp.sign(x) * abs(y) ** 0.5,
    -x - y, sp.Float(2.5, 17) * x * sp.sin(y) - sp.Float(1e-3, 17), y / x**3,
    sp.cos(x + sp.Float(0.3, 17)) * sp.sin(x + sp.Float(0.3, 17)), x**8 - x**9,
]
VALUES = {"x": 0.7, "y": -1.3, "z": 2.1}


def _numpy_value(text: str) -> float:
    return eval(text, {"numpy": np, "abs": abs}, dict(VALUES))  # the printed numpy text, in a test


def _reference(expr: sp.Expr) -> float:
    return float(expr.subs({x: VALUES["x"], y: VALUES["y"], z: VALUES["z"]}).evalf(30))


@pytest.mark.parametrize("expr", EXPRESSIONS, ids=str)
def test_straight_line_printer_prints_the_same_value(expr):
    printer = StraightLinePrinter(NumpyPrinter({"fully_qualified_modules": True}), c_trig=False)
    assert math.isclose(_numpy_value(printer.doprint(expr)), _reference(expr), rel_tol=1e-13)


def test_straight_line_printer_c_text():
    printer = StraightLinePrinter(CPrinter(), c_trig=True)
    assert printer.doprint(y / x**3) == "y/(x*x*x)"
    assert printer.doprint(1 / (x * y)) == "1.0/(x*y)"
    assert printer.doprint(-x * sp.sin(y)) == "-x*kg_sin(y)"
    assert printer.doprint(x / 2) == "(1.0/2.0)*x"
    assert printer.doprint(sp.sqrt(x)) == CPrinter().doprint(sp.sqrt(x))


@pytest.mark.parametrize("expr", EXPRESSIONS, ids=str)
def test_simd_printer_reusing_the_scalar_text_prints_what_it_prints_alone(expr):
    """The SIMD printer takes the scalar C's text of call-free subtrees only: sign,
    fabs, sqrt and sin keep their vector calls (the scalar ``sign`` has no call)."""
    from codegen.emit.backends.c.simd import SimdPrinter

    def simd(reuse=None):
        return StraightLinePrinter(SimdPrinter(), c_trig=True, trig=("kg_vsin", "kg_vcos"),
                                   broadcast="kg_vset", reuse=reuse)

    scalar = StraightLinePrinter(CPrinter(), c_trig=True)
    scalar.doprint(expr)   # its memo full first, as the C backend prints (c/generator.py)
    shared = simd(reuse=scalar)
    assert shared.value(expr) == simd().value(expr)
    if expr.has(sp.sign, sp.Abs, sp.sin):
        assert shared.doprint(expr) != scalar.doprint(expr)


def _evaluate(program, values: dict) -> list[float]:
    env = {str(s): v for s, v in values.items()}
    for symbol, expr in program.assignments:
        env[str(symbol)] = float(expr.subs({sp.Symbol(k, real=True): v for k, v in env.items()
                                            if k in {str(s) for s in expr.free_symbols}}))
    return [float(e.subs({s: env[str(s)] for s in e.free_symbols})) for e in program.output[1]]


def test_shared_cse_block_is_reused_with_extra_definitions():
    a, b = sp.symbols("_a0 _a1", real=True)
    block = ((a, x * y + x * z + sp.sin(x) * y), (b, a * a + x * y * z + sp.sin(x) * y))
    first = build_program("f", "", [(Argument("q", (3,)), (x, y, z))], block,
                          Argument("o", (2,)), [a, b])
    u = sp.Symbol("_e0", real=True)
    extra = build_program("g", "", [(Argument("q", (3,)), (x, y, z))],
                          [(u, x + 1), *block, (sp.Symbol("_e1", real=True), b * u)],
                          Argument("o", (2,)), [b * u + a, u * a])
    values = {x: 0.3, y: -0.8, z: 1.7}
    va = float(block[0][1].subs(values))
    vb = float(block[1][1].subs({**values, a: va}))
    assert np.allclose(_evaluate(first, values), [va, vb], rtol=1e-14)
    assert np.allclose(_evaluate(extra, values), [vb * 1.3 + va, 1.3 * va], rtol=1e-14)
    assigned = [s for s, _ in extra.assignments]
    assert len(assigned) == len(set(assigned))
    assert assigned.index(u) < min(assigned.index(a), assigned.index(b))
