"""∂τ/∂q and ∂τ/∂q̇ of the recursive Newton-Euler τ by an analytic recursion in joint frames.

Conventions of :mod:`codegen.recursive`: spatial vectors [ω; v] at the joint frame's
origin, Sⱼ the joint's motion subspace in frame j, ᵏXⱼ motion transforms, X* = X⁻ᵀ
force transforms, 𝓘ᶜᵢ the composite inertia of the subtree of body i and
Bᶜᵢ = Σ_{k≥i} X*ᵢ←ₖ Bₖ(vₖ) Xₖ←ᵢ the composite of Echeandia & Wensing's
Bₖ(v) = ½[(v×*)𝓘ₖ − 𝓘ₖ(v×) + (𝓘ₖv)×̄*] (the Christoffel factorization of
:func:`codegen.recursive.christoffel`, whose blocks are built here the same way).

A joint j changes, seen from frame j, only the parent's motion there: with vₚ, aₚ the
parent's velocity and spatial acceleration in frame j (base: 0 and −g), ∂Xⱼ/∂qⱼ =
−Sⱼ× Xⱼ gives per unit δqⱼ the increments wⱼ = vₚ × Sⱼ of vₚ and bⱼ = aₚ × Sⱼ of aₚ.
Every body k of the subtree then has δvₖ = Xₖ←ⱼwⱼ and δaₖ = Xₖ←ⱼβⱼ + δvₖ × vₖ with
βⱼ = bⱼ − wⱼ × vₚ, and the body force 𝓘a + v ×* 𝓘v changes by 𝓘ₖδaₖ's first part plus
2 Bₖ(vₖ) δvₖ (the linearization of 𝓘(w × v) + w ×* 𝓘v + v ×* 𝓘w). Summed over the
subtree, with Fᵢ = 𝓘ᶜᵢSᵢ (M's column force) and Ψᵢ = BᶜᵢᵀSᵢ (a pure moment):

- i ≥ j: ∂τᵢ/∂qⱼ = (X*ⱼ←ᵢFᵢ) · βⱼ + 2 (X*ⱼ←ᵢΨᵢ) · wⱼ;
- i < j: ∂τᵢ/∂qⱼ = Sᵢᵀ X*ᵢ←ⱼ Dⱼ with Dⱼ = Sⱼ ×* fⱼ + 𝓘ᶜⱼβⱼ + 2 Bᶜⱼwⱼ (fⱼ the RNEA's
  force across joint j; Sⱼ ×* fⱼ is ∂(Xⱼᵀ)/∂qⱼ fⱼ, and Sⱼᵀ(Sⱼ ×* fⱼ) = 0, so both
  forms agree on the diagonal);

the structure of Carpentier & Mansard 2018 in local frames. On a kinematic tree the
sums run over one path to the base (j an ancestor of i, or i of j); ∂τᵢ/∂qⱼ between
joints on different branches is a structural zero. And ∂τ/∂q̇ = 2C +
diag(∂τ_f/∂q̇) (h = C q̇ with C's Christoffel symbols, quadratic in q̇). Friction and
armature do not depend on q; a sgn friction differentiates to 0 (away from q̇ = 0).

Every quantity τ and C already computed (frames, velocities, accelerations, forces,
composite inertias and B blocks) is rebuilt through a :class:`Definitions` seeded with
the model's own definitions, so it resolves to the model's symbols and the program adds
only the derivative terms.
"""

from __future__ import annotations

import sympy as sp

from codegen.derivatives import drop_dirac
from codegen.frames import cross, dot, joint_frames, matvec, transpose
from codegen.joint_terms import friction_torque
from codegen.model import Definitions, DynamicsModel
from codegen.recursive import (
    christoffel_blocks,
    composite_inertias,
    meeting_frame,
    motions,
    path_up,
    rnea_backward,
    rnea_forward,
    spatial_inertia_apply,
)
from codegen.symbols import sincos

ZERO3 = [sp.S.Zero] * 3


def seeded_definitions(model: DynamicsModel, prefix: str) -> Definitions:
    """A :class:`Definitions` that returns the model's symbol for any expression the
    model already defines (the same construction gives the same symbols)."""
    defs = Definitions(prefix=prefix)
    defs.know(model.definitions)
    return defs


def _passes(defs: Definitions, robot, joints, links, centres, qd, qdd):
    """The RNEA's passes as :func:`codegen.recursive.derive` builds them (so they resolve
    to its symbols): per joint the parent's (ω, u) and (ω̇, a) in frame j (a the origin's
    classical acceleration), the body velocity vⱼ and the force fⱼ across the joint."""
    parent, vel = zip(*motions(defs, joints, qd), strict=True)
    accel, body = rnea_forward(defs, robot, joints, links, centres, qd, qdd)
    _, forces = rnea_backward(defs, joints, body)
    return list(parent), accel, list(vel), forces


def position_rows(model: DynamicsModel, defs: Definitions, meet: int | None = None
                  ) -> list[list[sp.Expr]]:
    """∂τ/∂q (n lists of n) of ``model`` by the recursion of the module docstring."""
    robot = model.robot
    symbols = {i: sincos(i) for i, joint in enumerate(robot.joints) if joint.kind.trigonometric}
    joints, links, centres = joint_frames(robot, model.q, symbols, defs)
    composite = composite_inertias(defs, joints, links)
    parent, accel, vel, forces = _passes(defs, robot, joints, links, centres,
                                         model.qd, model.qdd)
    blocks = christoffel_blocks(defs, joints, links, vel)
    return joint_position_rows(defs, joints, composite, parent, accel, forces, blocks, meet)


def joint_position_rows(defs: Definitions, joints, composite, parent, accel, forces, blocks,
                        meet: int | None = None, tops: dict | None = None
                        ) -> list[list[sp.Expr]]:
    """∂τᵢ/∂qⱼ between the joints from the RNEA's passes (:func:`position_rows`); ``tops``
    (a floating base, ``meet`` = 0) receives per joint j its Dⱼ carried up to the frame
    of its root joint, as (that joint, (n, f)): the base's rows of column j."""
    n = len(joints)
    beta, w2 = [], []
    for j in range(n):
        # βⱼ = aₚ × Sⱼ − (vₚ × Sⱼ) × vₚ, by the Jacobi identity in the classical
        # origin acceleration a (aₚ = [ω̇; a − ω × u]):
        # [ω̇ × sω + ω × (ω × sω); ω̇ × sv + ω × (ω × sv) + a × sω + 2 u × (ω × sω)].
        sw, sv = joints[j].S
        (w, u), (aw, acc) = parent[j], accel[j]
        ws, wv = [defs.let(x) for x in cross(w, sw)], [defs.let(x) for x in cross(w, sv)]
        ang = [a + b for a, b in zip(cross(aw, sw), cross(w, ws), strict=True)]
        lin = [a + b + c + 2 * d for a, b, c, d in zip(cross(aw, sv), cross(w, wv),
                                                       cross(acc, sw), cross(u, ws),
                                                       strict=True)]
        beta.append(([defs.let(x) for x in ang], [defs.let(x) for x in lin]))
        w2.append([defs.let(2 * x) for x in ws])  # ω of wⱼ = vₚ × Sⱼ (B = [[B₁₁, 0], [−f̂, 0]])

    # Middle frame (as christoffel's): a pair meets in frame k = min(i, max(j, meet))
    # (i ≥ j: Fᵢ, Ψᵢ carried up to k, βⱼ and ω of 2wⱼ carried down to it) or
    # k = max(i, min(j, meet)) (i < j: Dⱼ up, Sᵢ down).
    meet = meeting_frame(joints) if meet is None else meet
    down, axes = {}, {}
    for j in range(meet):
        bw, bv = beta[j]
        ww = w2[j]
        sw, sv = joints[j].S
        for k in range(j + 1, meet + 1):
            bw, bv = joints[k].motion_to_child(defs, bw, bv)
            ww = joints[k].to_child(defs, ww)
            sw, sv = joints[k].motion_to_child(defs, sw, sv)
            down[j, k] = (bw, bv, ww)
            axes[j, k] = (sw, sv)

    rows = [[sp.S.Zero] * n for _ in range(n)]
    for i in range(n):
        sw, sv = joints[i].S
        mc, hc, ic = composite[i]
        fn, ff = [[defs.let(x) for x in part]
                  for part in spatial_inertia_apply(mc, hc, ic, sw, sv)]
        b11, f = blocks[i]
        psi = [defs.let(a + b) for a, b in zip(matvec(transpose(b11), sw), cross(f, sv),
                                                strict=True)]
        k = i
        for j, c in [(i, i), *path_up(joints, i)]:   # i and its ancestors (c: towards i)
            if j < k and j >= meet:
                fn, ff = joints[c].force_to_parent(defs, fn, ff)
                psi, _ = joints[c].force_to_parent(defs, psi, ZERO3)
                k = j
            bw, bv, ww = (*beta[j], w2[j]) if j == k else down[j, k]
            rows[i][j] = defs.let(dot(fn, bw) + dot(ff, bv) + dot(psi, ww))
    for j in range(n):
        if joints[j].parent < 0 and tops is None:
            continue
        sw, sv = joints[j].S
        fn, ff = forces[j]
        mc, hc, ic = composite[j]
        bw, bv = beta[j]
        iw, iv = spatial_inertia_apply(mc, hc, ic, bw, bv)
        b11, f = blocks[j]
        bb = matvec(b11, w2[j])
        fb = cross(f, w2[j])
        # Sⱼ ×* fⱼ = [sω × n + sv × f; sω × f]
        xn = [a + b for a, b in zip(cross(sw, fn), cross(sv, ff), strict=True)]
        xf = cross(sw, ff)
        dn = [defs.let(xn[k] + iw[k] + bb[k]) for k in range(3)]
        df = [defs.let(xf[k] + iv[k] - fb[k]) for k in range(3)]
        k = j
        for i, c in path_up(joints, j):
            if i >= meet:
                dn, df = joints[c].force_to_parent(defs, dn, df)
                k = i
                si, vi = joints[i].S
            else:
                si, vi = axes[i, k]
            rows[i][j] = defs.let(dot(si, dn) + dot(vi, df))
        if tops is not None:
            tops[j] = (k, (dn, df))
    return rows


def velocity_rows(model: DynamicsModel, defs: Definitions) -> list[list[sp.Expr]]:
    """∂τ/∂q̇ = 2C + diag(∂τ_f/∂q̇) (n lists of n), C the model's Christoffel matrix."""
    n = model.robot.dof
    rows = [[defs.let(2 * model.C[i, j]) for j in range(n)] for i in range(n)]
    if model.robot.has_friction:
        tau_f = friction_torque(model.robot, model.qd)
        for i in range(n):
            slope = drop_dirac(sp.diff(tau_f[i], model.qd[i]))
            if slope != 0:
                rows[i][i] = defs.let(rows[i][i] + slope)
    return rows


def recursion_rows(model: DynamicsModel, prefix: str = "dr"):
    """(rows, definitions): rows[i] = [∂τᵢ/∂q, ∂τᵢ/∂q̇] (2n entries, as
    :func:`codegen.derivatives.reverse_adjoints` returns), definitions to follow the
    model's."""
    defs = seeded_definitions(model, prefix)
    dq = position_rows(model, defs)
    dqd = velocity_rows(model, defs)
    return [dq[i] + dqd[i] for i in range(model.robot.dof)], defs.definitions
