"""The branch-free ``kg_tanh`` of the generated C against libm and high precision.

The plain header ``templates/runtime/kg_tanh.h`` (copied into every package), compiled on its
own as the generated code is (``sim.toolchain.OPT_FLAGS``) and called through ctypes on
arrays: the error bound its comment states over millions of points (uniform over the
whole reduction range, log-uniform magnitudes down to subnormals), against mpmath at
120 bits on a sample, the saturation, oddness, and the special values (±0, ±inf, NaN).
"""

from __future__ import annotations

import ctypes

import mpmath
import numpy as np
import pytest
import sympy as sp

from codegen.emit.backends.c.printer import C_PRINTER, statements
from codegen.emit.backends.c.tanh_batch import SPREAD, STAGES, batch_tanh, interleave
from codegen.emit.program import Argument, Program
from codegen.templating import RUNTIME, RUNTIME_FOLDER
from sim import toolchain

ULPS_VS_LIBM = 3.0         # libm's tanh is itself within about 1 ulp
ULPS_VS_EXACT = 2.5
WRAPPER = """
#include "kg_tanh.h"
#include "kg_simd.h"

void tanh_array(const double *x, long n, double *y)
{
    long i;
    for (i = 0; i < n; ++i)
        y[i] = kg_tanh(x[i]);
}

/* the generated C's staged form: KG_TANH4_* on 4 lanes, the rest zero-padded */
void tanh_vector(const double *x, long n, double *y)
{
    long i, j;
    for (i = 0; i < n; i += 4) {
        double in[4] = {0.0, 0.0, 0.0, 0.0};
        for (j = 0; j < 4 && i + j < n; ++j)
            in[j] = x[i + j];
        {
            KG_TANH4_REDUCE(v, in[0], in[1], in[2], in[3]);
            KG_TANH4_POLY(v);
            KG_TANH4_EXPM1(v);
            KG_TANH4_DIVIDE(v);
            KG_TANH4_FINISH(v);
            for (j = 0; j < 4 && i + j < n; ++j)
                y[i + j] = KG_TANH4_LANE(v, j);
        }
    }
}

/* the SIMD header's kg_vtanh, KG_SIMD_W lanes at a time (the rest by kg_tanh) */
void tanh_simd(const double *x, long n, double *y)
{
    long i = 0;
#if KG_SIMD_W > 1
    for (; i + KG_SIMD_W <= n; i += KG_SIMD_W) {
        kg_vd v;
        memcpy(&v, x + i, sizeof v);
        v = kg_vtanh(v);
        memcpy(y + i, &v, sizeof v);
    }
#endif
    for (; i < n; ++i)
        y[i] = kg_tanh(x[i]);
}
"""
#: The scalar kg_tanh, the KG_TANH4_* stages (the generated C's batched tanh) and kg_vtanh
#: (the SIMD header's): the same formula, each held to the same bounds.
VARIANTS = ("tanh_array", "tanh_vector", "tanh_simd")


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    try:
        cc = toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(str(exc))
    folder = tmp_path_factory.mktemp("tanh")
    source = folder / "tanh.c"
    source.write_text(WRAPPER)
    library = toolchain.compile_shared([source], folder / "libtanh.so", cc=cc,
                                   include_dirs=[RUNTIME_FOLDER], extra_flags=["-lm"])
    lib = ctypes.CDLL(str(library))
    double_p = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    for name in VARIANTS:
        getattr(lib, name).argtypes = [double_p, ctypes.c_long, double_p]
        getattr(lib, name).restype = None
    return lib


@pytest.fixture(scope="module", params=VARIANTS)
def kg_tanh(library, request):
    function = getattr(library, request.param)

    def evaluate(x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        y = np.empty_like(x)
        function(x, x.size, y)
        return y

    return evaluate


def ulps(value: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """|value − reference| in units of the reference's last place (subnormal-safe)."""
    spacing = np.spacing(np.abs(reference))
    return np.abs(value - reference) / np.maximum(spacing, np.finfo(float).smallest_subnormal)


@pytest.mark.parametrize("scale", [0.5, 2.0, 25.0])
def test_error_against_libm_over_millions_of_points(kg_tanh, rng, scale):
    x = rng.uniform(-scale, scale, 1_000_000)
    assert ulps(kg_tanh(x), np.tanh(x)).max() <= ULPS_VS_LIBM


def test_error_against_libm_over_every_magnitude(kg_tanh, rng):
    x = np.copysign(10.0 ** rng.uniform(-320, 1.6, 1_000_000), rng.normal(size=1_000_000))
    assert ulps(kg_tanh(x), np.tanh(x)).max() <= ULPS_VS_LIBM


def test_error_against_high_precision(kg_tanh, rng):
    x = np.concatenate([rng.uniform(-20, 20, 1500), 10.0 ** rng.uniform(-12, 1.3, 1500),
                        (np.arange(1, 60) + 0.5) * np.log(2) / 2])   # reduction boundaries
    with mpmath.workprec(120):
        exact = [mpmath.tanh(mpmath.mpf(float(v))) for v in x]
        rounded = np.array([float(e) for e in exact])
        errors = [abs(mpmath.mpf(float(y)) - e) for y, e in zip(kg_tanh(x), exact, strict=True)]
    spacing = np.spacing(np.abs(rounded))
    assert max(float(e) / s for e, s in zip(errors, spacing, strict=True)) <= ULPS_VS_EXACT


def test_special_values(kg_tanh):
    tiny = np.finfo(float).smallest_subnormal
    x = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, tiny, -tiny, 1e-300, 2.0**-30])
    y = kg_tanh(x)
    assert y[0] == 0.0 and not np.signbit(y[0])
    assert y[1] == 0.0 and np.signbit(y[1])
    assert y[2] == 1.0 and y[3] == -1.0
    assert np.isnan(y[4])
    np.testing.assert_array_equal(y[5:8], x[5:8])          # tanh(x) = x for tiny x
    assert ulps(y[8:], np.tanh(x[8:])).max() <= 1.0


def test_saturates_exactly_and_is_odd_and_monotone(kg_tanh, rng):
    big = np.array([19.07, 20.0, 20.5, 1e3, 1e300, np.finfo(float).max])
    np.testing.assert_array_equal(kg_tanh(big), 1.0)
    np.testing.assert_array_equal(kg_tanh(-big), -1.0)
    x = rng.uniform(-25, 25, 200_000)
    np.testing.assert_array_equal(kg_tanh(-x), -kg_tanh(x))
    grid = np.linspace(0.0, 21.0, 400_001)
    assert np.all(np.diff(kg_tanh(grid)) >= 0.0)
    assert np.all(np.abs(kg_tanh(x)) <= 1.0)


def test_is_shipped_with_every_package_and_holds_no_state():
    (entry,) = (f for f in RUNTIME if f.name == "kg_tanh.h")
    assert entry.backends == ("c",) and entry.when is None   # every package's C
    text = (RUNTIME_FOLDER / "kg_tanh.h").read_text()
    statics = [line for line in text.splitlines() if "static" in line
               and not line.startswith((" ", "/*"))]
    assert statics == ["static inline double kg_tanh(double x)"]
    assert "static double" not in text and "static const" not in text   # no state


def test_vector_forms_equal_the_scalar(library, rng):
    """The KG_TANH4_* stages and kg_vtanh give kg_tanh's values (up to multiply-add contraction:
    within 1 ulp, and equal almost everywhere)."""
    x = np.concatenate([rng.uniform(-25, 25, 100_000), 10.0 ** rng.uniform(-320, 1.6, 10_000)])
    outputs = {}
    for name in VARIANTS:
        y = np.empty_like(x)
        getattr(library, name)(x, x.size, y)
        outputs[name] = y
    for name in VARIANTS[1:]:
        assert ulps(outputs[name], outputs["tanh_array"]).max() <= 1.0
        assert np.mean(outputs[name] == outputs["tanh_array"]) > 0.99


# -- the generated C's use: codegen.emit.backends.c.tanh_batch ---------------------------------

def _tanh_program():
    """A program with six input-only tanh (two 4-lane groups), one used by an assignment
    after 40 others, five by the outputs, as a friction term is."""
    qd = sp.symbols("qd1:6", real=True)
    chain = []
    previous = qd[0]
    for k in range(40):
        symbol = sp.Symbol(f"_r{k}", real=True)
        chain.append((symbol, previous * qd[k % 5] + sp.Rational(k + 1, 7)))
        previous = symbol
    used = sp.Symbol("_u", real=True)
    chain.append((used, previous + 2 * sp.tanh(qd[1] / sp.Float(0.3))))
    outputs = tuple(sp.Float(0.5 + k) * sp.tanh(qd[k] * sp.Float(3.0 + k)) + used
                    for k in range(5))
    return Program("f", "", ((Argument("qd", (5,)), qd),), tuple(chain),
                   (Argument("out", (5,)), outputs))


def test_batched_tanh_is_spread_in_order_before_its_first_use():
    program, stages = batch_tanh(_tanh_program(), C_PRINTER.doprint)
    assert len(stages) == len(STAGES) and all(len(s) == 2 for s in stages[:-1])
    assert stages[0][1].endswith(", 0.0, 0.0);")                      # 6 = 4 + 2 padded
    assert sum("KG_TANH4_LANE" in line for line in stages[-1]) == 6
    body = statements(program.assignments, C_PRINTER.doprint)
    lines = interleave(stages, body)
    assert [line for line in lines if line in body] == list(body)     # own order kept
    positions = [lines.index(stage[0]) for stage in stages]
    first = next(i for i, line in enumerate(lines) if "_kg_tanh" in line
                 and "KG_TANH4_LANE" not in line)
    assert positions == sorted(positions) and positions[-1] < first
    start, end = SPREAD                  # in the body's own lines: stage s at F (a + (b − a) s/4)
    own = next(i for i, line in enumerate(body) if "_kg_tanh" in line)
    assert positions[0] == int(start * own) and positions[-1] == int(end * own) + 4 * 2


@pytest.mark.parametrize("flags", [[], ["-DKG_TANH_SCALAR"]])
def test_batched_tanh_compiles_to_the_values_of_tanh(tmp_path, rng, flags):
    """The interleaved stages, compiled as the generated C is (vector and scalar
    fallback), give np.tanh's values (within kg_tanh's error)."""
    try:
        cc = toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(str(exc))
    original = _tanh_program()
    program, stages = batch_tanh(original, C_PRINTER.doprint)
    body = interleave(stages, statements(program.assignments, C_PRINTER.doprint))
    qd = original.inputs[0][1]
    source = "\n    ".join(
        ['#include "kg_tanh.h"', "void f(const double *qd_in, double *out)", "{",
         *(f"const double {s.name} = qd_in[{k}];" for k, s in enumerate(qd)), *body,
         *(f"out[{k}] = {C_PRINTER.doprint(e)};" for k, e in enumerate(program.output[1]))])
    (tmp_path / "f.c").write_text(source + "\n}\n")
    library = toolchain.compile_shared([tmp_path / "f.c"], tmp_path / "libf.so", cc=cc,
                                   include_dirs=[RUNTIME_FOLDER],
                                   extra_flags=["-pedantic", "-Werror", *flags, "-lm"])
    f = ctypes.CDLL(str(library)).f
    double_p = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    f.argtypes, f.restype = [double_p, double_p], None
    for x in rng.uniform(-0.4, 0.4, (20, 5)):
        out = np.empty(5)
        f(np.ascontiguousarray(x), out)
        previous = x[0]
        for k in range(40):
            previous = previous * x[k % 5] + (k + 1) / 7
        used = previous + 2 * np.tanh(x[1] / 0.3)
        reference = (0.5 + np.arange(5)) * np.tanh(x * (3.0 + np.arange(5))) + used
        np.testing.assert_allclose(out, reference, rtol=1e-13, atol=1e-13)
