"""∂τ/∂q and ∂τ/∂v of a floating robot, with respect to the configuration's tangent.

As Pinocchio's ``computeRNEADerivatives`` on a free-flyer: q moves along its tangent,
q ⊕ δ = ``integrate(q, δ)``, so the base's columns are δ = [δp; δθ] in the base frame
(p → p + R δp, R → R exp(δθ̂)) and the joints' the joint coordinates. τ does not depend
on the base position; its orientation enters through the quaternion, whose tangent
along δθₖ is ½ quat ⊗ [eₖ; 0] (a unit quaternion stays unit to first order; R of
:func:`codegen.joints.free_flyer.rotation` is that of q/|q| in any case).

Analytically (:func:`inverse_dynamics_rows`), from the quantities the dynamics already
computed:

- joint columns of ∂τ/∂q: the recursion of :mod:`codegen.derivative_recursion` on the
  motion that starts from the base's (its Dⱼ carried up to the base give the base's rows);
- orientation columns: τ depends on g_b only through the base's acceleration a_b − g_b,
  so ∂τ/∂g_b = −M[:, v_b] and, with g_b(δθ) = exp(−δθ̂) Rᵀ g, ∂g_b/∂δθ = ĝ_b:
  ∂τ/∂δθ = −M[:, v_b] ĝ_b; the position columns are zero;
- ∂τ/∂v = 2C in the joints' columns; the base velocity is a quasi-velocity (the body
  twist), whose spatial acceleration is an input, not v × S q̇ as a joint's: its columns
  are 2C[:, b] − M[:, b] ad(ν_b), ad(ν) = [[ω̂, v̂], [0, ω̂]] in [v; ω] order.

:func:`forward_mode_rows` differentiates the whole inverse-dynamics program along the
2 nv seeded directions instead (:func:`codegen.derivatives.forward_tangents`): the
reference of the tests, and twice the operations (solo12 ∂τ 15458 against the
recursion's).
"""

from __future__ import annotations

import sympy as sp

from codegen.derivative_recursion import joint_position_rows, seeded_definitions
from codegen.derivatives import drop_dirac, forward_tangents
from codegen.floating_base import base_gravity, base_state, floating_joint_frames
from codegen.joint_terms import friction_torque
from codegen.joints import free_flyer as ff
from codegen.lie import hat
from codegen.model import Definitions, DynamicsModel
from codegen.recursive import (
    christoffel_blocks,
    composite_inertias,
    motions,
    rnea_backward,
    rnea_forward,
)

Matrix = sp.ImmutableMatrix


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


def forward_mode_rows(model: DynamicsModel, prefix: str = "fdv"
                      ) -> tuple[list[list[sp.Expr]], list[tuple[sp.Symbol, sp.Expr]]]:
    """The rows [∂τᵢ/∂q (nv) | ∂τᵢ/∂v (nv)] of a floating model by forward mode, and their
    definitions (after the model's)."""
    defs = Definitions(prefix=prefix)
    seeds, directions = tangent_seeds(model)
    rows = forward_tangents(model.definitions, list(model.tau), seeds, directions, defs)
    return rows, defs.definitions


def inverse_dynamics_rows(model: DynamicsModel, prefix: str = "fdr"
                          ) -> tuple[list[list[sp.Expr]], list[tuple[sp.Symbol, sp.Expr]]]:
    """The rows [∂τᵢ/∂q (nv) | ∂τᵢ/∂v (nv)] of a floating model by the recursion (module
    docstring), and their definitions (after the model's)."""
    robot = model.robot
    defs = seeded_definitions(model, prefix)
    n, nb, nv = robot.dof, ff.NV, robot.nv
    q, qd, qdd = model.q, model.qd, model.qdd
    joints, links, centres = floating_joint_frames(robot, q, defs)
    composite = composite_inertias(defs, joints, links)
    _, g_base = base_gravity(defs, robot, q)
    wb, vb = ff.twist(qd[:nb])
    state = base_state(defs, qd, qdd, g_base)
    parent, vel = zip(*motions(defs, joints, qd[nb:], base=(wb, vb)), strict=True)
    accel, body = rnea_forward(defs, robot, joints, links, centres, qd[nb:], qdd[nb:],
                               base=state)
    _, forces = rnea_backward(defs, joints, body)
    blocks = christoffel_blocks(defs, joints, links, list(vel))
    tops: dict = {}
    inner = joint_position_rows(defs, joints, composite, list(parent), accel, forces, blocks,
                                meet=0, tops=tops)

    mass = model.M
    dq = [[sp.S.Zero] * nv for _ in range(nv)]
    for i in range(n):
        for j in range(n):
            dq[nb + i][nb + j] = inner[i][j]
    for j in range(n):   # the base's rows of joint column j: Dⱼ in the base frame, [f; n]
        root, force = tops[j]
        moment, linear = joints[root].force_to_parent(defs, *force)
        for a, x in enumerate(ff.generalized_force(moment, linear)):
            dq[a][nb + j] = defs.let(x)
    g_hat = hat(Matrix(g_base))
    for i in range(nv):   # ∂τ/∂δθ = −M[:, v_b] ĝ_b
        row = Matrix([[mass[i, k] for k in range(3)]]) * g_hat
        for k in range(3):
            dq[i][ff.ANGULAR.start + k] = defs.let(-row[0, k])

    dv = [[defs.let(2 * model.C[i, j]) for j in range(nv)] for i in range(nv)]
    w_hat, v_hat = hat(Matrix(wb)), hat(Matrix(vb))
    for i in range(nv):   # − M[:, b] ad(ν) in the base's columns
        lin = Matrix([[mass[i, k] for k in range(3)]])
        ang = Matrix([[mass[i, 3 + k] for k in range(3)]])
        first, second = lin * w_hat, lin * v_hat + ang * w_hat
        for k in range(3):
            dv[i][k] = defs.let(dv[i][k] - first[0, k])
            dv[i][3 + k] = defs.let(dv[i][3 + k] - second[0, k])
    if robot.has_friction:
        tau_f = friction_torque(robot, qd[nb:])
        for i in range(n):
            slope = drop_dirac(sp.diff(tau_f[i], qd[nb + i]))
            if slope != 0:
                dv[nb + i][nb + i] = defs.let(dv[nb + i][nb + i] + slope)
    return [dq[i] + dv[i] for i in range(nv)], defs.definitions
