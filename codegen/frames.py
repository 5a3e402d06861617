"""Joint frames for the recursive derivation, chosen so that transforms are cheap.

Frame i sits on joint i's axis (at its point; a prismatic joint's frame at its
parent's origin). Its orientation Rᵢ (in the base frame, constant) is chosen per
joint, as numbers, before any symbol is built:

- *aligned*: Rᵢ = Rᵢ₋₁ when the axis, seen from frame i−1, is exactly a
  coordinate axis (every joint of an axis-aligned robot, with Rᵢ = 1), and for
  prismatic joints and symbolic axes. The joint's rotation Rot(a, q)ᵀ is one 3×3
  factor, four non-trivial entries for a coordinate axis a; S = [a; 0] or [0; d].
- *general*: Rᵢ has its z along the axis and its x along the common normal ωᵢ × ωᵢ₊₁
  (modified Denavit-Hartenberg orientation; for a parallel or the last axis, the
  previous x projected). The constant rotation between frames, Rᵢ₋₁ᵀRᵢ = Rz(φ) Rx(α)
  Rz(θ₀), has φ = 0 after a general frame, and Rz(θ₀) joins the joint's rotation,
  Rz(qᵢ + θ₀) (one sincos of qᵢ + θ₀): the rotation from frame i−1 to frame i is
  applied as two elementary rotations (six multiplications per vector), never expanded
  into a general 3×3 matrix of sin/cos terms, and Sᵢ = [e_z; 0] makes Sᵢᵀf a read of
  one coordinate. Its origin is the foot of that common normal (for numeric points),
  so frame i is frame i−1 shifted by a·e_x, rotated, then shifted by d·e_z along the
  new axis: two one-axis shifts instead of a general offset.

Angles within 1e-14 of a multiple of π/2 are snapped to it (exact cos and sin), so
parallel axes cost no rotation. A :class:`JointFrame` applies the transform of
frame i relative to frame i−1 to motion vectors, forces and inertias; every
intermediate is a definition, so no product of trigonometric terms is expanded.

On a kinematic tree, "frame i−1" is the frame of the parent joint λ(i)
(:attr:`JointFrame.parent`; −1 the base) and "axis i+1" that of joint i's first child;
on a serial chain the two readings agree.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from codegen import portable as pm
from codegen.model import Definitions
from codegen.robot import Robot

Matrix = sp.ImmutableMatrix
Vector = list  # a list of sympy expressions, one per coordinate
SNAP = 1e-14


def cross(a: Vector, b: Vector) -> Vector:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a: Vector, b: Vector) -> sp.Expr:
    return sum((x * y for x, y in zip(a, b, strict=True)), sp.S.Zero)


def matvec(m, v: Vector) -> Vector:
    return [sum((m[i][k] * v[k] for k in range(3)), sp.S.Zero) for i in range(3)]


def transpose(m):
    return [[m[k][i] for k in range(3)] for i in range(3)]


def _lets(defs: Definitions, xs: Vector) -> Vector:
    return [defs.let(x) for x in xs]


def _cos_sin(angle: float) -> tuple[sp.Expr, sp.Expr]:
    """cos and sin as SymPy numbers, exact when ``angle`` is a multiple of π/2."""
    quarter = angle / (math.pi / 2)
    k = round(quarter)
    if abs(quarter - k) * (math.pi / 2) < SNAP:
        return sp.Integer((1, 0, -1, 0)[k % 4]), sp.Integer((0, 1, 0, -1)[k % 4])
    return sp.Float(pm.cos(angle), 17), sp.Float(pm.sin(angle), 17)


def _elementary(axis: int, c: sp.Expr, s: sp.Expr) -> list[list[sp.Expr]]:
    """Rot(e_axis, θ)ᵀ (parent → child coordinates) from c = cos θ, s = sin θ."""
    j, k = (axis + 1) % 3, (axis + 2) % 3
    m = [[sp.S.One if a == b else sp.S.Zero for b in range(3)] for a in range(3)]
    m[j][j], m[j][k], m[k][j], m[k][k] = c, s, -s, c
    return m


class JointFrame:
    """Frame i relative to frame i−1.

    Attributes
    ----------
    rotations
        3×3 factors (parent → child coordinates), applied in order: a vector's
        coordinates in frame i are ``rotations[-1] ⋯ rotations[0] x``.
    r
        Translation before the rotations, in frame i−1 coordinates (with dᵢqᵢ for a
        prismatic joint).
    t
        Translation after them, in frame i coordinates: frame i's origin is
        r + Eᵀt in frame i−1 (modified DH: r = a e_x, t = d e_z).
    S
        Motion subspace (ω part, v part) in frame i.
    parent
        λ(i), the index of the parent joint's frame (−1: the base).
    """

    def __init__(self, rotations, r: Vector, S: tuple[Vector, Vector], revolute: bool,
                 t: Vector | None = None, parent: int = -1):
        self.parent = parent
        self.rotations = rotations
        self.r = r
        self.t = t if t is not None else [sp.S.Zero] * 3
        self.S = S
        self.revolute = revolute

    def to_child(self, defs: Definitions, x: Vector) -> Vector:
        for rot in self.rotations:
            x = _lets(defs, matvec(rot, x))
        return x

    def to_parent(self, defs: Definitions, x: Vector) -> Vector:
        for rot in reversed(self.rotations):
            x = _lets(defs, matvec(transpose(rot), x))
        return x

    def matrix_to_parent(self, defs: Definitions, a, symmetric: bool):
        """Eᵀ A E: a 3×3 tensor from frame i's coordinates to frame i−1's."""
        for rot in reversed(self.rotations):
            product = Matrix(transpose(rot)) * Matrix(a) * Matrix(rot)
            out = [[sp.S.Zero] * 3 for _ in range(3)]
            for i in range(3):
                for k in range(i if symmetric else 0, 3):
                    out[i][k] = defs.let(product[i, k])
                    if symmetric:
                        out[k][i] = out[i][k]
            a = out
        return a

    def motion_to_child(self, defs: Definitions, w: Vector, v: Vector) -> tuple[Vector, Vector]:
        """ᶦX_{i-1} [ω; v] = [E ω; E (v − r × ω) − t × E ω]."""
        rw = cross(self.r, w)
        moved = [v[k] - rw[k] for k in range(3)]
        if len(self.rotations) > 1 or not any(sp.sympify(x).free_symbols for x in self.r):
            moved = _lets(defs, moved)  # one definition per stage, not one expanded product
        w, v = self.to_child(defs, w), self.to_child(defs, moved)
        if any(x != 0 for x in self.t):
            tw = cross(self.t, w)
            v = [defs.let(v[k] - tw[k]) for k in range(3)]
        return w, v

    def origin_acceleration(self, defs: Definitions, w: Vector, dw: Vector,
                            acc: Vector, w_r: Vector | None = None) -> Vector:
        """Classical acceleration of frame i's origin in frame i, joint rates excluded.

        From frame i−1's ω, ω̇ and origin acceleration a (frame i−1 coordinates): the
        origin is a point of body i−1 at r (frame i−1), then t (frame i), so
        a ← a + ω̇ × r + ω × (ω × r), rotated, then the same with t and ω, ω̇ rotated.
        With a second angular velocity ``w_r`` (ω_r) the shift is the mixed one of the
        passivity regressor's a = α_v + ω_r × v: a ← a + α_ω × r + ω_r × (ω × r), ``dw``
        being α_ω.
        """
        def shifted(a, w_, dw_, wr_, r):
            if not any(x != 0 for x in r):
                return a
            dr, wr = cross(dw_, r), cross(wr_, cross(w_, r))
            return [defs.let(a[k] + dr[k] + wr[k]) for k in range(3)]

        w_r = w if w_r is None else w_r
        acc = self.to_child(defs, shifted(acc, w, dw, w_r, self.r))
        if any(x != 0 for x in self.t):
            wc = self.to_child(defs, w)
            wrc = wc if w_r is w else self.to_child(defs, w_r)
            acc = shifted(acc, wc, self.to_child(defs, dw), wrc, self.t)
        return acc

    def force_to_parent(self, defs: Definitions, n: Vector, f: Vector) -> tuple[Vector, Vector]:
        """ᶦX_{i-1}ᵀ [n; f] = [Eᵀ(n + t × f) + r × Eᵀf; Eᵀf]."""
        if any(x != 0 for x in self.t):
            tf = cross(self.t, f)
            n = [defs.let(n[k] + tf[k]) for k in range(3)]
        f0 = self.to_parent(defs, f)
        rf = cross(self.r, f0)
        n0 = self.to_parent(defs, n)
        return [defs.let(n0[k] + rf[k]) for k in range(3)], f0

    def inertia_to_parent(self, defs: Definitions, m, h: Vector, inertia):
        """(m, h, I_o) of a body from frame i to frame i−1: shift by t, rotate, shift by r.

        The last shift's h and I are returned as expressions, not definitions, so that
        the caller's sum with the parent link's constants is one definition.
        """
        if any(x != 0 for x in self.t):
            m, h, inertia = _shift(defs, m, h, inertia, self.t)
        h1 = self.to_parent(defs, h)
        for rot in reversed(self.rotations):
            inertia = _rotate_symmetric(defs, inertia, rot)
        return _shift(defs, m, h1, inertia, self.r, let=False)


def _elementary_axis(rot) -> int | None:
    """k when ``rot`` is a rotation about e_k with entries (c, s; −s, c) in its plane."""
    for k in range(3):
        j, l_ = (k + 1) % 3, (k + 2) % 3
        if (rot[k][k] == 1 and all(rot[k][x] == 0 and rot[x][k] == 0 for x in (j, l_))
                and rot[j][j] == rot[l_][l_] and rot[j][l_] == -rot[l_][j]):
            return k
    return None


def _rotate_symmetric(defs: Definitions, a, rot):
    """Eᵀ A E for a symmetric A and one rotation factor E (parent → child coordinates).

    About a coordinate axis e_k (plane j, l; E_jj = E_ll = c, E_jl = −E_lj = s):
    with D = A_jj − A_ll, B_jj = A_jj − s²D − 2cs A_jl, B_ll = A_jj + A_ll − B_jj (the
    trace in the plane is invariant), B_jl = cs D + (c² − s²) A_jl, B_kk = A_kk, and
    (B_kj, B_kl) the rotated (A_kj, A_kl): 16 operations where the expanded product
    needs about 25. Other factors: the product, entry by entry.
    """
    k = _elementary_axis(rot)
    if k is None:
        product = Matrix(transpose(rot)) * Matrix(a) * Matrix(rot)
        out = [[sp.S.Zero] * 3 for _ in range(3)]
        for i in range(3):
            for j in range(i, 3):
                out[i][j] = out[j][i] = defs.let(product[i, j])
        return out
    j, l_ = (k + 1) % 3, (k + 2) % 3
    c, s = rot[j][j], rot[j][l_]
    if s == 0 and c == 1:
        return a
    ss, cs = defs.let(s * s), defs.let(c * s)
    cs2, c2 = defs.let(2 * cs), defs.let(1 - 2 * ss)
    d = defs.let(a[j][j] - a[l_][l_])
    out = [[sp.S.Zero] * 3 for _ in range(3)]
    out[k][k] = a[k][k]
    out[j][j] = defs.let(a[j][j] - ss * d - cs2 * a[j][l_])
    out[l_][l_] = defs.let(a[j][j] + a[l_][l_] - out[j][j])
    out[j][l_] = out[l_][j] = defs.let(cs * d + c2 * a[j][l_])
    out[k][j] = out[j][k] = defs.let(c * a[k][j] - s * a[k][l_])
    out[k][l_] = out[l_][k] = defs.let(s * a[k][j] + c * a[k][l_])
    return out


def _shift(defs: Definitions, m, h1: Vector, rot, r: Vector, let: bool = True):
    """(m, h, I) about a point moved by −r: parallel axis theorem in first-moment form,
    I' = I + Σ_k (2 r_k h_k + m r_k²) (1 − e_k e_kᵀ) − (h rᵀ + r hᵀ) − m r rᵀ off the
    diagonal, written so that nothing cancels (exact zeros stay zeros)."""
    keep = defs.let if let else (lambda x: x)
    terms = [defs.let(2 * r[k] * h1[k] + m * r[k] * r[k]) if r[k] != 0 else sp.S.Zero
             for k in range(3)]
    out = [[sp.S.Zero] * 3 for _ in range(3)]
    for i in range(3):
        for k in range(i, 3):
            if i == k:
                value = rot[i][i] + sum((terms[x] for x in range(3) if x != i), sp.S.Zero)
            else:
                value = rot[i][k] - (h1[i] * r[k] + r[i] * h1[k]) - m * r[i] * r[k]
            out[i][k] = out[k][i] = keep(value)
    return m, [keep(h1[k] + m * r[k]) for k in range(3)], out


def _is_unit_coordinate(v) -> bool:
    entries = list(v)
    return (sum(1 for e in entries if e == 0) == 2
            and sum(1 for e in entries if e in (1, -1)) == 1)


def _numeric(m) -> np.ndarray | None:
    m = sp.Matrix(m)
    if m.free_symbols:
        return None
    arr = np.array(m.evalf(17), dtype=float)
    return arr.ravel() if 1 in arr.shape else arr


def _perpendicular(z: np.ndarray, hint: np.ndarray | None) -> np.ndarray:
    """A unit vector ⊥ z: ``hint`` projected when it is not (nearly) parallel to z."""
    if hint is not None:
        x = hint - pm.dot(hint, z) * z
        if pm.norm(x) > 1e-6:
            return x / pm.norm(x)
    x = pm.cross(z, np.eye(3)[int(np.argmin(np.abs(z)))])
    return x / pm.norm(x)


def _zxz(p: np.ndarray) -> tuple[float, float, float]:
    """(φ, α, θ₀) with p = Rz(φ) Rx(α) Rz(θ₀); φ = 0 whenever p's z column has no x part."""
    if abs(p[0, 2]) <= 1e-13:
        phi, alpha = 0.0, pm.atan2(-p[1, 2], p[2, 2])
    else:
        phi = pm.atan2(p[0, 2], -p[1, 2])
        alpha = pm.atan2(pm.hypot(p[0, 2], p[1, 2]), p[2, 2])
    cp, sp_, ca, sa = pm.cos(phi), pm.sin(phi), pm.cos(alpha), pm.sin(alpha)
    rz = np.array([[cp, -sp_, 0], [sp_, cp, 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    rest = pm.chain(rx.T, rz.T, p)
    return phi, alpha, pm.atan2(rest[1, 0], rest[0, 0])


def joint_frames(robot: Robot, q, trig: dict, defs: Definitions):
    """The frames of a resolved robot: (joints, links, centres), one :class:`JointFrame`,
    one link (m, h = m c, I_o) and one (c, I_c) per joint.

    ``trig`` maps a joint index to its (sin qᵢ, cos qᵢ) symbols. Each link is
    (m, h = m c, I_o) in its joint frame, c and I_o about the frame origin.
    """
    axes = [_numeric(j.axis) if j.kind.trigonometric else None for j in robot.joints]
    points = [_numeric(j.point) if j.kind.has_point else None for j in robot.joints]
    parents = robot.parent_array
    first_child = {}
    for i, p in enumerate(parents):
        first_child.setdefault(p, i)
    orientations, origins = [], []
    joints, links, centres = [], [], []
    for i, joint in enumerate(robot.joints):
        parent = parents[i]
        rot_prev = orientations[parent] if parent >= 0 else Matrix(sp.eye(3))
        origin_prev = origins[parent] if parent >= 0 else [sp.S.Zero] * 3
        axis = list(rot_prev.T * joint.axis)
        origin = list(joint.point) if joint.kind.has_point else origin_prev
        r = [sp.expand(x) for x in rot_prev.T * Matrix([origin[k] - origin_prev[k]
                                                        for k in range(3)])]
        general = (joint.kind.trigonometric and axes[i] is not None
                   and not _is_unit_coordinate(axis))
        if not general:
            rot = rot_prev
            axis = [sp.expand(x) for x in axis]
            # The joint's motion in frame i−1 = its exponential about the frame's origin
            screw = joint.kind.motion_subspace(Matrix(axis), Matrix([0, 0, 0]))
            e, p = joint.kind.exponential(screw, (q[i],), trig.get(i))
            factors = [] if e == sp.eye(3) else \
                [[[defs.let(e[b, a]) for b in range(3)] for a in range(3)]]   # Eᵀ
            moved = r if p.is_zero_matrix else [defs.let(r[k] + p[k]) for k in range(3)]
            joints.append(JointFrame(factors, moved, (list(screw[:3]), list(screw[3:])),
                                     joint.kind.trigonometric, parent=parent))
        else:
            z = axes[i] / pm.norm(axes[i])
            rot_num = _numeric(rot_prev)
            child = first_child.get(i)
            x, point = _common_normal(z, points[i], child, axes, points,
                                      _numeric(Matrix(origin_prev)), rot_num[:, 0])
            if point is not None:
                origin = [sp.Float(v, 17) for v in point]
            frame = np.column_stack([x, pm.cross(z, x), z])
            phi, alpha, theta0 = _zxz(pm.matmul(rot_num.T, frame))
            factors = []
            for k, angle in ((2, phi), (0, alpha)):
                c, s = _cos_sin(angle)
                if (c, s) != (1, 0):
                    factors.append(_elementary(k, c, s))
            s, c = trig[i]
            c0, s0 = _cos_sin(theta0)
            if c0.is_Integer:  # a quarter turn: ±sin, ±cos of qᵢ
                st, ct = defs.let(s * c0 + c * s0), defs.let(c * c0 - s * s0)
            else:  # one sincos of qᵢ + θ₀ (1 addition) instead of the sum formulas (6)
                shifted = q[i] + sp.Float(theta0, 17)
                st, ct = defs.let(sp.sin(shifted)), defs.let(sp.cos(shifted))
            factors.append(_elementary(2, ct, st))
            rot = Matrix(3, 3, [sp.Float(v, 17) for v in _rebuild(rot_num, phi, alpha,
                                                                   theta0).ravel()])
            r, t = _dh_translation(origin, origin_prev, rot_prev, rot, phi)
            joints.append(JointFrame(factors, r, ([0, 0, sp.S.One], [sp.S.Zero] * 3), True, t,
                                     parent=parent))
        link = joint.link
        offset = [sp.expand(x) for x in rot.T * Matrix([link.com[k] - origin[k]
                                                        for k in range(3)])]
        inertia_c = (rot.T * link.rotation * link.inertia * link.rotation.T * rot
                     ).applyfunc(sp.expand)
        m = link.mass
        oo = dot(offset, offset)
        inertia_o = [[sp.expand(inertia_c[a, b] + m * ((oo if a == b else 0)
                                                       - offset[a] * offset[b]))
                      for b in range(3)] for a in range(3)]
        links.append((m, [sp.expand(m * x) for x in offset], inertia_o))
        centres.append((offset, [[inertia_c[a, b] for b in range(3)] for a in range(3)]))
        orientations.append(rot)
        origins.append(origin)
    return joints, links, centres


def _common_normal(z, point, child, axes, points, origin_prev, previous_x):
    """Frame i's x axis and origin (None: keep the joint's point), modified DH.

    x is along the common normal of axis i and the axis of its first child ``child``
    (i+1 on a chain; None for a leaf), and the origin its foot on axis i; for a parallel
    next axis, x points to it and the origin is the previous origin projected on axis i
    (so that d = 0); for a leaf or an axis that is not numeric, x is the previous x
    projected and the origin the same projection.
    """
    nxt = axes[child] if child is not None else None
    nxt_point = points[child] if child is not None else None
    projected = None
    if point is not None and origin_prev is not None:
        projected = point + pm.dot(origin_prev - point, z) * z
    if nxt is not None:
        z2 = nxt / pm.norm(nxt)
        normal = pm.cross(z, z2)
        if pm.norm(normal) > 1e-9:
            x = normal / pm.norm(normal)
            if point is None or nxt_point is None:
                return x, projected
            w0 = point - nxt_point
            b = pm.dot(z, z2)
            s = (b * pm.dot(z2, w0) - pm.dot(z, w0)) / (1 - b * b)
            return x, point + s * z
        if point is not None and nxt_point is not None:
            offset = nxt_point - point
            offset = offset - pm.dot(offset, z) * z
            if pm.norm(offset) > 1e-9:
                return offset / pm.norm(offset), projected
    return _perpendicular(z, previous_x), projected


def _dh_translation(origin, origin_prev, rot_prev, rot, phi: float):
    """(r, t): r in frame i−1, t in frame i; (a e_x, d e_z) when the offset allows it."""
    u = [origin[k] - origin_prev[k] for k in range(3)]
    r = [sp.expand(x) for x in rot_prev.T * Matrix(u)]
    numeric = _numeric(Matrix(u))
    if phi != 0.0 or numeric is None:
        return r, None
    x_prev, z = _numeric(rot_prev)[:, 0], _numeric(rot)[:, 2]
    a, d = pm.dot(numeric, x_prev), pm.dot(numeric, z)
    if pm.norm(numeric - a * x_prev - d * z) > 1e-12:
        return r, None
    a_, d_ = (sp.S.Zero if abs(v) < SNAP else sp.Float(v, 17) for v in (a, d))
    return [a_, sp.S.Zero, sp.S.Zero], [sp.S.Zero, sp.S.Zero, d_]


def _rebuild(rot_prev: np.ndarray, phi: float, alpha: float, theta0: float) -> np.ndarray:
    """Rᵢ = Rᵢ₋₁ Rz(φ) Rx(α) Rz(θ₀) from the snapped angles (what the factors apply)."""
    def rz(c, s):
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=float)

    cp, sp_ = (float(v) for v in _cos_sin(phi))
    ca, sa = (float(v) for v in _cos_sin(alpha))
    ct, st = (float(v) for v in _cos_sin(theta0))
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    return pm.chain(rot_prev, rz(cp, sp_), rx, rz(ct, st))
