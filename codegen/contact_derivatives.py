"""Derivatives of the contact-constrained dynamics and the impulse of a touchdown, as
straight-line SymPy on :class:`codegen.contacts.ContactSolver`.

Derivatives (Pinocchio's ``computeConstraintDynamicsDerivatives``, LOCAL contacts).
The solution (q̈, λ) of M q̈ + h = τ + Jᵀ λ, J q̈ + γ = 0 satisfies, for every x,

    τ_c(q, v, q̈, λ) = τ   with τ_c = ID(q, v, q̈) − J(q)ᵀ λ,
    α(q, v, q̈) = 0        with α = J(q) q̈ + γ(q, v),

α the contact's acceleration in its frame (point: classical, 6d: spatial). Differentiating
at fixed τ gives the same KKT system for every column, with the right-hand side

    [M Jᵀ; J 0] [∂q̈; −∂λ] = [−∂τ_c/∂x; −∂α/∂x]   (x = q along its tangent, or v),

and for τ, [e_j; 0]. The partials are taken with q̈ and λ held at the solution:
∂ID/∂x from :func:`codegen.floating_derivatives.inverse_dynamics_rows` (the recursion of
``inverse_dynamics_derivatives``), ∂(Jᵀ λ)/∂q and ∂α/∂(q, v) by forward mode
(:func:`codegen.derivatives.forward_tangents`, seeded on q's tangent as
:func:`~codegen.floating_derivatives.tangent_seeds`) through the contact kinematics
only. The τ columns are solves (:meth:`~codegen.contacts.ContactSolver.solve`, with
the factors of M and S = J M⁻¹ Jᵀ that q̈ computed): they give P = ∂q̈/∂τ and
Λ = S⁻¹ J M⁻¹ = −∂λ/∂τ. A column (b, c) of q or v is then either its own solve or the
product (P b + Λᵀ c, S⁻¹ c − Λ b), whichever has fewer operations: the product wins where
b and c are sparse (a joint's column touches its limb, the base and its own contact:
solo12's 24 joint columns, about 730 operations against 1300), the solve for the base's
dense columns.

Impulse (Pinocchio's ``impulseDynamics`` with ``r_coeff`` = 0): a touchdown at q with
the velocity v⁻ gives v⁺ with J v⁺ = 0 and M (v⁺ − v⁻) = Jᵀ Λ, i.e.
(v⁺ − v⁻, Λ) = solve(0, −J v⁻); Λ the contact impulse on the robot in each contact's
frame (``data.impulse_c``, 6d halves swapped). A restitution e scales the change:
v⁺(e) = v⁻ + (1 + e)(v⁺ − v⁻) and Λ(e) = (1 + e) Λ, as J v⁺(e) = −e J v⁻.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.contacts import ContactKinematics, ContactSolver
from codegen.derivatives import forward_tangents
from codegen.emit.program import RowSolve, Solve
from codegen.floating_derivatives import inverse_dynamics_rows, tangent_seeds
from codegen.ldlt import ldlt_solve
from codegen.model import (
    Definitions,
    DynamicsModel,
        prune,
    split_dependent,
)


@dataclass(frozen=True)
class ContactDerivatives:
    """∂q̈ and ∂λ of the contact dynamics, with their definitions.

    Attributes
    ----------
    definitions
        In dependency order, in the model's input symbols and τ (the model's, the
        contact kinematics', the solution's, then the derivatives').
    qdd, lam
        The solution (nv and m symbols or expressions).
    dqdd, dlam
        Three blocks each, ∂/∂q (tangent), ∂/∂v, ∂/∂τ: nv rows of nv (q̈) and m rows of nv
        (λ), row i the derivative of output i; with ``solve``, the right-hand sides
        (b; c) of those columns instead.
    solve
        The KKT solve of every column as an epilogue (:func:`kkt_row_solve`), the six
        blocks its targets and the outputs below them; None where the columns are solved
        in the straight line.
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    qdd: tuple[sp.Expr, ...]
    lam: tuple[sp.Expr, ...]
    dqdd: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    dlam: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    solve: RowSolve | None = None


def contact_dynamics_derivatives(model: DynamicsModel, tau: Sequence[sp.Symbol],
                                 kinematics: ContactKinematics, defs: Definitions,
                                 epilogue: bool = True) -> ContactDerivatives:
    """The derivatives of the module docstring. ``kinematics``: the contacts' J and γ
    defined in ``defs`` on top of the model's definitions (``defs.know``); the
    elimination and the columns are defined there too. ``epilogue``: the columns'
    solve as :func:`kkt_row_solve` (the default), else in the straight line."""
    robot = model.robot
    nv, m = robot.nv, kinematics.rows
    solver = ContactSolver(model.M, robot.velocity_parents, kinematics.jacobian, m, defs)
    qdd, lam = solver.solve([t - h for t, h in zip(tau, model.h, strict=True)],
                            [-g for g in kinematics.drift])
    lam = [defs.let(x) for x in lam]
    before, after = split_dependent(model.definitions, model.qdd)

    # ∂ID/∂(q, v) at q̈ (the model's q̈ symbols defined as the solution).
    rows, row_defs = inverse_dynamics_rows(model, prefix="cdr")

    # ∂(Jᵀ λ)/∂q and ∂α/∂(q, v), λ and q̈ held: forward mode through J and γ only.
    jac = kinematics.jacobian
    force = [sp.Add(*(lam[a] * jac[a * nv + i] for a in range(m))) for i in range(nv)]
    accel = [sp.Add(*(jac[a * nv + j] * model.qdd[j] for j in range(nv)))
             + kinematics.drift[a] for a in range(m)]
    seeds, directions = tangent_seeds(model)
    kin_defs = prune([*before, *kinematics.definitions], [*jac, *kinematics.drift])
    tangents = Definitions(prefix="cdt")
    tangents.know(kin_defs)   # sin′ and cos′ of a joint offset: the model's cos and sin
    d_force, d_accel = (lambda t: (t[:nv], t[nv:]))(
        forward_tangents(kin_defs, [*force, *accel], seeds, directions, tangents))

    zero_c = [sp.S.Zero] * m
    rhs_q, rhs_v = [], []
    for j in range(nv):
        for offset, rhs in ((0, rhs_q), (nv, rhs_v)):
            rhs.append(([-(rows[i][offset + j] - d_force[i][offset + j]) for i in range(nv)],
                        [-d_accel[a][offset + j] for a in range(m)]))
    rhs_tau = [([sp.S.One if i == j else sp.S.Zero for i in range(nv)], zero_c)
               for j in range(nv)]
    columns = Definitions(prefix="cdc")
    solve = None
    if epilogue:
        blocks_q, blocks_v, blocks_tau = rhs_q, rhs_v, rhs_tau
        solve = kkt_row_solve(solver)
    else:
        # ∂/∂τ first: solve(e_j, 0) = (P e_j, −Λ e_j), P = ∂q̈/∂τ and Λ = S⁻¹ J M⁻¹;
        # with S⁻¹, a column of (q, v) is also the product (P b + Λᵀ c, S⁻¹ c − Λ b),
        # cheaper than its solve where b and c are sparse (a joint's column).
        blocks_tau = [solver.solve(b, c, columns) for b, c in rhs_tau]
        inverse = _KktInverse(blocks_tau, solver, columns)
        blocks_q = [_cheaper_column(solver, inverse, b, c, columns) for b, c in rhs_q]
        blocks_v = [_cheaper_column(solver, inverse, b, c, columns) for b, c in rhs_v]

    def transpose(columns, part: int, size: int):
        return tuple(tuple(columns[j][part][i] for j in range(nv)) for i in range(size))

    dqdd = tuple(transpose(cols, 0, nv) for cols in (blocks_q, blocks_v, blocks_tau))
    dlam = tuple(transpose(cols, 1, m) for cols in (blocks_q, blocks_v, blocks_tau))
    return ContactDerivatives(
        (*before, *defs.definitions, *zip(model.qdd, qdd, strict=True), *after, *row_defs,
         *tangents.definitions, *columns.definitions), tuple(model.qdd), tuple(lam), dqdd,
        dlam, solve)


def kkt_row_solve(solver: ContactSolver) -> RowSolve:
    """The KKT system's solve for every column (b; c) at once, as a row program on the
    rows (a; λ) of [M Jᵀ; J 0] [a; −λ] = [b; c] (:meth:`ContactSolver.solve`'s steps):
    y = (M's first sweep) b; λ = S⁻¹ (c − D⁻¹Z ᵀ y); a = (M's second sweep)(y + Z λ).
    Its targets are the program's first three outputs (∂q̈), the ones below them the next
    three (∂λ); zero factors are left out."""
    nv, m = solver.nv, solver.rows
    tree = solver.factors
    mass = Solve((), tree.below_diagonal, tree.inv_d,
                 parents=getattr(tree, "parents", None)).steps()
    first = next(k for k, (_, src, _) in enumerate(mass) if src is None)
    schur = Solve((), solver.schur.below_diagonal, solver.schur.inv_d).steps()
    steps: list[tuple[int, int | None, sp.Expr]] = list(mass[:first])
    steps += [(nv + a, i, solver.scaled[a][i]) for a in range(m) for i in range(nv)]
    steps += [(nv + i, None if k is None else nv + k, f) for i, k, f in schur]
    for i, k, f in mass[first:]:
        if k is None:   # y + Z λ before the row's scaling
            steps += [(i, nv + a, -solver.z[a][i]) for a in range(m)]
        steps.append((i, k, f))
    index: dict[sp.Expr, int] = {}
    program = tuple((i, k, index.setdefault(f, len(index))) for i, k, f in steps if f != 0)
    return RowSolve(targets=(0, 1, 2), below=(3, 4, 5), rows=nv + m, split=nv,
                    factors=tuple(index), program=program)


class _KktInverse:
    """The blocks of [M Jᵀ; J 0]⁻¹ that :meth:`product` needs: P = ∂q̈/∂τ (nv × nv),
    Λ = S⁻¹ J M⁻¹ (m × nv), both read off the τ columns, and S⁻¹ (m × m, its solves)."""

    def __init__(self, blocks_tau, solver: ContactSolver, defs: Definitions):
        nv, m = solver.nv, solver.rows
        self.p = [[blocks_tau[j][0][i] for j in range(nv)] for i in range(nv)]
        self.lam = [[-blocks_tau[j][1][a] for j in range(nv)] for a in range(m)]
        self._solver, self._defs, self._s_inv = solver, defs, None

    @property
    def s_inv(self) -> list[list[sp.Expr]]:
        """S⁻¹, solved on first use (m unit right-hand sides)."""
        if self._s_inv is None:
            m = self._solver.rows
            cols = [ldlt_solve(self._solver.schur, [sp.S.One if a == k else sp.S.Zero
                                                    for a in range(m)], self._defs)
                    for k in range(m)]
            self._s_inv = [[cols[k][a] for k in range(m)] for a in range(m)]
        return self._s_inv

    def product(self, b: Sequence[sp.Expr], c: Sequence[sp.Expr], defs: Definitions
                ) -> tuple[list[sp.Expr], list[sp.Expr]]:
        """(P b + Λᵀ c, S⁻¹ c − Λ b), the zeros of b and c skipped."""
        nv, m = len(b), len(c)
        nb = [k for k in range(nv) if b[k] != 0]
        nc = [a for a in range(m) if c[a] != 0]
        s_inv = self.s_inv if nc else None
        a = [defs.let(sp.Add(*(self.p[i][k] * b[k] for k in nb))
                      + sp.Add(*(self.lam[r][i] * c[r] for r in nc))) for i in range(nv)]
        lam = [defs.let(sp.Add(*(s_inv[r][k] * c[k] for k in nc))
                        - sp.Add(*(self.lam[r][k] * b[k] for k in nb)))
               for r in range(m)]
        return a, lam


def _cheaper_column(solver: ContactSolver, inverse: _KktInverse, b, c, defs: Definitions
                    ) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """One column of the KKT system: by :meth:`_KktInverse.product` where b and c together
    have fewer than (nv + m) / 2 non-zeros, else by its solve. The product costs about
    2 (nv + m) operations a non-zero, the solve about the same whatever the sparsity once
    S enters; on solo12 the rule picks what building and counting both picked (a joint's
    column: the product, about 730 operations against 1300; the base's: the solve)."""
    if all(x == 0 for x in b) and all(x == 0 for x in c):
        return [sp.S.Zero] * len(b), [sp.S.Zero] * len(c)
    b, c = [defs.let(x) for x in b], [defs.let(x) for x in c]   # a sum is one symbol
    nonzero = sum(x != 0 for x in b) + sum(x != 0 for x in c)
    if 2 * nonzero < len(b) + len(c):
        return inverse.product(b, c, defs)
    return solver.solve(b, c, defs)
