"""Floating-point arithmetic whose bits do not depend on the machine.

Every number that reaches generated code is computed here, not by numpy's products
and norms nor by the C library's trigonometry: numpy's ``@`` and ``linalg`` go through
BLAS and SIMD loops whose summation order and fused multiply-adds depend on the CPU
(OpenBLAS picks a kernel per CPU, numpy per instruction set), and ``math.sin`` is the
C library's, which may round differently on another implementation. Here:

- products of small matrices and dot products are correctly rounded sums
  (:func:`math.fsum`) of IEEE-rounded products;
- square roots are :func:`math.sqrt` (correctly rounded by IEEE 754);
- sin, cos and atan2 are mpmath's (pure Python integer arithmetic) at 113 bits,
  rounded to the nearest double.

So generated code is byte-identical on every CPU and BLAS (tests/test_generation.py
regenerates under different numpy and OpenBLAS dispatch settings).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import mpmath
import numpy as np

#: Working precision of the transcendental functions, in bits.
PRECISION = 113


def dot(a: Iterable[float], b: Iterable[float]) -> float:
    """Σ aₖ bₖ, correctly rounded from the rounded products."""
    return math.fsum(float(x) * float(y) for x, y in zip(a, b, strict=True))


def matmul(a, b) -> np.ndarray:
    """``a @ b`` for small matrices (2-D @ 2-D or 2-D @ 1-D), entry by :func:`dot`."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if b.ndim == 1:
        return np.array([dot(row, b) for row in a])
    return np.array([[dot(row, col) for col in b.T] for row in a])


def chain(*matrices) -> np.ndarray:
    """The product of ``matrices`` from the left: ((m₀ m₁) m₂) …"""
    out = np.asarray(matrices[0], dtype=float)
    for m in matrices[1:]:
        out = matmul(out, m)
    return out


def norm(x: Iterable[float]) -> float:
    """The Euclidean norm ‖x‖."""
    values = [float(v) for v in np.asarray(x, dtype=float).ravel()]
    return math.sqrt(math.fsum(v * v for v in values))


def cross(a: Sequence[float], b: Sequence[float]) -> np.ndarray:
    """a × b of 3-vectors."""
    a0, a1, a2 = (float(v) for v in a)
    b0, b1, b2 = (float(v) for v in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _rounded(f, *args: float) -> float:
    with mpmath.workprec(PRECISION):
        return float(f(*(mpmath.mpf(float(x)) for x in args)))


def cos(x: float) -> float:
    return _rounded(mpmath.cos, x)


def sin(x: float) -> float:
    return _rounded(mpmath.sin, x)


def tanh(x: float) -> float:
    return _rounded(mpmath.tanh, x)


def atan2(y: float, x: float) -> float:
    return _rounded(mpmath.atan2, y, x)


def hypot(x: float, y: float) -> float:
    return math.sqrt(math.fsum((float(x) * float(x), float(y) * float(y))))


def least_squares(a, b) -> np.ndarray:
    """X minimising ‖a X − b‖ (a of full column rank), by Householder QR.

    Elementwise numpy operations (each an IEEE-rounded product or difference) and sums
    by :func:`math.fsum` only, so X has the same bits on every machine (LAPACK's would
    not: its reductions and fused multiply-adds depend on the CPU).
    """
    a = np.array(a, dtype=float)
    b = np.array(b, dtype=float)
    n = a.shape[1]
    for k in range(n):
        x = a[k:, k]
        alpha = -math.copysign(norm(x), x[0] if x[0] != 0 else 1.0)
        v = x.copy()
        v[0] -= alpha
        vv = math.fsum(v * v)
        if vv == 0.0:
            raise ValueError("least_squares: the matrix has dependent columns")
        for m in (a[k:, k:], b[k:, :]):
            scales = np.array([2.0 * math.fsum(v * m[:, j]) / vv for j in range(m.shape[1])])
            m -= np.outer(v, scales)
    out = np.zeros((n, b.shape[1]))
    for i in reversed(range(n)):
        out[i] = [(b[i, j] - math.fsum(a[i, i + 1:] * out[i + 1:, j])) / a[i, i]
                  for j in range(b.shape[1])]
    return out

