"""The joint-torque regressor: τ = Y(q, q̇, q̈) π, linear in the standard parameters π.

Parameter vector π (its order is the column order of Y)
------------------------------------------------------
Per link i = 1..n, ten inertial parameters (:data:`LINK_PARAMETERS`)::

    m, m c_x, m c_y, m c_z, I_xx, I_xy, I_xz, I_yy, I_yz, I_zz

in the *link frame* of link i: fixed to link i, its axes parallel to the base frame's
at home (q = 0), its origin on joint i: the joint's point for a revolute joint; for a
prismatic joint the origin of link i−1's frame (the base origin for the first joint).
c is the COM in that frame and I the inertia about the frame's origin,
I = I_c + m (|c|² 1 − c cᵀ), so τ is linear in π. Then, per joint, the drive terms
the description has (:func:`joint_term_columns`): ``Fv, Fc, off`` (viscous, Coulomb,
offset; the Coulomb column is sgn(q̇ᵢ) or tanh(q̇ᵢ/ε) as the joint's law says) for
every joint with a friction law, ``Ia`` (armature, column q̈ᵢ) for every joint whose
armature is not 0. :func:`parameter_names` gives the names (``<link>.m`` ...).

Floating base (:attr:`codegen.robot.Robot.floating`): Y is nv × P, nv = n + 6, its rows
the free-flyer's [f; n] (the wrench on the base in the base frame) then the joints'; the
inputs are q (nq = n + 7: [p; x, y, z, w; joints]), v and v̇ in Pinocchio's free-flyer
order ([v_b; ω_b; q̇], base frame; :mod:`codegen.joints.free_flyer`). π starts with the
base link's ten, in the *base frame* (its origin and axes, I about the base origin), so
P = 10 (n + 1) + the drive terms; the links' frames are as above, the base frame being
the one their axes are parallel to at home. The base's motion enters every link's: the
forward pass starts from (ω_b, ω̇_b, a_b − g_b) with a_b = v̇_b + ω_b × v_b and
g_b = Rᵀ g, R the rotation of the normalised quaternion (as
:mod:`codegen.floating_base`); the base rows carry Sₘ = eₘ down to every link.
Pinocchio's free-flyer model (``JointModelFreeFlyer`` as root, the base link's inertia on
it) has the base's ten first as well, in the same frame: its block of T is the
reordering alone.

Pinocchio (``computeJointTorqueRegressor``, ``Inertia.toDynamicParameters``) orders the
ten as (m, m c, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) about the origin of *its joint
frame*. With :mod:`sim.pinocchio_model`'s frames (same origin as the link frame, axes
O: z along the joint axis) π_pin = T π with m' = m, h' = Oᵀh, I' = Oᵀ I O, then the
reordering; :func:`pinocchio_map` gives T (Y = Y_pin T for the rigid part).

Derivation (choice by operation count)
--------------------------------------
In link j's frame the body wrench is f_j = A(ω, ω̇, a_c) π_j with a_c = a_v + ω × v the
classical acceleration of the origin: n = I ω̇ + ω × I ω + h × a_c,
f = m a_c + ω̇ × h + ω × (ω × h). Then Y[i, j] = (ʲXᵢ Sᵢ)ᵀ A_j for i ≤ j (0 for i > j):
the motion axis of joint i carried down to frame j (a column of link j's body
Jacobian) dotted with A's ten columns. Carrying one 6-vector per pair (i, j) costs far
fewer operations than differentiating the RNEA's backward pass, which carries the
6 × 10 matrix A_j up to every ancestor. With s = (u, w) = ʲXᵢSᵢ and p = u × ω:
Y_m = w·a_c, Y_h = a_c × u + w × ω̇ + (w × ω) × ω, Y_I(ab) = u_a ω̇_b + u_b ω̇_a + p_a ω_b
+ p_b ω_a (halved on the diagonal). The forward pass is the recursive inverse dynamics'
classical one (ω, ω̇ and the origin's acceleration a_o, no linear velocity; 1601 → 1497
operations for the panda's base regressor against the spatial form's a_v + ω × v), in the
derivation's joint frames (:mod:`codegen.frames`), moved into the link frames by constant
transforms.

Passivity regressor (fixed base)
--------------------------------
:func:`derive_passivity_regressor` gives Y_r(q, q̇, q̇_r, q̈_r) π = M q̈_r + C(q, q̇) q̇_r + G
+ τ_f(q̇), C the Christoffel matrix (:mod:`codegen.passivity`'s ``passivity_torque``), with
the same π and columns. Its body wrench is 𝓘 α + B(v) v_r, with ω_r the angular part of
v_r and α the spatial acceleration of :mod:`codegen.passivity`; about the link frame's
origin, with a = α_v + ω_r × v (v the origin's velocity) and Σ = ½ tr(I) 1 − I,

    f = m a + α_ω × h + ω_r × (ω × h),    n = I α_ω − ω × (Σ ω_r) + h × a

(at the COM, I_c and Σ_c, the terms quadratic in c cancel: Σ_o = Σ_c + m c cᵀ), which at
ω_r = ω, α_ω = ω̇ is the body wrench above. So A_j keeps its form, a_c ← a,
B: I α_ω + ω × (I ω_r) − ½ tr(I) ω × ω_r, N = ω_r ωᵀ − (ω·ω_r) 1 − [α_ω×], and the pairs
(i, j) cost what Y's do. The forward pass adds ω_r (one rotation per joint) and carries
a without v: a ← a + α_ω × r + ω_r × (ω × r) across a rigid offset r, unchanged across a
revolute joint, a += d q̈_r + (ω × d) q̇_r + (ω_r × d) q̇ across a prismatic one, with
α_ω += S q̈_r + (ω × S) q̇_r. The drive-term columns are the actual q̇'s friction and the
armature's q̈_r. The base parameters of Y are Y_r's too (τ_r depends on π through M and G
alone), so Y_r1 takes ``base_regressor``'s columns. A floating base has none (neither
has ``passivity_torque``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from codegen.frames import cross, dot, joint_frames
from codegen.joints import free_flyer as ff
from codegen.model import Definitions
from codegen.robot import Robot
from codegen.symbols import joint_symbols, sincos, trig_definitions, vector

Matrix = sp.ImmutableMatrix

#: The ten inertial parameters of a link, in π's order.
LINK_PARAMETERS = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
#: (a, b) inertia indices of LINK_PARAMETERS[4:].
_INERTIA_INDEX = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))
#: Drive-term columns of a joint with friction, then the armature column.
FRICTION_PARAMETERS = ("Fv", "Fc", "off")
ARMATURE_PARAMETER = "Ia"


def joint_term_columns(robot: Robot) -> list[tuple[int, str]]:
    """(joint index, term) of the drive-term columns, in π's order after the links."""
    out = []
    for i, joint in enumerate(robot.joints):
        if joint.friction is not None:
            out.extend((i, t) for t in FRICTION_PARAMETERS)
        if sp.sympify(joint.armature) != 0:
            out.append((i, ARMATURE_PARAMETER))
    return out


def parameter_names(robot: Robot) -> tuple[str, ...]:
    """Names of π's entries: ``<link>.<param>`` (a floating base's link first) then
    ``<joint>.<term>``."""
    links = ([robot.base] if robot.floating else []) + [j.link for j in robot.joints]
    names = [f"{link.name}.{p}" for link in links for p in LINK_PARAMETERS]
    names += [f"{robot.joints[i].name}.{t}" for i, t in joint_term_columns(robot)]
    return tuple(names)


def link_origins(robot: Robot) -> list[Matrix]:
    """The link frames' origins at home in base coordinates (their axes are the base's)."""
    origins, previous = [], Matrix([0, 0, 0])
    for joint in robot.joints:
        origin = joint.point if joint.kind.has_point else previous
        origins.append(Matrix(origin))
        previous = origin
    return origins


def link_parameters(mass, com, inertia_c) -> list[sp.Expr]:
    """(m, m c, I_o) in π's order from the mass, the COM c (in the frame, from its origin)
    and the inertia about the COM in the frame's axes."""
    c = list(com)
    cc = sum((x * x for x in c), sp.S.Zero)
    io = [[inertia_c[a, b] + mass * ((cc if a == b else 0) - c[a] * c[b]) for b in range(3)]
          for a in range(3)]
    return [mass, *(mass * x for x in c), *(io[a][b] for a, b in _INERTIA_INDEX)]


def standard_parameters(robot: Robot) -> tuple[sp.Expr, ...]:
    """π of ``robot``: numbers, or expressions of its runtime parameters."""
    robot = robot.resolved()
    out: list[sp.Expr] = []
    if robot.floating:   # the base link in the base frame (its origin, its axes)
        base = robot.base
        out.extend(link_parameters(base.mass, base.com,
                                   base.rotation * base.inertia * base.rotation.T))
    for joint, origin in zip(robot.joints, link_origins(robot), strict=True):
        link = joint.link
        inertia = link.rotation * link.inertia * link.rotation.T
        out.extend(link_parameters(link.mass, link.com - origin, inertia))
    for i, term in joint_term_columns(robot):
        joint = robot.joints[i]
        f = joint.friction
        out.append({"Fv": f.viscous if f else 0, "Fc": f.coulomb if f else 0,
                    "off": f.offset if f else 0, "Ia": joint.armature}[term])
    return tuple(sp.nsimplify(x) if sp.sympify(x).is_Rational else sp.sympify(x)
                 for x in (sp.expand(v) for v in out))


@dataclass(frozen=True)
class RegressorModel:
    """Y(q, q̇, q̈) as a straight-line program (read-only): ``definitions`` in dependency
    order, then ``Y`` (nv × P) in the inputs and the defined symbols (q of nq entries:
    a floating base's configuration, nq = n + 7, nv = n + 6)."""

    robot: Robot
    q: tuple[sp.Symbol, ...]
    qd: tuple[sp.Symbol, ...]
    qdd: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    Y: Matrix
    names: tuple[str, ...]
    qd_r: tuple[sp.Symbol, ...] = ()
    qdd_r: tuple[sp.Symbol, ...] = ()


def _home_poses(joints, defs: Definitions, q, first: int = 0) -> list[tuple[Matrix, Matrix]]:
    """(R, o) of each derivation frame at q = 0 in base coordinates (x_base = R x + o);
    ``q`` the joints' coordinates, from index ``first`` of the configuration."""
    values: dict = {s: sp.S.Zero for s in q}
    for i in range(len(q)):
        values.update(zip(sincos(first + i), (sp.S.Zero, sp.S.One), strict=True))
    for symbol, expr in defs.definitions:
        values[symbol] = sp.expand(expr.xreplace(values))

    def ev(x):
        return sp.expand(sp.sympify(x).xreplace(values))

    poses = []
    for joint in joints:
        rot, origin = poses[joint.parent] if joint.parent >= 0 else (Matrix(sp.eye(3)),
                                                                     Matrix([0, 0, 0]))
        e = Matrix(sp.eye(3))
        for factor in joint.rotations:   # parent → child coordinates
            e = Matrix([[ev(x) for x in row] for row in factor]) * e
        r = Matrix([ev(x) for x in joint.r])
        t = Matrix([ev(x) for x in joint.t])
        poses.append(((rot * e.T).applyfunc(sp.expand),
                      (origin + rot * (r + e.T * t)).applyfunc(sp.expand)))
    return poses


def _moment_matrix(defs: Definitions, w, dw, wr=None) -> list[list[sp.Expr]]:
    """B (3 × 6) with I ω̇ + ω × (I ω) = B (I_xx, I_xy, I_xz, I_yy, I_yz, I_zz); with ω_r
    (``wr``) the passivity form I α_ω − ω × (Σ ω_r), Σ = ½ tr(I) 1 − I, ``dw`` being α_ω."""
    mixed = wr is not None and wr is not w
    ww = cross(w, wr) if mixed else None
    out = []
    for a, b in _INERTIA_INDEX:
        unit = sp.zeros(3, 3)
        unit[a, b] = unit[b, a] = 1
        e = Matrix(unit)
        n = e * Matrix(dw) + Matrix(cross(w, list(e * Matrix(wr if mixed else w))))
        if mixed and a == b:   # − ½ tr(E) ω × ω_r
            n = n - Matrix(ww) / 2
        out.append(list(n))
    return [[defs.let(out[k][r]) for k in range(6)] for r in range(3)]


def _force_matrix(defs: Definitions, w, dw, wr=None) -> list[list[sp.Expr]]:
    """N = ω ωᵀ − |ω|² 1 − [ω̇×], the transpose of ∂(ω̇ × h + ω × (ω × h))/∂h; with ω_r
    (``wr``) N = ω_r ωᵀ − (ω·ω_r) 1 − [α_ω×], of α_ω × h + ω_r × (ω × h)."""
    wr = w if wr is None else wr
    ww = defs.let(dot(w, wr))
    skew = [[0, -dw[2], dw[1]], [dw[2], 0, -dw[0]], [-dw[1], dw[0], 0]]
    return [[defs.let(wr[r] * w[c] - (ww if r == c else 0) - skew[r][c]) for c in range(3)]
            for r in range(3)]


def _lets(defs: Definitions, xs) -> list:
    return [defs.let(x) for x in xs]


def _body_row(s, kinematics) -> list[sp.Expr]:
    """Link j's ten entries of a motion axis s = (u, w) = ʲXᵢSᵢ (at the link frame's
    origin, in its axes) against A_j = ``kinematics`` (a_c, B, N)."""
    u, wl = s
    ac, moment, force = kinematics
    au = cross(ac, u)
    h = [au[k] + sum((force[k][c] * wl[c] for c in range(3)), sp.S.Zero) for k in range(3)]
    inertia = [sum((moment[c][k] * u[c] for c in range(3)), sp.S.Zero) for k in range(6)]
    return [sp.expand(x) for x in (dot(wl, ac), *h, *inertia)]


def _base_axes() -> list[tuple[list, list]]:
    """The free-flyer's Sₘ = eₘ as (ω, v) parts in the base frame, in its [v; ω] order."""
    zero = [sp.S.Zero] * 3
    units = [[sp.S.One if k == a else sp.S.Zero for k in range(3)] for a in range(3)]
    return [(zero, e) for e in units] + [(e, zero) for e in units]


def derive_regressor(robot: Robot) -> RegressorModel:
    """The regressor of ``robot`` (see the module docstring for π and the method)."""
    return _derive(robot, passivity=False)


def derive_passivity_regressor(robot: Robot) -> RegressorModel:
    """The passivity regressor of a fixed-base ``robot``: Y(q, q̇, q̇_r, q̈_r) π =
    M q̈_r + C(q, q̇) q̇_r + G + τ_f(q̇), C the Christoffel matrix, with the columns of
    :func:`derive_regressor` (the module docstring's last section says how);
    its ``qdd`` are unused, ``qd_r`` and ``qdd_r`` the reference rates."""
    if robot.floating:
        raise ValueError(f"{robot.name}: the passivity regressor is a fixed base's only "
                         "(a floating base has passivity_torque, not its regressor yet)")
    return _derive(robot, passivity=True)


def _derive(robot: Robot, passivity: bool) -> RegressorModel:
    """Y of the joint torque, or with ``passivity`` of the Slotine–Li torque: one forward
    pass (ω, ω̇ or α_ω, a), then each joint's axis carried down its subtree."""
    robot = robot.resolved()
    n = robot.dof
    nb, first = (ff.NV, ff.NQ) if robot.floating else (0, 0)
    if robot.floating:
        q, qd, qdd = vector("q", robot.nq), vector("qd", robot.nv), vector("qdd", robot.nv)
    else:
        q, qd, qdd = joint_symbols(n)
    qj, qdj, qddj = q[first:], qd[nb:], qdd[nb:]
    qd_r, qdd_r = (vector("qd_r", n), vector("qdd_r", n)) if passivity else ((), ())
    # the rates the accelerations carry: q̇_r and q̈_r for the passivity torque, else q̇, q̈
    rate, accel = (qd_r, qdd_r) if passivity else (qdj, qddj)
    defs = Definitions(prefix="yr" if passivity else "y")
    trig = trig_definitions(robot, qj, first=first)
    symbols = {i: sincos(first + i) for i, j in enumerate(robot.joints) if j.kind.trigonometric}
    joints, _, _ = joint_frames(robot, qj, symbols, defs)
    poses = _home_poses(joints, defs, qj, first)
    origins = link_origins(robot)
    # Link frame j in frame j's coordinates: x_link = R x_frame, offset d (link coordinates).
    moves = [(rot, list(origin_link - origin)) for (rot, origin), origin_link
             in zip(poses, origins, strict=True)]

    def to_link(j, w, v):
        """A motion vector [ω; v] of frame j, at the link frame's origin in its axes."""
        rot, d = moves[j]
        w2 = _lets(defs, rot * Matrix(w))
        v2 = rot * Matrix(v)
        wd = cross(w2, d)
        return w2, _lets(defs, [v2[k] + wd[k] for k in range(3)])

    # Forward pass in the derivation's frames in classical form (as the recursive
    # inverse dynamics: ω, ω̇ and the origin's acceleration a_o, no linear velocity),
    # a₀ = −g; then a_c at the link frame's origin d: a_o + ω̇ × d + ω × (ω × d).
    # A floating base starts from its own motion in its frame: (ω_b, ω̇_b, a_b − g_b),
    # a_b = v̇_b + ω_b × v_b, g_b = Rᵀ g (:mod:`codegen.floating_base`'s RNEA).
    # The passivity regressor carries ω_r too, α_ω for ω̇ and a = α_v + ω_r × v for a_o.
    zero = [sp.S.Zero] * 3
    if robot.floating:
        rot_b = [[defs.let(x) for x in row] for row in ff.rotation(q[ff.QUATERNION])]
        g_base = [defs.let(x) for x in ff.gravity_in_base(rot_b, list(robot.gravity))]
        wb, vb = ff.twist(qd[:nb])
        dwb, dvb = list(qdd[ff.ANGULAR]), list(qdd[ff.LINEAR])
        wv = cross(wb, vb)
        base = (wb, wb, dwb, [defs.let(dvb[k] + wv[k] - g_base[k]) for k in range(3)])
        base_kin = (base[3], _moment_matrix(defs, wb, dwb), _force_matrix(defs, wb, dwb))
    else:
        base = (zero, zero, zero, [-x for x in robot.gravity])
    kin, states = [], []
    for i, joint in enumerate(joints):   # from the parent (λ(i) = i − 1 on a chain)
        sw, sv = joint.S
        w, wr, aw, acc = states[joint.parent] if joint.parent >= 0 else base
        acc = joint.origin_acceleration(defs, w, aw, acc, wr if passivity else None)
        wp, awp = joint.to_child(defs, w), joint.to_child(defs, aw)
        w = _lets(defs, [wp[k] + sw[k] * qdj[i] for k in range(3)])
        if passivity:
            wrp = joint.to_child(defs, wr)
            wr = _lets(defs, [wrp[k] + sw[k] * qd_r[i] for k in range(3)])
        else:
            wrp, wr = wp, w
        cw, cv = cross(wp, sw), cross(wp, sv)
        aw = _lets(defs, [awp[k] + sw[k] * accel[i] + cw[k] * rate[i] for k in range(3)])
        if any(x != 0 for x in sv) and passivity:   # a += d q̈_r + ω × d q̇_r + ω_r × d q̇
            crv = cross(wrp, sv)
            acc = _lets(defs, [acc[k] + sv[k] * accel[i] + cv[k] * rate[i] + crv[k] * qdj[i]
                               for k in range(3)])
        elif any(x != 0 for x in sv):  # prismatic: a_o += d q̈ + 2 ω × d q̇
            acc = _lets(defs, [acc[k] + sv[k] * qddj[i] + 2 * cv[k] * qdj[i]
                               for k in range(3)])
        states.append((w, wr, aw, acc))
        rot, d = moves[i]
        lw, law = _lets(defs, rot * Matrix(w)), _lets(defs, rot * Matrix(aw))
        lwr = _lets(defs, rot * Matrix(wr)) if passivity else lw
        la = list(rot * Matrix(acc))
        if any(x != 0 for x in d):
            ad, wwd = cross(law, d), cross(lwr, cross(lw, d))
            la = [la[k] + ad[k] + wwd[k] for k in range(3)]
        ac = _lets(defs, la)
        kin.append((ac, _moment_matrix(defs, lw, law, lwr), _force_matrix(defs, lw, law, lwr)))

    size = len(LINK_PARAMETERS)
    links = n + (1 if robot.floating else 0)   # the base link's ten first
    offset = size * (links - n)
    columns = size * links
    terms = joint_term_columns(robot)
    rows = [[sp.S.Zero] * (columns + len(terms)) for _ in range(nb + n)]

    def carry(row, start, axis):
        """Row ``row`` of Y: the axis ``axis`` (frame ``start``'s, or the base frame's
        when ``start`` is −1) carried down to each link j of the subtree below."""
        carried = {start: axis}
        for j in range(max(start, 0), n):
            if j != start:
                if joints[j].parent not in carried:
                    continue
                carried[j] = joints[j].motion_to_child(defs, *carried[joints[j].parent])
            column = offset + size * j
            rows[row][column:column + size] = _body_row(to_link(j, *carried[j]), kin[j])

    for m, axis in enumerate(_base_axes() if robot.floating else ()):   # [f; n] rows
        rows[m][:size] = _body_row(axis, base_kin)
        carry(m, -1, axis)
    for i in range(n):   # joint i's axis carried into each link j of its subtree
        carry(nb + i, i, joints[i].S)
    for k, (i, term) in enumerate(terms):
        joint = robot.joints[i]
        if term == "Fv":
            value = qdj[i]
        elif term == "Fc":
            f = joint.friction
            value = sp.sign(qdj[i]) if f.smooth is None else sp.tanh(qdj[i] / f.smooth)
        elif term == "off":
            value = sp.S.One
        else:   # the armature's column: q̈ (q̈_r)
            value = accel[i]
        rows[nb + i][columns + k] = value
    return RegressorModel(
        robot=robot, q=q, qd=qd, qdd=qdd,
        params=tuple(p.symbol for p in robot.runtime_parameters),
        definitions=tuple(trig + defs.definitions), Y=Matrix(rows),
        names=parameter_names(robot), qd_r=tuple(qd_r), qdd_r=tuple(qdd_r))

#: Pinocchio's order of the ten (m, mc, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz) as indices
#: into LINK_PARAMETERS: π_pin[k] = π[PINOCCHIO_ORDER[k]] in the same frame.
PINOCCHIO_ORDER = (0, 1, 2, 3, 4, 5, 7, 6, 8, 9)


def rotation_map(axes: np.ndarray) -> np.ndarray:
    """T (10 × 10) with π' = T π: a link's ten parameters in the frame with the same origin
    and axes ``axes`` (its columns, in the link frame's coordinates): m' = m, h' = Oᵀh,
    I' = Oᵀ I O, each in :data:`LINK_PARAMETERS` order."""
    o = np.asarray(axes, dtype=float)
    t = np.zeros((10, 10))
    t[0, 0] = 1.0
    t[1:4, 1:4] = o.T
    for k, (a, b) in enumerate(_INERTIA_INDEX):      # I'_ab = Σ_cd O_ca O_db I_cd
        for col, (c, d) in enumerate(_INERTIA_INDEX):
            value = o[c, a] * o[d, b] + (o[d, a] * o[c, b] if c != d else 0.0)
            t[4 + k, 4 + col] = value
    return t
