"""M = L D Lᵀ (chains) or M = Lᵀ D L (trees) and x = M⁻¹ b as straight-line SymPy.

``forward_dynamics`` solves q̈ = M⁻¹ (τ − h) with it, and ``forward_dynamics_derivatives``
shares its factors with the :class:`~codegen.emit.program.Solve` epilogue of
−M⁻¹ [∂τ/∂q | ∂τ/∂q̇ | −I] (``kg_solve.h`` sweeps the same L and D⁻¹ in C).

    D_j = M_jj − Σ_{k<j} L_jk² D_k;  L_ij = (M_ij − Σ_{k<j} L_ik L_jk D_k) / D_j;
    L y = b;  Lᵀ x = D⁻¹ y.

L is unit lower triangular. Exact zeros of M are kept, so its sparsity carries through.
Every intermediate is a definition of the caller's :class:`~codegen.model.Definitions`.

On a kinematic tree with parent array λ, the factorisation runs from the leaves instead
(Featherstone's LTDL, RBDA §6.5): M = Lᵀ D L with L_ij ≠ 0 only for j an ancestor of i,
so the branches' structural zeros of M stay zeros of L (no fill-in; a top-down LDLᵀ
would fill the entries between branches):

    for k = n−1 … 0:  D_k = H_kk;  for i ∈ ancestors(k):  L_ki = H_ki / D_k,
                      H_ij −= L_ki H_kj for j ∈ {i} ∪ ancestors(i);
    Lᵀ y = b (leaves first);  L x = D⁻¹ y (base first).

A sweep costs Σᵢ depth(i) multiply-adds, not n(n − 1)/2.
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
        d_j = defs.let(mass[j, j] - sp.Add(*(lower[j][k] ** 2 * d[k] for k in range(j))))
        d.append(d_j)
        inv_d.append(defs.let(1 / d_j))
        for i in range(j + 1, n):
            lower[i][j] = defs.let((mass[i, j] - sp.Add(
                *(lower[i][k] * lower[j][k] * d[k] for k in range(j)))) * inv_d[j])
    return Factors(tuple(map(tuple, lower)), tuple(inv_d))


def ldlt_solve(factors: Factors, rhs: Sequence[sp.Expr], defs: Definitions) -> list[sp.Expr]:
    """x = (L D Lᵀ)⁻¹ b by the two triangular sweeps."""
    lower, inv_d = factors.lower, factors.inv_d
    n = len(inv_d)
    y: list[sp.Expr] = []
    for i in range(n):
        y.append(defs.let(rhs[i] - sp.Add(*(lower[i][k] * y[k] for k in range(i)))))
    x: list[sp.Expr] = [sp.S.Zero] * n
    for i in reversed(range(n)):
        x[i] = defs.let(y[i] * inv_d[i] - sum(
            (lower[k][i] * x[k] for k in range(i + 1, n)), sp.S.Zero))
    return x


def ancestors(parents: Sequence[int], i: int) -> list[int]:
    """Joint i's ancestors on the tree of parent array ``parents``, nearest first."""
    out, j = [], parents[i]
    while j >= 0:
        out.append(j)
        j = parents[j]
    return out


@dataclass(frozen=True)
class TreeFactors:
    """M = Lᵀ D L on a tree: ``lower[k][i]`` for i an ancestor of k (else 0), D⁻¹, λ."""

    lower: tuple[tuple[sp.Expr, ...], ...]
    inv_d: tuple[sp.Expr, ...]
    parents: tuple[int, ...]

    @property
    def below_diagonal(self) -> tuple[sp.Expr, ...]:
        """L's entries below the diagonal, row by row (:class:`Factors`' packed order)."""
        return tuple(self.lower[i][k] for i in range(len(self.inv_d)) for k in range(i))

    def ancestors(self, i: int) -> list[int]:
        return ancestors(self.parents, i)


def ltdl_factors(mass: sp.Matrix, parents: Sequence[int], defs: Definitions) -> TreeFactors:
    """The LTDL factors of the symmetric positive definite ``mass`` of a tree with parent
    array ``parents`` (λ(i) < i, −1 the base), from the leaves."""
    n = mass.shape[0]
    h = [[mass[i, j] for j in range(n)] for i in range(n)]
    factors = TreeFactors((), (), tuple(parents))
    inv_d: list[sp.Expr] = [sp.S.Zero] * n
    lower = [[sp.S.Zero] * n for _ in range(n)]
    for k in reversed(range(n)):
        d_k = defs.let(h[k][k])
        inv_d[k] = defs.let(1 / d_k)
        for i in factors.ancestors(k):
            a = defs.let(h[k][i] * inv_d[k])
            for j in [i, *factors.ancestors(i)]:
                h[i][j] = defs.let(h[i][j] - a * h[k][j])
            lower[k][i] = a
    return TreeFactors(tuple(map(tuple, lower)), tuple(inv_d), tuple(parents))


def ltdl_solve(factors: TreeFactors, rhs: Sequence[sp.Expr], defs: Definitions
               ) -> list[sp.Expr]:
    """x = (Lᵀ D L)⁻¹ b by the two sweeps along the tree's paths."""
    lower, inv_d = factors.lower, factors.inv_d
    n = len(inv_d)
    y = list(rhs)
    for i in reversed(range(n)):   # Lᵀ y = b: leaves first, into the ancestors
        y[i] = defs.let(y[i])
        for j in factors.ancestors(i):
            y[j] = y[j] - lower[i][j] * y[i]
    x: list[sp.Expr] = [sp.S.Zero] * n
    for i in range(n):             # L x = D⁻¹ y: from the base
        x[i] = defs.let(y[i] * inv_d[i] - sum(
            (lower[i][j] * x[j] for j in factors.ancestors(i)), sp.S.Zero))
    return x


def factorize(mass: sp.Matrix, parents: Sequence[int], defs: Definitions
              ) -> Factors | TreeFactors:
    """LDLᵀ for a serial chain (λ(i) = i − 1), LTDL for a branching tree."""
    if tuple(parents) == tuple(range(-1, len(parents) - 1)):
        return ldlt_factors(mass, defs)
    return ltdl_factors(mass, parents, defs)


def solve(factors: Factors | TreeFactors, rhs: Sequence[sp.Expr], defs: Definitions
          ) -> list[sp.Expr]:
    """x = M⁻¹ b with the factors of :func:`factorize`."""
    if isinstance(factors, TreeFactors):
        return ltdl_solve(factors, rhs, defs)
    return ldlt_solve(factors, rhs, defs)


def forward_sweep(factors: Factors | TreeFactors, rhs: Sequence[sp.Expr], defs: Definitions
                  ) -> list[sp.Expr]:
    """The first sweep of :func:`solve` alone: y = L⁻¹ b (chain, M = L D Lᵀ) or
    y = L⁻ᵀ b (tree, M = Lᵀ D L, leaves first), so that M⁻¹ b = :func:`back_sweep` (y) and
    b₁ᵀ M⁻¹ b₂ = Σᵢ y₁ᵢ y₂ᵢ / Dᵢ. A sparse b stays sparse off its support's ancestors
    (on a tree: a foot's row of a contact Jacobian touches its leg and the base only)."""
    lower = factors.lower
    n = len(factors.inv_d)
    if isinstance(factors, TreeFactors):
        y = list(rhs)
        for i in reversed(range(n)):
            y[i] = defs.let(y[i])
            for j in factors.ancestors(i):
                y[j] = y[j] - lower[i][j] * y[i]
        return y
    out: list[sp.Expr] = []
    for i in range(n):
        out.append(defs.let(rhs[i] - sp.Add(*(lower[i][k] * out[k] for k in range(i)))))
    return out


def back_sweep(factors: Factors | TreeFactors, y: Sequence[sp.Expr], defs: Definitions
               ) -> list[sp.Expr]:
    """x = M⁻¹ b from y = :func:`forward_sweep` (b): Lᵀ x = D⁻¹ y (chain) or L x = D⁻¹ y
    (tree, from the base)."""
    lower, inv_d = factors.lower, factors.inv_d
    n = len(inv_d)
    x: list[sp.Expr] = [sp.S.Zero] * n
    if isinstance(factors, TreeFactors):
        for i in range(n):
            x[i] = defs.let(y[i] * inv_d[i] - sum(
                (lower[i][j] * x[j] for j in factors.ancestors(i)), sp.S.Zero))
        return x
    for i in reversed(range(n)):
        x[i] = defs.let(y[i] * inv_d[i] - sum(
            (lower[k][i] * x[k] for k in range(i + 1, n)), sp.S.Zero))
    return x


def sweep_steps(lower: Sequence[sp.Expr], inv_d: Sequence[sp.Expr],
                parents: Sequence[int] | None = None) -> list[tuple[int, int | None, sp.Expr]]:
    """x = M⁻¹ b as row operations on b's rows, in order: (i, k, f) is rowᵢ −= f · rowₖ,
    (i, None, f) is rowᵢ *= f (f = D⁻¹ᵢ). ``lower``: L's entries below the diagonal, row
    by row (``below_diagonal``); without ``parents`` M = L D Lᵀ (a chain), with them
    M = Lᵀ D L on the tree (:class:`TreeFactors`): Lᵀ y = b from the leaves, left-looking
    (yⱼ less each descendant's term, the descendants done first), then L x = D⁻¹ y from
    the base."""
    n = len(inv_d)
    packed = iter(lower)
    factor = {(i, k): next(packed) for i in range(n) for k in range(i)}
    if parents is None:
        out: list[tuple[int, int | None, sp.Expr]] = [
            (i, k, factor[i, k]) for i in range(n) for k in range(i)]
        for i in reversed(range(n)):
            out.append((i, None, inv_d[i]))
            out += [(i, k, factor[k, i]) for k in range(i + 1, n)]
        return out
    paths = [ancestors(parents, i) for i in range(n)]
    out = [(j, i, factor[i, j]) for j in reversed(range(n)) for i in range(j + 1, n)
           if j in paths[i]]
    for i in range(n):
        out.append((i, None, inv_d[i]))
        out += [(i, j, factor[i, j]) for j in paths[i]]
    return out
