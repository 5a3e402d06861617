"""The same dynamics in recursive form, for generated code with few operations.

:mod:`codegen.kane` is the paper's derivation and the reference; this module
derives the identical M, G, h and τ (tests check the two agree) by the recursive
algorithms whose operation count grows linearly (τ, G) or quadratically (M) in
the joints, in joint frames that keep the sparsity of the robot's axes:

- Joint frame i sits on joint i's axis (at its point; a prismatic joint's frame
  at its parent's origin) with the base orientation at home, so an axis along x,
  y or z stays a unit vector and its rotation has four non-trivial entries.
  Frame i is frame i−1 moved by Trans(rᵢ) Rot(ωᵢ, qᵢ) (revolute) or
  Trans(rᵢ + dᵢqᵢ) (prismatic), rᵢ = oᵢ − oᵢ₋₁.
- Spatial vectors in [ω; v] order at the frame origin; joint motion subspace
  Sᵢ = [ωᵢ; 0] or [0; dᵢ]; link inertia as (m, h = m c, I_o) about the origin.
- τ, h: recursive Newton-Euler with the forward pass in classical vectors (Luh,
  Walker & Paul 1980): ωᵢ = Eᵢωᵢ₋₁ + zᵢq̇ᵢ, ω̇ᵢ = Eᵢω̇ᵢ₋₁ + zᵢq̈ᵢ + Eᵢωᵢ₋₁ × zᵢq̇ᵢ and the
  origin's acceleration aᵢ = Eᵢ(aᵢ₋₁ + ω̇ᵢ₋₁ × pᵢ + ωᵢ₋₁ × (ωᵢ₋₁ × pᵢ)) with a₀ = −g
  (no linear velocity: fewer operations than the spatial aᵢ = Xᵢaᵢ₋₁ + Sᵢq̈ᵢ + vᵢ × Sᵢq̇ᵢ,
  which needs vᵢ); fᵢ = 𝓘ᵢaᵢ + vᵢ ×* 𝓘ᵢvᵢ as Newton-Euler at the COM
  (:func:`_body_force`); backward τᵢ = Sᵢᵀfᵢ, fᵢ₋₁ += Xᵢᵀ fᵢ (Featherstone, RBDA §5.3).
- M: composite rigid bodies (RBDA §6.2): 𝓘ᶜᵢ = 𝓘ᵢ + Xᵢ₊₁ᵀ 𝓘ᶜᵢ₊₁ Xᵢ₊₁ in the
  10-parameter form, Mᵢᵢ = Sᵢᵀ𝓘ᶜᵢSᵢ, Mⱼᵢ = Sⱼᵀ (X…ᵀ 𝓘ᶜᵢSᵢ) for ancestors j.
- G: Gᵢ = −Sᵢᵀ [hᶜᵢ × gᵢ; mᶜᵢ gᵢ] with the composite mass mᶜ and first moment hᶜ.

Kinematic trees (RBDA ch. 4): "i − 1" is the parent λ(i) in the forward passes, the
backward passes add into λ(i), composites sum over the children, and M's and C's
entries are those of pairs on one path to the base (ancestor and descendant): an entry
between joints on different branches is a structural zero, never computed. The
meeting frame of the far entries is the chains' (a tree meets in the ancestor).
"""

from __future__ import annotations

from types import MappingProxyType

import sympy as sp

from codegen.frames import JointFrame, Vector, cross, dot, joint_frames, matvec, transpose
from codegen.lie import hat
from codegen.model import Definitions, DynamicsModel, Stopwatch
from codegen.robot import Robot
from codegen.symbols import joint_symbols, sincos, trig_definitions

Matrix = sp.ImmutableMatrix
_cross, _dot, _matvec, _transpose = cross, dot, matvec, transpose


def spatial_inertia_apply(m, h: Vector, inertia, w: Vector, v: Vector):
    """𝓘 [ω; v] = [I_o ω + h × v; m v − h × ω]."""
    hv, hw = _cross(h, v), _cross(h, w)
    iw = _matvec(inertia, w)
    return [iw[k] + hv[k] for k in range(3)], [m * v[k] - hw[k] for k in range(3)]


def _body_force(defs: Definitions, m, c: Vector, inertia_c, w, aw, acc):
    """𝓘a + v ×* 𝓘v about the frame origin, by Newton-Euler at the COM: f = m a_c with
    the COM's acceleration a_c = a_o + ω̇ × c + ω × (ω × c) (a_o the origin's classical
    acceleration), n = I_c ω̇ + ω × (I_c ω) + c × f, I_c about the COM in frame axes.
    """
    ac, wc = _cross(aw, c), [defs.let(x) for x in _cross(w, c)]
    wwc = _cross(w, wc)
    acc = [defs.let(acc[k] + ac[k] + wwc[k]) for k in range(3)]
    f = [defs.let(m * x) for x in acc]
    iw = [defs.let(x) for x in _matvec(inertia_c, w)]
    ia = _matvec(inertia_c, aw)
    gyro, cf = _cross(w, iw), _cross(c, f)
    return [defs.let(ia[k] + gyro[k] + cf[k]) for k in range(3)], f


def ancestors(joints: list[JointFrame], i: int) -> list[int]:
    """λ(i), λ(λ(i)), … down to the base (nearest first; i − 1, …, 0 on a chain)."""
    out, j = [], joints[i].parent
    while j >= 0:
        out.append(j)
        j = joints[j].parent
    return out


def children(joints: list[JointFrame], i: int) -> list[int]:
    """The joints whose parent is i, in order (i + 1 alone on a chain)."""
    return [c for c, joint in enumerate(joints) if joint.parent == i]


def is_chain(joints: list[JointFrame]) -> bool:
    """Whether every joint's parent is the previous one."""
    return all(joint.parent == i - 1 for i, joint in enumerate(joints))


def path_up(joints: list[JointFrame], j: int) -> list[tuple[int, int]]:
    """(ancestor i, the joint c after it on the path to j) from λ(j) down to the base:
    the transports X*ᵢ←c of a force carried from frame j to the base."""
    out, c = [], j
    for i in ancestors(joints, j):
        out.append((i, c))
        c = i
    return out


def motions(defs: Definitions, joints: list[JointFrame], qd,
            base: tuple[Vector, Vector] | None = None
            ) -> list[tuple[tuple[Vector, Vector], tuple[Vector, Vector]]]:
    """Per joint i, (the parent's velocity Xᵢvλ₍ᵢ₎ in frame i, the body velocity
    vᵢ = Xᵢvλ₍ᵢ₎ + Sᵢq̇ᵢ), in joint frames (the RNEA's forward pass); ``base`` the base's
    body twist (ω, v) (a floating base; zero by default)."""
    zero = [sp.S.Zero] * 3
    base = base or (zero, zero)
    out = []
    for i, joint in enumerate(joints):
        sw, sv = joint.S
        w, v = out[joint.parent][1] if joint.parent >= 0 else base
        parent = joint.motion_to_child(defs, w, v)
        w = [defs.let(parent[0][k] + sw[k] * qd[i]) for k in range(3)]
        v = [defs.let(parent[1][k] + sv[k] * qd[i]) for k in range(3)]
        out.append((parent, (w, v)))
    return out


def velocities(defs: Definitions, joints: list[JointFrame], qd,
               base: tuple[Vector, Vector] | None = None) -> list[tuple[Vector, Vector]]:
    """Body velocities vᵢ = Xᵢ vᵢ₋₁ + Sᵢ q̇ᵢ in joint frames (the RNEA's forward pass)."""
    return [body for _, body in motions(defs, joints, qd, base)]


def _motion_cross(w: Vector, v: Vector, sw: Vector, sv: Vector) -> tuple[Vector, Vector]:
    """[ω; v] × [ω₂; v₂] = [ω × ω₂; ω × v₂ + v × ω₂]."""
    a, b, c = _cross(w, sw), _cross(w, sv), _cross(v, sw)
    return a, [b[k] + c[k] for k in range(3)]


def _skew_part(n: Vector):
    """½ n̂."""
    return [[0, -n[2] / 2, n[1] / 2], [n[2] / 2, 0, -n[0] / 2], [-n[1] / 2, n[0] / 2, 0]]


def _axis_rate(defs: Definitions, vel, s) -> tuple[Vector, Vector]:
    """Ṡ = v × S of a joint axis S in its frame, v the body's velocity there."""
    dw, dv = _motion_cross(*vel, *s)
    return [defs.let(x) for x in dw], [defs.let(x) for x in dv]


def christoffel_blocks(defs: Definitions, joints, links, vel) -> list:
    """Bᶜᵢ = Σ_{k≥i} X*ᵢ←ₖ Bₖ(vₖ) Xₖ←ᵢ per joint as (B₁₁, f), B = [[B₁₁, 0], [−f̂, 0]]
    (:func:`christoffel`'s composite, built from the tip down)."""
    n = len(joints)
    blocks: list = [None] * n
    for i in reversed(range(n)):
        blocks[i] = composite_block(defs, joints, links[i], vel[i], blocks,
                                    children(joints, i))
    return blocks


def composite_block(defs: Definitions, joints, link, vel, blocks, kids) -> tuple:
    """Bᶜ = B(v) + Σ_c X*ᵀ Bᶜ_c X of one body (``link`` (m, h, I_o) moving at ``vel``)
    and its children ``kids`` (their blocks in ``blocks``), as (B₁₁, f)."""
    m, h, inertia = link
    w, u = vel
    ang, lin = spatial_inertia_apply(m, h, inertia, w, u)
    wi = Matrix(hat(Matrix(w))) * Matrix(inertia)
    uh = Matrix(hat(Matrix(u))) * Matrix(hat(Matrix(h)))
    half_n = _skew_part(ang)
    b11 = [[defs.let((wi[a, b] + wi[b, a] - uh[a, b] - uh[b, a]) / 2 - half_n[a][b])
            for b in range(3)] for a in range(3)]
    f = [defs.let(x) for x in lin]
    for child in kids:
        joint = joints[child]
        cb11, cf = blocks[child]
        if any(x != 0 for x in joint.t):  # the shift after the rotation, child side
            tf = Matrix(hat(Matrix(joint.t))) * Matrix(hat(Matrix(cf)))
            cb11 = [[defs.let(cb11[a][b] - tf[a, b]) for b in range(3)] for a in range(3)]
        f_parent = joint.to_parent(defs, cf)
        rotated = Matrix(joint.matrix_to_parent(defs, cb11, symmetric=False))
        rf = Matrix(hat(Matrix(joint.r))) * Matrix(hat(Matrix(f_parent)))
        b11 = [[defs.let(b11[a][b] + rotated[a, b] - rf[a, b]) for b in range(3)]
               for a in range(3)]
        f = [defs.let(f[k] + f_parent[k]) for k in range(3)]
    return b11, f


def christoffel(defs: Definitions, joints, links, composite, vel, meet: int | None = None,
                tops: dict | None = None, blocks: list | None = None
                ) -> list[list[sp.Expr]]:
    """The Christoffel matrix by composite bodies (Echeandia & Wensing 2021's factorization).

    C = Σₖ Jₖᵀ (𝓘ₖ J̇ₖ + Bₖ Jₖ) with Bₖ = ½[(vₖ×*)𝓘ₖ − 𝓘ₖ(vₖ×) + (𝓘ₖvₖ)×̄*] is the
    Christoffel matrix. In [ω; v] blocks B = [[B₁₁, 0], [−f̂, 0]] with f the linear
    momentum and B₁₁ = ½(ω̂Ī − Īω̂ − ûĥ − ĥû − n̂), n the angular momentum; the
    composite Bᶜᵢ = Σ_{k≥i} Bₖ keeps that form under a change of frame
    (B₁₁ ← EᵀB₁₁E − r̂ hat(Eᵀf), f ← Eᵀf). With Ṡⱼ = vⱼ × Sⱼ:
    C_ij = Sᵢ·(𝓘ᶜⱼṠⱼ + BᶜⱼSⱼ) for i < j and C_ij = Ṡⱼ·(𝓘ᶜᵢSᵢ) + Sⱼ·(BᶜᵢᵀSᵢ) for i ≥ j,
    the force-like vectors carried up the chain to frame min(i, j), or, for i < ``meet``,
    met by Sᵢ and Ṡᵢ carried down to frame min(j, meet) (as M's far entries,
    :func:`mass_matrix`; three force-like vectors against two motions: ``meet`` =
    (n − 1) // 2 for n > 4, general7 C 3235 → 2907, panda 1948 → 1908).

    ``tops`` (a floating base, ``meet`` = 0) receives per column j its (Fⱼ, Gⱼ, Hⱼ)
    carried up to the frame of its root joint; ``blocks`` are :func:`christoffel_blocks`
    when the caller has them.
    """
    n = len(joints)
    blocks = christoffel_blocks(defs, joints, links, vel) if blocks is None else blocks

    # Axis i < meet and its rate Ṡᵢ carried down to each frame up to ``meet`` (as in
    # :func:`mass_matrix`: Sᵢᵀ X*ᵢ←ⱼ F = (Xₖ←ᵢSᵢ)·(X*ₖ←ⱼ F) for i ≤ k ≤ j).
    meet = meeting_frame(joints) if meet is None else meet
    axes = {}
    for i in range(meet):
        sw, sv = joints[i].S
        dw, dv = _axis_rate(defs, vel[i], joints[i].S)
        for k in range(i + 1, meet + 1):
            sw, sv = joints[k].motion_to_child(defs, sw, sv)
            dw, dv = joints[k].motion_to_child(defs, dw, dv)
            axes[i, k] = (sw, sv, dw, dv)
    coriolis = [[sp.S.Zero] * n for _ in range(n)]
    for j in range(n):
        sw, sv = joints[j].S
        dw, dv = _axis_rate(defs, vel[j], joints[j].S)
        mc, hc, ic = composite[j]
        b11, f = blocks[j]
        # F_j = 𝓘ᶜⱼ Ṡⱼ + Bᶜⱼ Sⱼ, carried up to each ancestor i < j.
        fa, fl = spatial_inertia_apply(mc, hc, ic, dw, dv)
        bs = _matvec(b11, sw)
        fs = _cross(f, sw)
        fn = [defs.let(fa[k] + bs[k]) for k in range(3)]
        ff = [defs.let(fl[k] - fs[k]) for k in range(3)]
        # G_j = 𝓘ᶜⱼ Sⱼ and H_j = Bᶜⱼᵀ Sⱼ (a pure moment), carried up to each ancestor (and
        # paired at j).
        ga, gl = spatial_inertia_apply(mc, hc, ic, sw, sv)
        ga, gl = [defs.let(x) for x in ga], [defs.let(x) for x in gl]
        ha = [defs.let(x) for x in (
            [a + b for a, b in zip(_matvec(_transpose(b11), sw), _cross(f, sv), strict=True)])]
        coriolis[j][j] = defs.let(_dot(dw, ga) + _dot(dv, gl) + _dot(sw, ha))
        k = j
        for i, c in path_up(joints, j):
            if i >= meet:
                joint = joints[c]
                fn, ff = joint.force_to_parent(defs, fn, ff)
                ga, gl = joint.force_to_parent(defs, ga, gl)
                ha, _ = joint.force_to_parent(defs, ha, [sp.S.Zero] * 3)
                k = i
                swi, svi = joints[i].S
                dwi, dvi = _axis_rate(defs, vel[i], joints[i].S)
            else:
                swi, svi, dwi, dvi = axes[i, k]
            coriolis[i][j] = defs.let(_dot(swi, fn) + _dot(svi, ff))
            coriolis[j][i] = defs.let(_dot(dwi, ga) + _dot(dvi, gl) + _dot(swi, ha))
        if tops is not None:
            tops[j] = (k, (fn, ff), (ga, gl), ha)
    return coriolis


def composite_inertias(defs: Definitions, joints: list[JointFrame], links) -> list:
    """Composite bodies (mᶜ, hᶜ, I_oᶜ) in each joint frame: 𝓘ᶜᵢ = 𝓘ᵢ + Σ_c X_cᵀ 𝓘ᶜ_c X_c
    over the children c of i (i + 1 on a chain)."""
    n = len(joints)
    composite = [None] * n
    for i in reversed(range(n)):
        m, h, inertia = links[i]
        for child in children(joints, i):
            mc, hc, ic = joints[child].inertia_to_parent(defs, *composite[child])
            m = m + mc
            h = [h[k] + hc[k] for k in range(3)]
            inertia = [[inertia[a][b] + ic[a][b] for b in range(3)] for a in range(3)]
        composite[i] = (defs.let(m), [defs.let(x) for x in h],
                        [[defs.let(x) for x in row] for row in inertia])
    return composite


def meeting_frame(joints: list[JointFrame]) -> int:
    """The frame where M's, C's and ∂τ/∂q's far entries meet (:func:`mass_matrix`,
    :func:`christoffel`, :mod:`codegen.derivative_recursion`, which shares C's
    transports): 0 (every column up to its ancestor) on a tree or for n ≤ 4 joints, else
    (n − 1) // 2. The
    operations' model (a force step ≈ 32 operations, a dot 11) is flat between 2n // 5
    and (n − 1) // 2 (general7 M 882 and 881 operations with frame 2 and 3); the later
    frame has fewer transports in sequence and more independent dots, and its M ran
    3-6 % faster (A/B, docs/operation_counts.md)."""
    n = len(joints)
    return 0 if n <= 4 or not is_chain(joints) else (n - 1) // 2


def meeting_axes(defs: Definitions, joints: list[JointFrame], meet: int) -> dict:
    """Sⱼ carried down to frames j+1 … ``meet`` for j < ``meet``: {(j, k): (ω, v) in frame k}.

    They depend on the joint angles only, so :func:`derive` defines them before the
    composite inertias (the definitions' order is the emitted C's): the CPU can run them
    while the composite recursion, M's critical path, waits on its own products.
    """
    axes = {}
    for j in range(meet):
        w, v = joints[j].S
        for k in range(j + 1, meet + 1):
            w, v = joints[k].motion_to_child(defs, w, v)
            axes[j, k] = (w, v)
    return axes


def mass_matrix(defs: Definitions, joints: list[JointFrame], composite, meet: int,
                tops: dict | None = None) -> list[list[sp.Expr]]:
    """M by composite bodies, its far entries met in frame ``meet``.

    Mᵢⱼ = Sⱼᵀ X*ⱼ←ᵢ Fᵢ with Fᵢ = 𝓘ᶜᵢSᵢ, and X*ⱼ←ᵢ = X*ⱼ←ₖ X*ₖ←ᵢ with X*ⱼ←ₖ = Xₖ←ⱼᵀ, so
    Mᵢⱼ = (Xₖ←ⱼ Sⱼ) · (X*ₖ←ᵢ Fᵢ) for any frame k between j and i: the motion of axis j
    carried down to frame k dotted with the force of column i carried up to it. With
    k = min(i, max(j, meet)), Fᵢ goes up to frame min(i, meet) only (read as Sⱼᵀ fⱼ on
    the way for j ≥ meet) and axis j < meet down to frame meet: the transports are split
    between the two ends instead of every column going up to the base (``meet`` = 0).

    The order of the definitions is the emitted C's: the columns start from the tip
    (column i needs composite i only, the tip's first) and are carried joint-major, every
    column through joint j + 1 before any through joint j, tip columns first, so that
    each joint's statements are independent of each other (same operations as one column
    after another; general7 M 0.87, panda_calibrated 0.85 and panda 0.95 of that order's
    time, docs/operation_counts.md).

    ``tops`` (a floating base, ``meet`` = 0) receives per column i the force Fᵢ carried
    up to the frame of its root joint, as (that joint, (n, f)).
    """
    n = len(joints)
    axes = meeting_axes(defs, joints, meet)
    mass = [[sp.S.Zero] * n for _ in range(n)]
    forces = {}
    paths = {}
    for i in reversed(range(n)):  # from the tip: column i needs composite i only
        w, v = joints[i].S
        fn, ff = spatial_inertia_apply(*composite[i], w, v)
        forces[i] = ([defs.let(x) for x in fn], [defs.let(x) for x in ff])
        mass[i][i] = defs.let(_dot(w, forces[i][0]) + _dot(v, forces[i][1]))
        paths[i] = dict(path_up(joints, i))   # ancestor j → the joint after it towards i
    # joint-major: every column through joint j's child together, from the tip; a column
    # i meets only its ancestors j (other entries are structural zeros)
    for j in reversed(range(n - 1)):
        for i in reversed(range(j + 1, n)):
            if j not in paths[i]:
                continue
            fn, ff = forces[i]
            if j >= meet:
                fn, ff = joints[paths[i][j]].force_to_parent(defs, fn, ff)
                forces[i] = (fn, ff)
                wj, vj = joints[j].S
            else:
                wj, vj = axes[j, min(i, meet)]
            mass[i][j] = mass[j][i] = defs.let(_dot(wj, fn) + _dot(vj, ff))
    if tops is not None:
        for i in range(n):
            tops[i] = ((ancestors(joints, i) or [i])[-1], forces[i])
    return mass


def rnea_forward(defs: Definitions, robot: Robot, joints: list[JointFrame], links, centres,
                 qd, qdd, base: tuple | None = None
                 ) -> tuple[list[tuple[Vector, Vector]], list[tuple[Vector, Vector]]]:
    """The RNEA's forward pass in classical form (Luh, Walker & Paul 1980): ω, ω̇ and the
    origin's acceleration a (no linear velocity), a₀ = −g.

    ``base`` is the base's (ω, ω̇, a − g) in its frame (a floating base; a fixed one's
    (0, 0, −g) by default). Returns per joint i (ω̇ᵢ₋₁ in frame i, the origin's
    classical acceleration aᵢ before joint i's own terms) and the body force (n, f) of
    link i about its origin.
    """
    if base is None:
        base = ([sp.S.Zero] * 3, [sp.S.Zero] * 3, [-x for x in robot.gravity])
    states, parents, forces = [], [], []
    for i, joint in enumerate(joints):
        sw, sv = joint.S
        w, aw, acc = states[joint.parent] if joint.parent >= 0 else base
        acc = joint.origin_acceleration(defs, w, aw, acc)
        wp, awp = joint.to_child(defs, w), joint.to_child(defs, aw)
        parents.append((awp, acc))
        w = [defs.let(wp[k] + sw[k] * qd[i]) for k in range(3)]
        cw, cv = _cross(wp, sw), _cross(wp, sv)
        aw = [defs.let(awp[k] + sw[k] * qdd[i] + cw[k] * qd[i]) for k in range(3)]
        if any(x != 0 for x in sv):  # prismatic: a_o += d q̈ + 2 ω × d q̇
            acc = [defs.let(acc[k] + sv[k] * qdd[i] + 2 * cv[k] * qd[i]) for k in range(3)]
        states.append((w, aw, acc))
        forces.append(_body_force(defs, links[i][0], *centres[i], w, aw, acc))
    return parents, forces


def rnea_backward(defs: Definitions, joints: list[JointFrame], forces
                  ) -> tuple[list[sp.Expr], list[tuple[Vector, Vector]]]:
    """The RNEA's backward pass: fλ₍ᵢ₎ += Xᵢᵀfᵢ from the tip, τᵢ = Sᵢᵀfᵢ.

    Returns τ and the forces fᵢ across the joints (each in its joint's frame).
    """
    n = len(joints)
    forces = list(forces)
    tau = [sp.S.Zero] * n
    for i in reversed(range(n)):
        fn, ff = forces[i]
        sw, sv = joints[i].S
        tau[i] = defs.let(_dot(sw, fn) + _dot(sv, ff))
        if (parent := joints[i].parent) >= 0:
            pn, pf = joints[i].force_to_parent(defs, fn, ff)
            on, of = forces[parent]
            forces[parent] = ([defs.let(on[k] + pn[k]) for k in range(3)],
                             [defs.let(of[k] + pf[k]) for k in range(3)])
    return tau, forces


def derive(robot: Robot) -> DynamicsModel:
    """M, C, G, h and τ of ``robot`` by the recursive algorithms.

    Returns the same container as :func:`codegen.kane.derive`, with the same input
    symbols, so backends and tests treat both alike. A floating robot's dynamics are
    :func:`codegen.floating_base.derive`'s (:func:`codegen.dynamics.derive` picks).
    """
    if robot.floating:
        raise ValueError(f"{robot.name} has a floating base: codegen.dynamics.derive (or "
                         "codegen.floating_base.derive) derives it")
    watch = Stopwatch()
    lap = watch.lap
    robot = robot.resolved()
    n = robot.dof
    q, qd, qdd = joint_symbols(n)
    defs = Definitions(prefix="r")
    trig = trig_definitions(robot, q)

    symbols = {i: sincos(i) for i, joint in enumerate(robot.joints) if joint.kind.trigonometric}
    joints, links, centres = joint_frames(robot, q, symbols, defs)
    lap("joint frames")

    # Axis-aligned frames (one sparse factor, no shift after it) transport cheaply: there
    # the dots cost what they save (panda M 497 → 487 operations but 3 % slower).
    general = any(len(j.rotations) > 1 or any(x != 0 for x in j.t) for j in joints)
    meet = meeting_frame(joints) if general else 0
    meeting_axes(defs, joints, meet)
    composite = composite_inertias(defs, joints, links)
    lap("composite inertias")
    mass = mass_matrix(defs, joints, composite, meet)
    lap("mass matrix")

    gravity_in_frame = []
    for i in range(n):
        parent = joints[i].parent
        g = gravity_in_frame[parent] if parent >= 0 else list(robot.gravity)
        gravity_in_frame.append(joints[i].to_child(defs, g))
    gravity = []
    for i in range(n):
        mc, hc, _ = composite[i]
        w, v = joints[i].S
        g = gravity_in_frame[i]
        gravity.append(defs.let(-(_dot(w, _cross(hc, g)) + mc * _dot(v, g))))
    lap("gravity")

    def rnea(accelerations) -> list[sp.Expr]:
        _, forces = rnea_forward(defs, robot, joints, links, centres, qd, accelerations)
        return rnea_backward(defs, joints, forces)[0]

    h = rnea([sp.S.Zero] * n)
    lap("nonlinear effects")
    tau = rnea(list(qdd))
    lap("inverse dynamics")
    coriolis = christoffel(defs, joints, links, composite, velocities(defs, joints, qd))
    lap("christoffel")

    return DynamicsModel(
        robot=robot,
        q=q,
        qd=qd,
        qdd=qdd,
        params=tuple(p.symbol for p in robot.runtime_parameters),
        definitions=tuple(trig + defs.definitions),
        M=Matrix(mass),
        C=Matrix(coriolis),
        G=Matrix(gravity),
        h=Matrix(h),
        tau=Matrix(tau),
        timings=MappingProxyType(watch.seconds),
    )
