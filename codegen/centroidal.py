"""The centre of mass and the centroidal momentum of a robot on a floating base.

Conventions
-----------
- Inputs are the free-flyer's (:mod:`codegen.joints.free_flyer`): q = [p; x, y, z, w;
  joints] (nq = n + 7) and v = [v_b; ω_b; joints] (nv = n + 6), the base's rates in the
  base frame.
- c (3) is the centre of mass in the world; J_c (3 × nv) gives ċ = J_c v; the drift
  J̇_c v (3) is c̈ at q̈ = 0 (Pinocchio's ``centerOfMass(model, data, q, v, 0)``'s
  ``acom[0]``), so c̈ = J_c q̈ + J̇_c v.
- The centroidal momentum h_G = [k_G; l] (6), **moment first** as every wrench and
  momentum of kanegen: k_G the angular momentum about the centre of mass, l = m ċ the
  linear momentum, both in world axes (the frame G at c with the world's axes).
  h_G = A_G v, A_G (6 × nv) the centroidal momentum matrix; the bias Ȧ_G v (6) is ḣ_G
  at q̈ = 0, so ḣ_G = A_G q̈ + Ȧ_G v (the rate of the momentum is the external wrench
  about c, gravity included only when it acts: this is the kinematic rate).
- Pinocchio orders them [l; k_G] (``data.Ag``, ``data.hg``, ``data.dhg``): its rows are
  ours with the two halves swapped, A_G^pin = [A_G[3:6]; A_G[0:3]].

How it is computed (Orin & Goswami 2008, Wensing & Orin 2016): the first six rows of M,
U = M[0:6, :] in the free-flyer's [f; n] order, map v to the whole robot's spatial
momentum in the base frame about the base origin, [l_b; n_b] = U v. Moving it to the
centre of mass and rotating it to world axes,

    k_G = R (n_b − c_b × l_b),   l = R l_b,   with c_b = h / m,

where (m, h = m c_b, I_o) is the whole robot's composite inertia (the base block of M,
[[m 1, −ĥ], [ĥ, I_o]]) and R = R(quat) the base orientation. So A_G is U column by column
through that map: its base block is [[0, R I_G], [m R, −R ĥ]] with I_G = I_o + ĥ ĥ / m
the composite's inertia about c (base axes), and a joint column (f_j, n_j) of U gives
[R (n_j − c_b × f_j); R f_j]. c = p + R c_b, and J_c = A_G[3:6] / m =
[R, −R ĉ_b, R f_j / m].

The rates: the robot's momentum about a point fixed in the world changes at the net
external wrench, and here ċ × l = 0, so ḣ_G = (the net wrench moved to c). At q̈ = 0 and
without gravity that wrench is the base wrench F_b = (n_b, f_b) of the recursive
Newton-Euler algorithm (its backward pass ends at the base, in the base frame; the
velocity pass is the model's), hence Ȧ_G v = [R (n_b − c_b × f_b); R f_b] and
J̇_c v = R f_b / m.

Every quantity reuses the model's definitions (:meth:`codegen.model.Definitions.know`):
M's rows, the rotation, the joint frames and the velocities are the model's symbols;
only the zero-gravity accelerations and forces and the maps above are new.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from codegen.floating_base import base_body, base_state, base_wrench, floating_joint_frames
from codegen.frames import cross, matvec
from codegen.joints import free_flyer as ff
from codegen.lie import hat
from codegen.model import Definitions, DynamicsModel
from codegen.recursive import rnea_backward, rnea_forward

Matrix = sp.ImmutableMatrix


@dataclass(frozen=True)
class Centroidal:
    """The centroidal quantities of a floating robot as flat expressions (row-major)
    over ``definitions`` (which follow the model's; module docstring for conventions).

    Attributes
    ----------
    definitions
        The new (symbol, expression) pairs, in dependency order, after the model's.
    com
        c (3), world.
    com_jacobian
        J_c (3 · nv).
    com_drift
        J̇_c v (3).
    matrix
        A_G (6 · nv), rows [k_G; l].
    momentum
        h_G = A_G v (6).
    bias
        Ȧ_G v (6).
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    com: tuple[sp.Expr, ...]
    com_jacobian: tuple[sp.Expr, ...]
    com_drift: tuple[sp.Expr, ...]
    matrix: tuple[sp.Expr, ...]
    momentum: tuple[sp.Expr, ...]
    bias: tuple[sp.Expr, ...]


def composite(model: DynamicsModel) -> tuple:
    """(m, h, I_o): the whole robot's composite inertia in the base frame, about the base
    origin, read from M's base block [[m 1, −ĥ], [ĥ, I_o]] (the free-flyer's [v; ω])."""
    mass = model.M
    m = mass[0, 0]
    h = [mass[1, 5], mass[2, 3], mass[0, 4]]
    inertia = [[mass[3 + a, 3 + b] for b in range(3)] for a in range(3)]
    return m, h, inertia


def centroidal(model: DynamicsModel) -> Centroidal:
    """c, J_c, J̇_c v, A_G, h_G and Ȧ_G v of a floating ``model``
    (:func:`codegen.floating_base.derive`); see the module docstring."""
    robot = model.robot
    if not robot.floating:
        raise ValueError("the centroidal quantities are generated for floating bases only")
    n, nb = robot.dof, ff.NV
    nv = n + nb
    q, qd = list(model.q), list(model.qd)
    defs = Definitions(prefix="cm")
    defs.know(model.definitions)
    zero = [sp.S.Zero] * 3

    m, h, inertia_o = composite(model)
    inv_m = defs.let(1 / m)
    c_b = [defs.let(x * inv_m) for x in h]
    rot = [[defs.let(x) for x in row] for row in ff.rotation(q[ff.QUATERNION])]

    def to_centre(f, nm) -> tuple[list, list]:
        """(k_G, l) in world axes of a momentum (l_b = f, n_b = nm) in the base frame."""
        cf = cross(c_b, f)
        about_c = [defs.let(nm[a] - cf[a]) for a in range(3)]   # before R: not expanded
        k = [defs.let(x) for x in matvec(rot, about_c)]
        return k, [defs.let(x) for x in matvec(rot, f)]

    # c = p + R c_b.
    rc = matvec(rot, c_b)
    com = tuple(defs.let(q[a] + rc[a]) for a in range(3))

    # A_G and J_c column by column: the base's six, then the joints' (U's columns).
    hat_hh = hat(Matrix(h)) ** 2
    hh = [[defs.let(hat_hh[a, b] * inv_m) for b in range(3)] for a in range(3)]
    inertia_g = [[defs.let(inertia_o[a][b] + hh[a][b]) for b in range(3)] for a in range(3)]
    columns: list[tuple[list, list]] = []      # (k_G, l) of each column
    jac_columns: list[list] = []               # ċ of each column
    for k in range(3):   # v_b: l = m R e_k, k_G = 0; ċ = R e_k
        jac_columns.append([rot[a][k] for a in range(3)])
        columns.append((zero, [defs.let(m * rot[a][k]) for a in range(3)]))
    for k in range(3):   # ω_b: k_G = R I_G e_k, l = R (e_k × h); ċ = R (e_k × c_b)
        e = [sp.S.One if a == k else sp.S.Zero for a in range(3)]
        lin = [defs.let(x) for x in matvec(rot, cross(e, h))]
        columns.append(([defs.let(x) for x in matvec(rot, [inertia_g[a][k] for a in range(3)])],
                        lin))
        jac_columns.append([defs.let(x * inv_m) for x in lin])
    for j in range(nb, nv):
        f = [model.M[a, j] for a in range(3)]
        nm = [model.M[3 + a, j] for a in range(3)]
        k_g, lin = to_centre(f, nm)
        columns.append((k_g, lin))
        jac_columns.append([defs.let(x * inv_m) for x in lin])
    matrix = tuple(col[half][a] for half in (0, 1) for a in range(3) for col in columns)
    com_jacobian = tuple(col[a] for a in range(3) for col in jac_columns)

    # h_G = A_G v: U v in the base frame (the base's part from the composite), then moved.
    wb, vb = ff.twist(qd[:nb])
    qdj = qd[nb:]
    fj = [sum((model.M[a, j] * qd[j] for j in range(nb, nv)), sp.S.Zero) for a in range(3)]
    nj = [sum((model.M[3 + a, j] * qd[j] for j in range(nb, nv)), sp.S.Zero) for a in range(3)]
    fj, nj = [defs.let(x) for x in fj], [defs.let(x) for x in nj]
    wh = cross(wb, h)
    l_b = [defs.let(m * vb[a] + wh[a] + fj[a]) for a in range(3)]
    cf = cross(c_b, fj)
    ig_w = [sum((inertia_g[a][k] * wb[k] for k in range(3)), sp.S.Zero) for a in range(3)]
    k_b = [defs.let(ig_w[a] + nj[a] - cf[a]) for a in range(3)]   # about c, base axes
    momentum = (*(defs.let(x) for x in matvec(rot, k_b)),
                *(defs.let(x) for x in matvec(rot, l_b)))

    # Ȧ_G v and J̇_c v: the base wrench of the RNEA at q̈ = 0 without gravity.
    joints, links, centres = floating_joint_frames(robot, q, defs)
    state = base_state(defs, qd, [sp.S.Zero] * nb, zero)   # q̈ = 0, no gravity
    _, forces = rnea_forward(defs, robot, joints, links, centres, qdj, [sp.S.Zero] * n,
                             base=state)
    _, across = rnea_backward(defs, joints, forces)
    moment, force = base_wrench(defs, joints, base_body(robot.base), state, across)
    k_rate, l_rate = to_centre(force, moment)
    bias = (*k_rate, *l_rate)
    com_drift = tuple(defs.let(x * inv_m) for x in l_rate)
    return Centroidal(tuple(defs.definitions), com, com_jacobian, com_drift, matrix,
                      momentum, bias)
