"""The dynamics of a robot on a floating base, by the recursive algorithms.

:mod:`codegen.recursive` gives the joints' part of every quantity; this module adds the
free-flyer's six coordinates in front (:mod:`codegen.joints.free_flyer`: v = [v_b; ω_b]
in the base frame, τ = [f; n] on the base there). Everything is computed in the base
frame, where the joints' frames are constant at home, so the base's pose enters only
through gravity, g_b = Rᵀ g:

- velocities start from the base's body twist ξ_b = [ω_b; v_b]; the RNEA's forward pass
  from (ω_b, ω̇_b, a_b − g_b) with the classical acceleration of the base origin
  a_b = v̇_b + ω_b × v_b; the backward pass ends in the base's wrench, τ_b = [f; n];
- M: the base block is the whole robot's composite inertia, [[m 1, −ĥ], [ĥ, I_o]] in
  [v; ω] order, and column i of the joints meets the base as the force 𝓘ᶜᵢSᵢ carried up
  to the base frame (RBDA §6.2 with the free-flyer as the root joint, S = 1₆);
- G_b = −[mᶜ g_b; hᶜ × g_b], the composite's weight;
- C: the Christoffel matrix of :func:`codegen.recursive.christoffel` with the six base
  columns Sₘ = eₘ and Ṡₘ = ξ_b × eₘ on the composite of the whole robot (the base
  coordinates are quasi-velocities; this C is Pinocchio's ``computeCoriolisMatrix``'s,
  Ṁ − 2C skew-symmetric and C v + G = h).

The q̈ of ``forward_dynamics`` factors M along :attr:`codegen.robot.Robot.velocity_parents`
(the base's six as a chain in front of the tree), so the branches' zeros stay zeros.
"""

from __future__ import annotations

from types import MappingProxyType

import sympy as sp

from codegen.frames import Vector, cross, dot, joint_frames
from codegen.joints import free_flyer as ff
from codegen.model import Definitions, DynamicsModel, Stopwatch
from codegen.recursive import (
    _body_force,
    _motion_cross,
    christoffel,
    christoffel_blocks,
    composite_block,
    composite_inertias,
    mass_matrix,
    rnea_backward,
    rnea_forward,
    spatial_inertia_apply,
    velocities,
)
from codegen.robot import Link, Robot
from codegen.symbols import sincos, trig_definitions, vector

Matrix = sp.ImmutableMatrix
_ZERO = [sp.S.Zero] * 3


def base_body(link: Link) -> tuple[tuple, tuple]:
    """The base link as the recursion's (m, h = m c, I_o) about the base origin and
    (c, I_c), in the base frame."""
    m, c = link.mass, [sp.expand(x) for x in link.com]
    inertia_c = (link.rotation * link.inertia * link.rotation.T).applyfunc(sp.expand)
    cc = dot(c, c)
    inertia_o = [[sp.expand(inertia_c[a, b] + m * ((cc if a == b else 0) - c[a] * c[b]))
                  for b in range(3)] for a in range(3)]
    return ((m, [sp.expand(m * x) for x in c], inertia_o),
            (c, [[inertia_c[a, b] for b in range(3)] for a in range(3)]))


def _base_columns() -> list[tuple[Vector, Vector]]:
    """The free-flyer's Sₘ = eₘ as ([ω], [v]) parts, in its [v; ω] coordinate order."""
    units = [[sp.S.One if k == a else sp.S.Zero for k in range(3)] for a in range(3)]
    return [(_ZERO, u) for u in units] + [(u, _ZERO) for u in units]


def _wrench(moment: Vector, force: Vector) -> list[sp.Expr]:
    return ff.generalized_force(moment, force)


def floating_joint_frames(robot: Robot, q, defs: Definitions):
    """:func:`codegen.frames.joint_frames` of a floating robot's joints, from q's joint
    coordinates (their sin/cos symbols named from index 7: ``s_q8`` for the first)."""
    symbols = {i: sincos(ff.NQ + i) for i, joint in enumerate(robot.joints)
               if joint.kind.trigonometric}
    return joint_frames(robot, q[ff.NQ:], symbols, defs)


def base_gravity(defs: Definitions, robot: Robot, q) -> tuple[list, list]:
    """(R, g_b = Rᵀ g): the base's orientation (world ← base) and gravity in its frame."""
    rot = [[defs.let(x) for x in row] for row in ff.rotation(q[ff.QUATERNION])]
    return rot, [defs.let(x) for x in ff.gravity_in_base(rot, list(robot.gravity))]


def base_state(defs: Definitions, qd, accelerations, g_base) -> tuple[list, list, list]:
    """The RNEA's start on the base, (ω_b, ω̇_b, a_b − g_b) with the classical
    acceleration of the base origin a_b = v̇_b + ω_b × v_b (``accelerations``: v̇'s first
    six, [v̇_b; ω̇_b])."""
    wb, vb = ff.twist(qd[:ff.NV])
    wv = cross(wb, vb)
    dvb = accelerations[ff.LINEAR]
    acc = [defs.let(dvb[k] + wv[k] - g_base[k]) for k in range(3)]
    return list(wb), list(accelerations[ff.ANGULAR]), acc


def base_wrench(defs: Definitions, joints, base: tuple[tuple, tuple], state, across
                ) -> tuple[list, list]:
    """(n, f) on the base in its frame: the base body's own Newton-Euler force at ``state``
    (:func:`base_state`; ``base`` = :func:`base_body`) plus the forces ``across`` the
    root joints (:func:`~codegen.recursive.rnea_backward`'s) carried to it."""
    (m, _, _), centre = base
    moment, force = _body_force(defs, m, *centre, *state)
    for r, joint in enumerate(joints):
        if joint.parent < 0:
            pn, pf = joint.force_to_parent(defs, *across[r])
            moment = [defs.let(moment[k] + pn[k]) for k in range(3)]
            force = [defs.let(force[k] + pf[k]) for k in range(3)]
    return moment, force


def derive(robot: Robot) -> DynamicsModel:
    """M, C, G, h and τ of a floating ``robot`` (nv × nv and nv), inputs q (nq), qd, qdd
    (nv); the same container as :func:`codegen.recursive.derive`."""
    watch = Stopwatch()
    lap = watch.lap
    robot = robot.resolved()
    n, nb = robot.dof, ff.NV
    q, qd, qdd = vector("q", robot.nq), vector("qd", robot.nv), vector("qdd", robot.nv)
    qdj = qd[nb:]
    defs = Definitions(prefix="r")
    trig = trig_definitions(robot, q[ff.NQ:], first=ff.NQ)
    joints, links, centres = floating_joint_frames(robot, q, defs)
    base = base_body(robot.base)
    base_link = base[0]
    roots = [i for i, joint in enumerate(joints) if joint.parent < 0]
    lap("joint frames")

    # M: the joints' block, their columns carried up to the base, the composite of all.
    composite = composite_inertias(defs, joints, links)
    mb, hb, ib = base_link
    for r in roots:
        mc, hc, ic = joints[r].inertia_to_parent(defs, *composite[r])
        mb, hb = mb + mc, [hb[k] + hc[k] for k in range(3)]
        ib = [[ib[a][b] + ic[a][b] for b in range(3)] for a in range(3)]
    whole = (defs.let(mb), [defs.let(x) for x in hb], [[defs.let(x) for x in row] for row in ib])
    tops: dict = {}
    joint_mass = mass_matrix(defs, joints, composite, 0, tops)
    columns = _base_columns()
    mass = [[sp.S.Zero] * (nb + n) for _ in range(nb + n)]
    for b, (sw, sv) in enumerate(columns):
        moment, force = spatial_inertia_apply(*whole, sw, sv)
        for a, x in enumerate(_wrench(moment, force)):
            mass[a][b] = defs.let(x)
    for i in range(n):
        root, force = tops[i]
        moment, linear = joints[root].force_to_parent(defs, *force)
        for a, x in enumerate(_wrench(moment, linear)):
            mass[a][nb + i] = mass[nb + i][a] = defs.let(x)
        for j in range(n):
            mass[nb + i][nb + j] = joint_mass[i][j]
    lap("mass matrix")

    # G: the weight of the composites, gravity carried from the base frame.
    _, g_base = base_gravity(defs, robot, q)
    gravity_in_frame: list = []
    for joint in joints:
        g = gravity_in_frame[joint.parent] if joint.parent >= 0 else g_base
        gravity_in_frame.append(joint.to_child(defs, g))
    mw, hw, _ = whole
    gravity = [defs.let(-x) for x in _wrench(cross(hw, g_base), [mw * x for x in g_base])]
    for i in range(n):
        mc, hc, _ = composite[i]
        w, v = joints[i].S
        g = gravity_in_frame[i]
        gravity.append(defs.let(-(dot(w, cross(hc, g)) + mc * dot(v, g))))
    lap("gravity")

    # h and τ: the RNEA from the base's motion, ending in the base's wrench.
    wb, vb = ff.twist(qd[:nb])

    def rnea(accelerations) -> list[sp.Expr]:
        state = base_state(defs, qd, accelerations, g_base)
        _, forces = rnea_forward(defs, robot, joints, links, centres, qdj,
                                 list(accelerations[nb:]), base=state)
        tau, across = rnea_backward(defs, joints, forces)
        return [*_wrench(*base_wrench(defs, joints, base, state, across)), *tau]

    h = rnea([sp.S.Zero] * (nb + n))
    lap("nonlinear effects")
    tau = rnea(list(qdd))
    lap("inverse dynamics")
    coriolis = _christoffel(defs, joints, links, composite, base_link, whole,
                            velocities(defs, joints, qdj, base=(wb, vb)), (wb, vb), roots)
    lap("christoffel")
    return DynamicsModel(
        robot=robot, q=q, qd=qd, qdd=qdd,
        params=tuple(p.symbol for p in robot.runtime_parameters),
        definitions=tuple(trig + defs.definitions),
        M=Matrix(mass), C=Matrix(coriolis), G=Matrix(gravity), h=Matrix(h),
        tau=Matrix(tau), timings=MappingProxyType(watch.seconds))


def _christoffel(defs: Definitions, joints, links, composite, base_link, whole, vel,
                 base_vel, roots) -> list[list[sp.Expr]]:
    """C with the base's six columns (module docstring): the joints' block of
    :func:`~codegen.recursive.christoffel`, its columns' F, G, H carried up to the base
    and met by Sₘ, Ṡₘ there, and the base block on the whole robot's composite."""
    n, nb = len(joints), ff.NV
    blocks = christoffel_blocks(defs, joints, links, vel)
    tops: dict = {}
    joint_c = christoffel(defs, joints, links, composite, vel, meet=0, tops=tops,
                          blocks=blocks)
    b11, f = composite_block(defs, joints, base_link, base_vel, blocks, roots)
    columns = _base_columns()
    rates = [tuple([defs.let(x) for x in part] for part in _motion_cross(*base_vel, sw, sv))
             for sw, sv in columns]
    out = [[sp.S.Zero] * (nb + n) for _ in range(nb + n)]
    for i in range(n):
        for j in range(n):
            out[nb + i][nb + j] = joint_c[i][j]
    for j in range(n):   # base rows of column j, column m of row j
        root, (fn, fl), (ga, gl), ha = tops[j]
        joint = joints[root]
        fn, fl = joint.force_to_parent(defs, fn, fl)
        ga, gl = joint.force_to_parent(defs, ga, gl)
        ha, _ = joint.force_to_parent(defs, ha, _ZERO)
        for m, ((sw, sv), (dw, dv)) in enumerate(zip(columns, rates, strict=True)):
            out[m][nb + j] = defs.let(dot(sw, fn) + dot(sv, fl))
            out[nb + j][m] = defs.let(dot(dw, ga) + dot(dv, gl) + dot(sw, ha))
    # the base block: C_ab = S_a·(𝓘ᶜṠ_b + BᶜS_b) for a ≤ b, Ṡ_b·(𝓘ᶜS_a) + S_b·(BᶜᵀS_a) else
    for b, ((sw, _), (dw, dv)) in enumerate(zip(columns, rates, strict=True)):
        fa, fl = spatial_inertia_apply(*whole, dw, dv)
        bs = [sum((b11[r][k] * sw[k] for k in range(3)), sp.S.Zero) for r in range(3)]
        fs = cross(f, sw)
        fn = [fa[k] + bs[k] for k in range(3)]
        fl = [fl[k] - fs[k] for k in range(3)]
        for a, (aw, av) in enumerate(columns):
            if a <= b:
                out[a][b] = defs.let(dot(aw, fn) + dot(av, fl))
            else:
                ga, gl = spatial_inertia_apply(*whole, aw, av)
                ha = [sum((b11[k][r] * aw[k] for k in range(3)), sp.S.Zero) + x
                      for r, x in enumerate(cross(f, av))]
                out[a][b] = defs.let(dot(dw, ga) + dot(dv, gl) + dot(sw, ha))
    return out
