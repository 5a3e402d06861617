"""The branch-free ``kg_sincos`` of the generated C against libm (through numpy).

The plain header ``templates/runtime/kg_sincos.h`` (copied into every package), compiled on
its own as the generated code is (``sim.toolchain.OPT_FLAGS``) and called through ctypes
on arrays: the absolute error bound its comment states, over the reduction's range,
near every multiple of π/2 up to a few thousand, and the hand-over to libm beyond.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from codegen.templating import RUNTIME_FOLDER
from sim import toolchain

BOUND = 2.3e-16          # the documented absolute error, about 1 ulp of 1
LIMIT = 2**19 * np.pi / 2
WRAPPER = """
#include "kg_sincos.h"

void sincos_array(const double *x, long n, double *s, double *c)
{
    long i;
    for (i = 0; i < n; ++i)
        kg_sincos(x[i], &s[i], &c[i]);
}

void sincos_n_array(const double *x, long n, double *s, double *c)
{
    long i;
    for (i = 0; i < n; i += 7)       /* the generated code's batch sizes: a few angles */
        kg_sincos_n(n - i < 7 ? (int)(n - i) : 7, x + i, s + i, c + i);
}

void sin_cos_array(const double *x, long n, double *s, double *c)
{
    long i;
    for (i = 0; i < n; ++i) {
        s[i] = kg_sin(x[i]);
        c[i] = kg_cos(x[i]);
    }
}
"""


@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    try:
        cc = toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(str(exc))
    folder = tmp_path_factory.mktemp("sincos")
    source = folder / "sincos.c"
    source.write_text(WRAPPER)
    library = toolchain.compile_shared([source], folder / "libsincos.so", cc=cc,
                                   include_dirs=[RUNTIME_FOLDER], extra_flags=["-lm"])
    lib = ctypes.CDLL(str(library))
    double_p = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
    for name in ("sincos_array", "sin_cos_array", "sincos_n_array"):
        getattr(lib, name).argtypes = [double_p, ctypes.c_long, double_p, double_p]
        getattr(lib, name).restype = None

    def evaluate(x, name="sincos_array"):
        x = np.ascontiguousarray(x, dtype=np.float64)
        s, c = np.empty_like(x), np.empty_like(x)
        getattr(lib, name)(x, x.size, s, c)
        return s, c

    return evaluate


@pytest.mark.parametrize("scale", [1.0, np.pi, 100.0, 1e4, LIMIT])
def test_error_bound_over_the_reduction_range(kernel, rng, scale):
    x = rng.uniform(-scale, scale, 400_000)
    s, c = kernel(x)
    assert np.max(np.abs(s - np.sin(x))) <= BOUND
    assert np.max(np.abs(c - np.cos(x))) <= BOUND


def test_near_multiples_of_half_pi(kernel):
    k = np.arange(-4000, 4001)
    centres = k * (np.pi / 2)
    x = np.concatenate([np.nextafter(centres, np.inf), centres,
                        np.nextafter(centres, -np.inf), centres + 1e-9, centres - 1e-9])
    s, c = kernel(x)
    assert np.max(np.abs(s - np.sin(x))) <= BOUND
    assert np.max(np.abs(c - np.cos(x))) <= BOUND
    # the quadrant is right: signs agree wherever libm's value is not tiny
    big = np.abs(np.sin(x)) > 1e-6
    assert np.array_equal(np.sign(s[big]), np.sign(np.sin(x[big])))


def test_beyond_the_range_is_libm_and_special_values_propagate(kernel):
    x = np.array([LIMIT * 1.01, -1e7, 1e22, np.inf, -np.inf, np.nan, 0.0, -0.0])
    s, c = kernel(x)
    finite = np.isfinite(x)
    np.testing.assert_array_equal(s[:3], np.sin(x[:3]))
    np.testing.assert_array_equal(c[:3], np.cos(x[:3]))
    assert np.all(np.isnan(s[~finite])) and np.all(np.isnan(c[~finite]))
    np.testing.assert_array_equal(s[-2:], 0.0)
    np.testing.assert_array_equal(c[-2:], 1.0)


def test_single_kernels_equal_the_pair(kernel, rng):
    x = rng.uniform(-10, 10, 10_000)
    pair = kernel(x)
    single = kernel(x, "sin_cos_array")
    np.testing.assert_array_equal(pair[0], single[0])
    np.testing.assert_array_equal(pair[1], single[1])


def test_batched_kernel_is_bitwise_the_scalar_one(kernel, rng):
    """kg_sincos_n (one call for a function's angles, on SIMD lanes) equals kg_sincos
    bit for bit, out-of-range and special arguments included."""
    x = np.concatenate([rng.uniform(-10, 10, 10_000), rng.uniform(-LIMIT, LIMIT, 1000),
                        np.arange(-40, 41) * (np.pi / 2),
                        [LIMIT * 1.01, -1e7, 1e22, np.inf, -np.inf, np.nan, 0.0, -0.0]])
    rng.shuffle(x)
    scalar, batched = kernel(x), kernel(x, "sincos_n_array")
    np.testing.assert_array_equal(batched[0], scalar[0])
    np.testing.assert_array_equal(batched[1], scalar[1])
