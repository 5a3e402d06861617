"""∂τ/∂q and ∂τ/∂v of a floating robot, with respect to the configuration's tangent.

As Pinocchio's ``computeRNEADerivatives`` on a free-flyer: q moves along its tangent,
q ⊕ δ = ``integrate(q, δ)``, so the base's columns are δ = [δp; δθ] in the base frame
(p → p + R δp, R → R exp(δθ̂)) and the joints' the joint coordinates. τ does not depend
on the base position; its orientation enters through the quaternion, whose tangent
along δθₖ is ½ quat ⊗ [eₖ; 0] (a unit quaternion stays unit to first order; R of
:func:`codegen.joints.free_flyer.rotation` is that of q/|q| in any case).

The base velocity is a quasi-velocity (the body twist), so ∂τ/∂v is not 2C in its
columns (only in the joints'); both blocks come from forward-mode differentiation of
the inverse-dynamics program (:func:`codegen.derivatives.forward_tangents`) along the
2 nv seeded directions, exact zeros kept.
"""

from __future__ import annotations

import sympy as sp

from codegen.derivatives import forward_tangents
from codegen.joints import free_flyer as ff
from codegen.model import Definitions, DynamicsModel


def tangent_seeds(model: DynamicsModel) -> tuple[dict[sp.Symbol, list[sp.Expr]], int]:
    """Seeds of the 2 nv directions [δq (the tangent); δv] on the model's input symbols."""
    nv = model.robot.nv
    directions = 2 * nv
    seeds: dict[sp.Symbol, list[sp.Expr]] = {}

    def unit(d: int) -> list[sp.Expr]:
        return [sp.S.One if k == d else sp.S.Zero for k in range(directions)]

    x, y, z, w = model.q[ff.QUATERNION]
    u = (x, y, z)
    quaternion = [[sp.S.Zero] * directions for _ in range(4)]
    for k in range(3):   # ½ quat ⊗ [e_k; 0] = ½ [w e_k + u × e_k; −u_k]
        e = [sp.S.One if a == k else sp.S.Zero for a in range(3)]
        cross = [u[1] * e[2] - u[2] * e[1], u[2] * e[0] - u[0] * e[2], u[0] * e[1] - u[1] * e[0]]
        column = ff.ANGULAR.start + k
        for a in range(3):
            quaternion[a][column] = (w * e[a] + cross[a]) / 2
        quaternion[3][column] = -u[k] / 2
    seeds.update(zip(model.q[ff.QUATERNION], quaternion, strict=True))
    for i, symbol in enumerate(model.q[ff.NQ:]):
        seeds[symbol] = unit(ff.NV + i)
    for i, symbol in enumerate(model.qd):
        seeds[symbol] = unit(nv + i)
    return seeds, directions


def inverse_dynamics_rows(model: DynamicsModel, prefix: str = "fdv"
                          ) -> tuple[list[list[sp.Expr]], list[tuple[sp.Symbol, sp.Expr]]]:
    """The rows [∂τᵢ/∂q (nv) | ∂τᵢ/∂v (nv)] of a floating model and their definitions
    (after the model's)."""
    defs = Definitions(prefix=prefix)
    seeds, directions = tangent_seeds(model)
    rows = forward_tangents(model.definitions, list(model.tau), seeds, directions, defs)
    return rows, defs.definitions
