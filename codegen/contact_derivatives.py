"""Derivatives of the contact-constrained dynamics and the impulse of a touchdown, as
SymPy on :class:`codegen.contacts.ContactSolver` (a straight line and a row program).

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
only. Every column's solve is one epilogue after the straight line (:func:`kkt_steps`):
the straight line writes the right-hand sides (b; c) of the 54 columns (solo12: q's
tangent, v, τ), the factors of M and S = J M⁻¹ Jᵀ that q̈ computed, and a row program on
the rows (q̈; λ) of all columns at once does M's first sweep, the contacts' rows, S⁻¹ and
M's second sweep (:meth:`~codegen.contacts.ContactSolver.solve`'s steps, in C 7 vectors
of 8 lanes a row; until 2026-12-25 the columns were solved one by one in the straight
line, 2.3× the time).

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
from codegen.floating_derivatives import inverse_dynamics_rows, tangent_seeds
from codegen.ldlt import TreeFactors, sweep_steps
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
        The right-hand sides (b; c) of the columns, three blocks each, ∂/∂q (tangent),
        ∂/∂v, ∂/∂τ: nv rows of nv (b) and m rows of nv (c); ``steps`` make them ∂q̈ and
        ∂λ, row i the derivative of output i.
    steps
        The KKT solve of every column as row operations on the rows (b; c)
        (:func:`kkt_steps`): an epilogue after the straight line.
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    qdd: tuple[sp.Expr, ...]
    lam: tuple[sp.Expr, ...]
    dqdd: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    dlam: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    steps: tuple[tuple[int, int | None, sp.Expr], ...]


def contact_dynamics_derivatives(model: DynamicsModel, tau: Sequence[sp.Symbol],
                                 kinematics: ContactKinematics, defs: Definitions
                                 ) -> ContactDerivatives:
    """The derivatives of the module docstring. ``kinematics``: the contacts' J and γ
    defined in ``defs`` on top of the model's definitions (``defs.know``); the
    elimination and the right-hand sides are defined there too."""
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

    def transpose(columns, part: int, size: int):
        return tuple(tuple(columns[j][part][i] for j in range(nv)) for i in range(size))

    dqdd = tuple(transpose(cols, 0, nv) for cols in (rhs_q, rhs_v, rhs_tau))
    dlam = tuple(transpose(cols, 1, m) for cols in (rhs_q, rhs_v, rhs_tau))
    return ContactDerivatives(
        (*before, *defs.definitions, *zip(model.qdd, qdd, strict=True), *after, *row_defs,
         *tangents.definitions), tuple(model.qdd), tuple(lam), dqdd, dlam,
        tuple(kkt_steps(solver)))


def kkt_steps(solver: ContactSolver) -> list[tuple[int, int | None, sp.Expr]]:
    """The KKT system's solve for every column (b; c) at once, as row operations on the
    rows (a; λ) of [M Jᵀ; J 0] [a; −λ] = [b; c] (:meth:`ContactSolver.solve`'s steps;
    (i, k, f) is rowᵢ −= f · rowₖ, (i, None, f) is rowᵢ *= f): y = (M's first sweep) b;
    λ = S⁻¹ (c − (D⁻¹Z)ᵀ y); a = (M's second sweep)(y + Z λ)."""
    nv, m = solver.nv, solver.rows
    tree = solver.factors
    mass = sweep_steps(tree.below_diagonal, tree.inv_d,
                       tree.parents if isinstance(tree, TreeFactors) else None)
    first = next(k for k, (_, src, _) in enumerate(mass) if src is None)
    schur = sweep_steps(solver.schur.below_diagonal, solver.schur.inv_d)
    steps: list[tuple[int, int | None, sp.Expr]] = list(mass[:first])
    steps += [(nv + a, i, solver.scaled[a][i]) for a in range(m) for i in range(nv)]
    steps += [(nv + i, None if k is None else nv + k, f) for i, k, f in schur]
    for i, k, f in mass[first:]:
        if k is None:   # y + Z λ before the row's scaling
            steps += [(i, nv + a, -solver.z[a][i]) for a in range(m)]
        steps.append((i, k, f))
    return steps
