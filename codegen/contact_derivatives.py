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
only. Each column is then one :meth:`~codegen.contacts.ContactSolver.solve`: the
factors of M and S = J M⁻¹ Jᵀ are shared with q̈'s, and a sweep of a column stays on
the supports its right-hand side touches.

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
from codegen.model import Definitions, DynamicsModel, prune, split_dependent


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
        (λ), row i the derivative of output i.
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    qdd: tuple[sp.Expr, ...]
    lam: tuple[sp.Expr, ...]
    dqdd: tuple[tuple[tuple[sp.Expr, ...], ...], ...]
    dlam: tuple[tuple[tuple[sp.Expr, ...], ...], ...]


def contact_dynamics_derivatives(model: DynamicsModel, tau: Sequence[sp.Symbol],
                                 kinematics: ContactKinematics, defs: Definitions
                                 ) -> ContactDerivatives:
    """The derivatives of the module docstring. ``kinematics``: the contacts' J and γ
    defined in ``defs`` on top of the model's definitions (``defs.know``); the
    elimination and the columns are defined there too."""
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
    force = [sum((lam[a] * jac[a * nv + i] for a in range(m)), sp.S.Zero) for i in range(nv)]
    accel = [sum((jac[a * nv + j] * model.qdd[j] for j in range(nv)), sp.S.Zero)
             + kinematics.drift[a] for a in range(m)]
    seeds, directions = tangent_seeds(model)
    kin_defs = prune([*before, *kinematics.definitions], [*jac, *kinematics.drift])
    tangents = Definitions(prefix="cdt")
    tangents.know(kin_defs)   # sin′ and cos′ of a joint offset: the model's cos and sin
    d_force, d_accel = (lambda t: (t[:nv], t[nv:]))(
        forward_tangents(kin_defs, [*force, *accel], seeds, directions, tangents))

    columns = Definitions(prefix="cdc")
    blocks_q, blocks_v, blocks_tau = [], [], []
    zero_c = [sp.S.Zero] * m
    for j in range(nv):
        b = [-(rows[i][j] - d_force[i][j]) for i in range(nv)]
        blocks_q.append(solver.solve(b, [-d_accel[a][j] for a in range(m)], columns))
        b = [-(rows[i][nv + j] - d_force[i][nv + j]) for i in range(nv)]
        blocks_v.append(solver.solve(b, [-d_accel[a][nv + j] for a in range(m)], columns))
        unit = [sp.S.One if i == j else sp.S.Zero for i in range(nv)]
        blocks_tau.append(solver.solve(unit, zero_c, columns))

    def transpose(columns, part: int, size: int):
        return tuple(tuple(columns[j][part][i] for j in range(nv)) for i in range(size))

    dqdd = tuple(transpose(cols, 0, nv) for cols in (blocks_q, blocks_v, blocks_tau))
    dlam = tuple(transpose(cols, 1, m) for cols in (blocks_q, blocks_v, blocks_tau))
    return ContactDerivatives(
        (*before, *defs.definitions, *zip(model.qdd, qdd, strict=True), *after, *row_defs,
         *tangents.definitions, *columns.definitions), tuple(model.qdd), tuple(lam), dqdd,
        dlam)
