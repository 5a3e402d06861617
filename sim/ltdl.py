"""Featherstone's branch-sparse LTDL of a tree's mass matrix, with numpy: the reference
of a generated q̈ that exploits the tree (RBDA §6.5, Tables 6.3 and 6.4).

M = Lᵀ D L with L unit lower triangular and L_ij ≠ 0 only for j an ancestor of i
(j ∈ κ(i), j < i): in depth-first order (λ(i) < i) the factorisation has no fill-in, so
it touches only the pairs on one branch, and a serial chain gets M's dense LTDL.
"""

from __future__ import annotations

import numpy as np


def _ancestors(parents, i: int):
    """λ(i), λ(λ(i)), … down to the base (excluded)."""
    j = int(parents[i])
    while j >= 0:
        yield j
        j = int(parents[j])


def ltdl(mass: np.ndarray, parents) -> tuple[np.ndarray, np.ndarray]:
    """(L, D) with ``mass`` = Lᵀ diag(D) L, for the parent array ``parents`` (λ(i) < i,
    −1: the base). Only entries between a joint and its ancestors are read or written."""
    h = np.array(mass, dtype=float)
    n = len(h)
    for k in reversed(range(n)):
        for i in _ancestors(parents, k):
            a = h[k, i] / h[k, k]
            for j in (i, *_ancestors(parents, i)):
                h[i, j] -= a * h[k, j]
            h[k, i] = a
    lower = np.eye(n)
    for i in range(n):
        for j in _ancestors(parents, i):
            lower[i, j] = h[i, j]
    return lower, np.diag(h).copy()


def ltdl_solve(lower: np.ndarray, d: np.ndarray, parents, b: np.ndarray) -> np.ndarray:
    """x = M⁻¹ b from :func:`ltdl`'s factors: Lᵀ y = b, z = D⁻¹ y, L x = z, each sweep
    along the joints' ancestors only."""
    x = np.array(b, dtype=float)
    n = len(x)
    for i in reversed(range(n)):
        for j in _ancestors(parents, i):
            x[j] -= lower[i, j] * x[i]
    x /= d
    for i in range(n):
        for j in _ancestors(parents, i):
            x[i] -= lower[i, j] * x[j]
    return x
