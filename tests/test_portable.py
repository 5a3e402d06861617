"""codegen.portable: the machine-independent arithmetic against numpy and mpmath."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codegen import portable

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@given(st.lists(st.tuples(finite, finite), min_size=1, max_size=8))
@settings(max_examples=60, deadline=None)
def test_dot_is_the_correctly_rounded_sum_of_the_rounded_products(pairs):
    a, b = zip(*pairs, strict=True)
    exact = sum(mpmath.mpf(x) * mpmath.mpf(y) for x, y in zip(a, b, strict=True))
    products = [x * y for x, y in pairs]
    assert portable.dot(a, b) == math.fsum(products)
    assert abs(portable.dot(a, b) - float(exact)) <= 1e-12 * (1 + sum(map(abs, products)))


def test_products_norms_and_cross_agree_with_numpy():
    rng = np.random.default_rng(3)
    a, b, x = rng.normal(size=(3, 3)), rng.normal(size=(3, 4)), rng.normal(size=3)
    np.testing.assert_allclose(portable.matmul(a, b), a @ b, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(portable.matmul(a, x), a @ x, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(portable.chain(a, a.T, b), a @ a.T @ b, rtol=1e-13)
    np.testing.assert_allclose(portable.cross(x, a[0]), np.cross(x, a[0]), rtol=1e-14)
    assert portable.norm(x) == pytest.approx(np.linalg.norm(x), rel=1e-15)
    assert portable.hypot(3.0, 4.0) == 5.0


@pytest.mark.parametrize("f", ["sin", "cos", "tanh"])
def test_transcendentals_are_correctly_rounded_at_these_points(f):
    for x in (0.1, 1.0, 2.5, -3.0, 1e-8, 0.7853981633974483):
        with mpmath.workprec(200):
            exact = getattr(mpmath, f)(mpmath.mpf(x))
        assert getattr(portable, f)(x) == float(exact)
    assert portable.atan2(1.0, -1.0) == pytest.approx(3 * math.pi / 4, rel=1e-16)


def test_least_squares_agrees_with_lapack_and_solves_consistent_systems():
    rng = np.random.default_rng(5)
    a = rng.normal(size=(40, 12))
    x = rng.normal(size=(12, 5))
    noisy = a @ x + 1e-3 * rng.normal(size=(40, 5))
    np.testing.assert_allclose(portable.least_squares(a, a @ x), x, atol=1e-13)
    np.testing.assert_allclose(portable.least_squares(a, noisy),
                               np.linalg.lstsq(a, noisy, rcond=None)[0], atol=1e-12)
    with pytest.raises(ValueError, match="dependent columns"):
        portable.least_squares(np.zeros((4, 2)), np.ones((4, 1)))
