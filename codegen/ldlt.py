"""M = L D Lᵀ and x = M⁻¹ b as straight-line SymPy: the one LDLᵀ of the generated code.

``forward_dynamics`` solves q̈ = M⁻¹ (τ − h) with it, and ``forward_dynamics_derivatives``
shares its factors with the :class:`~codegen.emit.program.Solve` epilogue of
−M⁻¹ [∂τ/∂q | ∂τ/∂q̇ | −I] (``kg_solve.h`` sweeps the same L and D⁻¹ in C).

    D_j = M_jj − Σ_{k<j} L_jk² D_k;  L_ij = (M_ij − Σ_{k<j} L_ik L_jk D_k) / D_j;
    L y = b;  Lᵀ x = D⁻¹ y.

L is unit lower triangular. Exact zeros of M are kept, so its sparsity carries through.
Every intermediate is a definition of the caller's :class:`~codegen.model.Definitions`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.model import Definitions


@dataclass(frozen=True)
class Factors:
    """M = L D Lᵀ: ``lower[i][k]`` (k < i; zero on and above the diagonal) and D⁻¹."""

    lower: tuple[tuple[sp.Expr, ...], ...]
    inv_d: tuple[sp.Expr, ...]

    @property
    def below_diagonal(self) -> tuple[sp.Expr, ...]:
        """L's entries below the diagonal, row by row (``kg_solve.h``'s packed order)."""
        return tuple(self.lower[i][k] for i in range(len(self.inv_d)) for k in range(i))


def ldlt_factors(mass: sp.Matrix, defs: Definitions) -> Factors:
    """The factors of the symmetric positive definite ``mass``, column by column."""
    n = mass.shape[0]
    lower = [[sp.S.Zero] * n for _ in range(n)]
    d: list[sp.Expr] = []
    inv_d: list[sp.Expr] = []
    for j in range(n):
        d_j = defs.let(mass[j, j] - sum((lower[j][k] ** 2 * d[k] for k in range(j)), sp.S.Zero))
        d.append(d_j)
        inv_d.append(defs.let(1 / d_j))
        for i in range(j + 1, n):
            lower[i][j] = defs.let((mass[i, j] - sum(
                (lower[i][k] * lower[j][k] * d[k] for k in range(j)), sp.S.Zero)) * inv_d[j])
    return Factors(tuple(map(tuple, lower)), tuple(inv_d))


def ldlt_solve(factors: Factors, rhs: Sequence[sp.Expr], defs: Definitions) -> list[sp.Expr]:
    """x = (L D Lᵀ)⁻¹ b by the two triangular sweeps."""
    lower, inv_d = factors.lower, factors.inv_d
    n = len(inv_d)
    y: list[sp.Expr] = []
    for i in range(n):
        y.append(defs.let(rhs[i] - sum((lower[i][k] * y[k] for k in range(i)), sp.S.Zero)))
    x: list[sp.Expr] = [sp.S.Zero] * n
    for i in reversed(range(n)):
        x[i] = defs.let(y[i] * inv_d[i] - sum(
            (lower[k][i] * x[k] for k in range(i + 1, n)), sp.S.Zero))
    return x
