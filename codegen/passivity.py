"""The Slotine–Li torque τ = M(q) q̈_r + C(q, q̇) q̇_r + G(q) + τ_f(q̇)
by one recursive pass, not by forming M, C and G.

C is the Christoffel matrix (the one ``coriolis_matrix`` returns), so that the
passivity-based and sliding-mode controllers that use τ keep Ṁ − 2C skew. The recursion
is the Newton–Euler pass with two velocities, written so that its C is the Christoffel
one (Echeandia & Wensing 2021; Wensing & Slotine, "Coriolis factorizations and their
connections to Riemannian geometry", arXiv:2312.14425, whose recursive passivity-based
algorithms use the same operator): with the body Jacobians Jₖ, Σₖ Jₖᵀ(𝓘ₖ J̇ₖ + Bₖ(vₖ) Jₖ)
is the Christoffel matrix for

    Bₖ(v) = ½ [(v ×*) 𝓘ₖ − 𝓘ₖ (v ×) + (𝓘ₖ v) ×̄*],     (f ×̄*) v_r = v_r ×* f,

(:func:`codegen.recursive.christoffel` builds C from the same operator), so

    τᵢ = Sᵢᵀ Σ_{k ⪰ i} fₖ,    fₖ = 𝓘ₖ αₖ + Bₖ(vₖ) v_{r,k},

with the two forward recursions (joint frames of :mod:`codegen.frames`, [ω; v] order)

    vₖ = Xₖ vₖ₋₁ + Sₖ q̇ₖ,   αₖ = Xₖ αₖ₋₁ + Sₖ q̈_{r,k} + (vₖ × Sₖ) q̇_{r,k},   α₀ = [0; −g],

v_{r,k} = Jₖ q̇_r and αₖ = Jₖ q̈_r + J̇ₖ q̇_r + Xₖ…X₁ α₀. The classic Slotine–Li /
Niemeyer recursion, fₖ = 𝓘ₖ αₖ + vₖ ×* 𝓘ₖ v_{r,k}, also gives a C with Ṁ − 2C skew, but
not the Christoffel one in general; only the two agree at v_r = v.

At the COM (link frame axes; c the COM, I_c its inertia, m the mass, u = v_o + ω × c the
COM's velocity) Bₖ v_r reduces to

    linear  m ω_r × u,
    angular ½[ω × I_c ω_r + ω_r × I_c ω − I_c (ω × ω_r)] = −ω × (Σ_c ω_r),
            Σ_c = ½ tr(I_c) 1 − I_c  (the second moment of mass about the COM),

by (A a) × b + a × (A b) = (tr A − Aᵀ)(a × b). Only the angular part ω_r of v_r enters, so
the second velocity costs one rotation per joint, and

    f = m (α_v + α_ω × c + ω_r × u),   n_o = I_c α_ω − ω × (Σ_c ω_r) + c × f.

At q̇_r = q̇, q̈_r = q̈ this is the RNEA's body force and τ = ``inverse_dynamics``. The
joints' armature a adds aᵢ q̈_{r,i} (a constant inertia has no Christoffel terms) and their
friction τ_f(q̇) of the actual velocity.

A floating base (:mod:`codegen.joints.free_flyer`: q̇ = [v_b; ω_b; q̇ⱼ], its first six the
base's body twist) is the root joint with S = 1₆ in the base frame and Ṡₘ = ξ_b × eₘ, the
quasi-velocities of :mod:`codegen.floating_base`, whose C (Pinocchio's
``computeCoriolisMatrix``) this pass's then is: the base starts the recursion from
α_b = q̈_{r,b} + ξ_b × ξ_{r,b} − [0; Rᵀg], its link adds its own force, the root joints'
forces are carried to it, and its six rows are that wrench as [f; n].

The generated function ``passivity_torque`` is built from :func:`passivity_terms` by
:mod:`codegen.emit.passivity_programs`.
"""

from __future__ import annotations

import sympy as sp

from codegen.floating_base import base_body, base_gravity, floating_joint_frames
from codegen.frames import cross, joint_frames
from codegen.joint_terms import armature, friction_torque
from codegen.joints import free_flyer as ff
from codegen.model import Definitions
from codegen.robot import Robot
from codegen.symbols import sincos, trig_definitions


def _second_moment(inertia_c) -> list[list[sp.Expr]]:
    """Σ = ½ tr(I) 1 − I of a rotational inertia I (about the same point)."""
    half = sp.expand(sum(inertia_c[k][k] for k in range(3)) / 2)
    return [[sp.expand((half if a == b else 0) - inertia_c[a][b]) for b in range(3)]
            for a in range(3)]


def passivity_terms(robot: Robot, q, qd, qd_r, qdd_r) -> tuple[list, list[sp.Expr]]:
    """(definitions, τ) of τ = M q̈_r + C(q, q̇) q̇_r + G + τ_f(q̇) for ``robot``.

    The definitions are the sines and cosines of q, then this pass's own (``_pt*``); τ
    uses the symbols ``q``, ``qd``, ``qd_r``, ``qdd_r`` and the runtime parameters. A
    floating ``robot`` (q of nq = n + 7, the others and τ of nv = n + 6) starts from its
    base (:func:`_floating_base`).
    """
    robot = robot.resolved()
    n = robot.dof
    defs = Definitions(prefix="pt")
    zero = [sp.S.Zero] * 3
    if robot.floating:
        trig_defs = trig_definitions(robot, q[ff.NQ:], first=ff.NQ)
        joints, links, centres = floating_joint_frames(robot, q, defs)
        base, base_force = _floating_base(defs, robot, q, qd, qd_r, qdd_r)
        qd, qd_r, qdd_r = qd[ff.NV:], qd_r[ff.NV:], qdd_r[ff.NV:]
    else:
        trig_defs = trig_definitions(robot, q)
        trig = {i: sincos(i) for i, joint in enumerate(robot.joints)
                if joint.kind.trigonometric}
        joints, links, centres = joint_frames(robot, q, trig, defs)
        base, base_force = (zero, zero, zero, zero, [-x for x in robot.gravity]), None

    forces, states = [], []
    for i, joint in enumerate(joints):   # from the parent (λ(i) = i − 1 on a chain)
        sw, sv = joint.S
        w, v, wr, aw, av = states[joint.parent] if joint.parent >= 0 else base
        w, v = joint.motion_to_child(defs, w, v)
        aw, av = joint.motion_to_child(defs, aw, av)
        wr = joint.to_child(defs, wr)
        w = [defs.let(w[k] + sw[k] * qd[i]) for k in range(3)]
        v = [defs.let(v[k] + sv[k] * qd[i]) for k in range(3)]
        wr = [defs.let(wr[k] + sw[k] * qd_r[i]) for k in range(3)]
        # α += S q̈_r + (v × S) q̇_r
        cw = cross(w, sw)
        cv = [a + b for a, b in zip(cross(w, sv), cross(v, sw), strict=True)]
        aw = [defs.let(aw[k] + sw[k] * qdd_r[i] + cw[k] * qd_r[i]) for k in range(3)]
        av = [defs.let(av[k] + sv[k] * qdd_r[i] + cv[k] * qd_r[i]) for k in range(3)]
        states.append((w, v, wr, aw, av))
        forces.append(_body_force(defs, links[i][0], *centres[i], w, v, wr, aw, av))

    tau = [sp.S.Zero] * n
    for i in reversed(range(n)):
        fn, fl = forces[i]
        sw, sv = joints[i].S
        tau[i] = sum((a * b for a, b in zip(sw + sv, fn + fl, strict=True)), sp.S.Zero)
        if (parent := joints[i].parent) >= 0:
            tau[i] = defs.let(tau[i])
            pn, pf = joints[i].force_to_parent(defs, fn, fl)
            on, of = forces[parent]
            forces[parent] = ([defs.let(on[k] + pn[k]) for k in range(3)],
                             [defs.let(of[k] + pf[k]) for k in range(3)])
        elif base_force is not None:   # a root joint's force on the floating base
            pn, pf = joints[i].force_to_parent(defs, fn, fl)
            on, of = base_force
            base_force = ([defs.let(on[k] + pn[k]) for k in range(3)],
                          [defs.let(of[k] + pf[k]) for k in range(3)])
    friction = friction_torque(robot, qd)
    arm = armature(robot)
    tau = [tau[i] + arm[i] * qdd_r[i] + friction[i] for i in range(n)]
    if base_force is not None:
        tau = [*ff.generalized_force(*base_force), *tau]
    return trig_defs + defs.definitions, tau


def _floating_base(defs: Definitions, robot: Robot, q, qd, qd_r, qdd_r):
    """The floating base's state (ω, v, ω_r, α_ω, α_v) in its frame and its own force.

    The free flyer is a joint with S = 1₆ in the base frame and Ṡₘ = ξ_b × eₘ (the
    quasi-velocities of :mod:`codegen.floating_base`, whose C this pass's is), so with
    ξ_b = [ω_b; v_b], ξ_r = [ω_r; v_r] the base's first six of q̇, q̇_r ([v; ω] order,
    :mod:`codegen.joints.free_flyer`) and g_b = Rᵀ g,

        α_b = q̈_{r,b} + ξ_b × ξ_r − [0; g_b] = [ω̇_r + ω_b × ω_r; v̇_r + ω_b × v_r + v_b × ω_r − g_b],

    and the base link's force 𝓘_b α_b + B_b(ξ_b) ξ_r (:func:`_body_force`).
    """
    _, g_base = base_gravity(defs, robot, q)
    wb, vb = ff.twist(qd[:ff.NV])
    wr, vr = ff.twist(qd_r[:ff.NV])
    dwr, dvr = ff.twist(qdd_r[:ff.NV])
    ww, wv, vw = cross(wb, wr), cross(wb, vr), cross(vb, wr)
    aw = [defs.let(dwr[k] + ww[k]) for k in range(3)]
    av = [defs.let(dvr[k] + wv[k] + vw[k] - g_base[k]) for k in range(3)]
    wb, vb, wr = ([defs.let(x) for x in part] for part in (wb, vb, wr))
    (m, _, _), centre = base_body(robot.base)
    force = _body_force(defs, m, *centre, wb, vb, wr, aw, av)
    return (wb, vb, wr, aw, av), force


def _body_force(defs: Definitions, m, c, inertia_c, w, v, wr, aw, av):
    """fₖ = 𝓘ₖ αₖ + Bₖ(vₖ) v_{r,k} about the frame origin, evaluated at the COM (see the
    module docstring): f = m(α_v + α_ω × c + ω_r × u), n = I_c α_ω − ω × (Σ_c ω_r) + c × f."""
    u = [defs.let(v[k] + x) for k, x in enumerate(cross(w, c))]
    ac, wu = cross(aw, c), cross(wr, u)
    f = [defs.let(m * (av[k] + ac[k] + wu[k])) for k in range(3)]
    moment = _second_moment(inertia_c)
    sr = [defs.let(sum((moment[a][b] * wr[b] for b in range(3)), sp.S.Zero)) for a in range(3)]
    ia = [sum((inertia_c[a][b] * aw[b] for b in range(3)), sp.S.Zero) for a in range(3)]
    gyro, cf = cross(w, sr), cross(c, f)
    return [defs.let(ia[k] - gyro[k] + cf[k]) for k in range(3)], f

