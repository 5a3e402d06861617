"""Tool-frame kinematics as straight-line SymPy: pose, Jacobians in three frames, J̇q̇.

Built on the joint frames of :mod:`codegen.frames` (the recursive derivation's: on
each joint axis, transforms applied as a few elementary rotations), so the generated
code does the work of a good hand-written forward pass and no more.

Conventions
-----------
- Twists are [ω; v], angular part first (the project's order; Pinocchio's ``Motion``
  is [v; ω]). A Jacobian J (6×n, row-major) maps q̇ to the tool frame's twist, expressed
  in one of three frames:

  ``world``
      spatial twist in base axes, v the velocity of the body point at the base origin:
      column j = [ωⱼ; oⱼ × ωⱼ] (revolute, oⱼ on axis j) or [0; dⱼ] (prismatic), the POE
      spatial Jacobian Ad_{e^{ξ̂₁q₁}⋯e^{ξ̂ⱼ₋₁qⱼ₋₁}} ξⱼ (Pinocchio ``WORLD``).
  ``local``
      body twist in the tool frame's axes at its origin, J_b = Ad_{g(q)}⁻¹ J_s
      (Pinocchio ``LOCAL``).
  ``local_world_aligned``
      ω and the tool origin's velocity ṗ, both in base axes: column j =
      [ωⱼ; ωⱼ × (p − oⱼ)] or [0; dⱼ] (Pinocchio ``LOCAL_WORLD_ALIGNED``).

- ``forward_kinematics``: g(q) = e^{ξ̂₁q₁}⋯e^{ξ̂ₙqₙ} g_t(0), the 4×4 pose of the tool in
  the base frame, g_t(0) the tool frame at home (``Robot.tool``; without one, the last
  link's COM frame).
- ``jacobian_dot_qd``: J̇(q, q̇) q̇ in ``local_world_aligned``: [α; p̈] at q̈ = 0, the tool
  frame's angular acceleration and its origin's classical acceleration, both in base
  axes (Pinocchio's ``getFrameClassicalAcceleration(..., LOCAL_WORLD_ALIGNED)`` after a
  second-order ``forwardKinematics`` with a = 0). So p̈ = J_v q̈ + (J̇q̇)_v.

How it is computed: frame i's orientation Pᵢ and origin oᵢ in the base (Pᵢ = Pᵢ₋₁ Eᵢᵀ,
oᵢ = oᵢ₋₁ + Pᵢ₋₁ rᵢ + Pᵢ tᵢ with the frame factors of :class:`codegen.frames.JointFrame`);
the tool sits in frame n at (R_t, c_t) = g_n(0)⁻¹ g_t(0), evaluated once from the same
recursion at q = 0, so g(q) = (Pₙ R_t, oₙ + Pₙ c_t). J̇q̇ is the forward pass of the
recursive Newton-Euler algorithm at q̈ = 0 in joint frames (vᵢ = Xᵢvᵢ₋₁ + Sᵢq̇ᵢ,
aᵢ = Xᵢaᵢ₋₁ + vᵢ × Sᵢq̇ᵢ), then the classical acceleration of the tool origin in frame n,
p̈ = a_v + α × c_t + ω × (v + ω × c_t), rotated to the base by Pₙ.

On a kinematic tree the recursion runs along the frame's support κ (the joints from the
base to its link); the columns of the other joints are zero.

On a floating base (:attr:`codegen.robot.Robot.floating`; q = [p; x, y, z, w; joints],
v = [v_b; ω_b; joints], :mod:`codegen.joints.free_flyer`) everything is in the world:
the pose is the base pose (p, R(quat)) composed with the frame's pose in the base frame,
the Jacobians have nv columns in v's order (the free-flyer's six first; Pinocchio's
``getFrameJacobian`` in each frame, rows swapped) and J̇q̇ starts the forward pass from
the base's body twist (Pinocchio's a = 0 on the free-flyer too); a frame may sit on the
base body itself (link −1). See :func:`_floating_frame_kinematics`.

Any link frame is had the same way (:func:`frame_kinematics` takes a link index and a
home pose): the frames of ``Robot.frames`` are generated as ``<function>_<name>``
(:mod:`codegen.emit.kinematics_programs`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.frames import JointFrame, cross, joint_frames
from codegen.model import Definitions
from codegen.robot import Robot
from codegen.symbols import sincos

Matrix = sp.ImmutableMatrix
#: Jacobian frames, in the order of the generated functions ``jacobian_<frame>``.
FRAMES = ("world", "local", "local_world_aligned")
_SNAP = 1e-14


@dataclass(frozen=True)
class FrameKinematics:
    """Outputs of one frame as flat expressions (row-major) over ``definitions``.

    Attributes
    ----------
    definitions
        (symbol, expression) pairs in dependency order, in q, q̇, ``s_qi``/``c_qi`` and
        the runtime parameters.
    pose
        16 entries of the 4×4 pose g(q) in the base frame.
    jacobians
        Frame name (:data:`FRAMES`) → 6·n entries of J, rows [ω; v].
    bias
        6 entries of J̇q̇ = [α; p̈] at q̈ = 0, base axes.
    local
        With ``local=True``: 12 entries in the frame's own axes, the body twist [ω; v]
        (v the frame origin's velocity) and [α; p̈] at q̈ = 0 (p̈ the origin's classical
        acceleration), from the forward pass (:mod:`codegen.contacts` uses them); else
        empty.
    """

    definitions: tuple[tuple[sp.Symbol, sp.Expr], ...]
    pose: tuple[sp.Expr, ...]
    jacobians: dict[str, tuple[sp.Expr, ...]]
    bias: tuple[sp.Expr, ...]
    local: tuple[sp.Expr, ...] = ()


class _Inline:
    """A stand-in for :class:`Definitions` that defines nothing: expressions stay whole
    (for the home configuration, evaluated to numbers or parameter expressions)."""

    @staticmethod
    def let(expr):
        return sp.expand(expr)


def _world_frames(joints: Sequence[JointFrame], defs) -> list[tuple[list, list]]:
    """(Pᵢ, oᵢ) of the joint frames of one path from the base (each joint's parent the one
    before it): orientation (frame → base) and origin in the base."""
    rot = [[sp.S.One if a == b else sp.S.Zero for b in range(3)] for a in range(3)]
    origin = [sp.S.Zero] * 3
    out = []
    for joint in joints:
        shift = [sum((rot[a][k] * joint.r[k] for k in range(3)), sp.S.Zero) for a in range(3)]
        origin = [origin[a] + shift[a] for a in range(3)]
        for factor in joint.rotations:  # P ← P Fᵀ, one elementary factor at a time
            rot = [[defs.let(sum((rot[a][k] * factor[b][k] for k in range(3)), sp.S.Zero))
                    for b in range(3)] for a in range(3)]
        tail = [sum((rot[a][k] * joint.t[k] for k in range(3)), sp.S.Zero) for a in range(3)]
        origin = [defs.let(origin[a] + tail[a]) for a in range(3)]
        out.append((rot, origin))
    return out


def _clean(expr: sp.Expr) -> sp.Expr:
    """``expr`` with floating-point noise below 1e-14 set to 0 (and ±1 snapped)."""
    expr = sp.expand(expr)
    if expr.is_Number:
        value = float(expr)
        for exact in (0, 1, -1):
            if abs(value - exact) < _SNAP:
                return sp.Integer(exact)
        return expr
    return expr.xreplace({f: sp.S.Zero for f in expr.atoms(sp.Float) if abs(f) < _SNAP})


def _apply(rot, x) -> list:
    return [sum((rot[a][k] * x[k] for k in range(3)), sp.S.Zero) for a in range(3)]


def _apply_t(rot, x) -> list:
    return [sum((rot[k][a] * x[k] for k in range(3)), sp.S.Zero) for a in range(3)]


def tool_home(robot: Robot) -> Matrix:
    """The tool frame at home: ``robot.tool``, or the last link's COM frame without one."""
    return robot.tool if robot.tool is not None else robot.joints[-1].link.home


def frame_kinematics(robot: Robot, q: Sequence[sp.Symbol], qd: Sequence[sp.Symbol],
                     link: int | None = None, home: Matrix | None = None,
                     prefix: str = "k", defs: Definitions | None = None,
                     local: bool = False) -> FrameKinematics:
    """Pose, Jacobians and J̇q̇ of a frame rigidly attached to link ``link`` (0-based;
    default the last; −1 the base body of a floating robot), whose pose at home is
    ``home`` (default :func:`tool_home`). On a floating base q and qd are the nq and nv
    symbols of the free-flyer's layout.

    ``robot`` is resolved first (only runtime parameters stay symbols). ``defs``: the
    :class:`Definitions` to define into (shared by several frames, their common terms
    defined once; ``prefix`` is then unused), and then ``definitions`` is all of them.
    ``local``: also :attr:`FrameKinematics.local`.
    """
    robot = robot.resolved()
    n = robot.dof
    link = n - 1 if link is None else link
    home = tool_home(robot) if home is None else home
    defs = Definitions(prefix=prefix) if defs is None else defs
    if robot.floating:
        return _floating_frame_kinematics(robot, q, qd, link, home, defs, local)
    trig = {i: sincos(i) for i, j in enumerate(robot.joints) if j.kind.trigonometric}
    joints, _, _ = joint_frames(robot, q, trig, defs)
    zero_trig = {i: (sp.S.Zero, sp.S.One) for i in trig}
    home_joints, _, _ = joint_frames(robot, [sp.S.Zero] * n, zero_trig, _Inline())
    path = robot.support(link)   # 0, …, link on a chain
    p0, o0 = _world_frames([home_joints[i] for i in path], _Inline())[-1]
    frames = dict(zip(path, _world_frames([joints[i] for i in path], defs), strict=True))

    # The frame in joint frame `link`: R_t = P₀ᵀ R(0), c_t = P₀ᵀ (p(0) − o₀).
    r_home = [[home[a, b] for b in range(3)] for a in range(3)]
    r_t = [[_clean(sum((p0[k][a] * r_home[k][b] for k in range(3)), sp.S.Zero))
            for b in range(3)] for a in range(3)]
    c_t = [_clean(x) for x in _apply_t(p0, [home[a, 3] - o0[a] for a in range(3)])]

    rot_n, o_n = frames[link]
    rot = [[defs.let(sum((rot_n[a][k] * r_t[k][b] for k in range(3)), sp.S.Zero))
            for b in range(3)] for a in range(3)]
    pos = [defs.let(o_n[a] + x) for a, x in enumerate(_apply(rot_n, c_t))]
    pose = tuple([*rot[0], pos[0], *rot[1], pos[1], *rot[2], pos[2], 0, 0, 0, 1])

    columns: dict[str, list] = {f: [] for f in FRAMES}
    zero = [sp.S.Zero] * 3
    for i, joint in enumerate(joints):
        if i not in frames:
            for f in FRAMES:
                columns[f].append(zero + zero)
            continue
        p_i, o_i = frames[i]
        sw, sv = joint.S
        if joint.revolute:
            w = [defs.let(x) for x in _apply(p_i, sw)]
            offset = [defs.let(pos[a] - o_i[a]) for a in range(3)]
            lwa = (w, [defs.let(x) for x in cross(w, offset)])
            world = (w, [defs.let(x) for x in cross(o_i, w)])
        else:
            d = [defs.let(x) for x in _apply(p_i, sv)]
            lwa = world = (zero, d)
        local = tuple([defs.let(x) for x in _apply_t(rot, part)] for part in lwa)
        for f, col in (("world", world), ("local", local), ("local_world_aligned", lwa)):
            columns[f].append([*col[0], *col[1]])
    jacobians = {f: tuple(columns[f][j][r] for r in range(6) for j in range(n))
                 for f in FRAMES}
    bias = _bias(defs, [joints[i] for i in path], [qd[i] for i in path], rot_n, c_t)
    extra = _local(defs, [joints[i] for i in path], [qd[i] for i in path], r_t, c_t) \
        if local else ()
    return FrameKinematics(tuple(defs.definitions), pose, jacobians, bias, extra)


def _bias(defs: Definitions, joints: Sequence[JointFrame], qd, rot_n, c_t,
          base: tuple | None = None) -> tuple:
    """[α; p̈] at q̈ = 0 in base axes: RNEA forward pass in joint frames along one path
    from the base (``qd`` its joints' rates), then the tool. ``base``: the base's body
    twist (ω_b, v_b) on a floating base (its acceleration 0), else the base is at rest."""
    _, _, aw, lin = _motion(defs, joints, qd, c_t, base)
    return (*(defs.let(x) for x in _apply(rot_n, aw)), *(defs.let(x) for x in _apply(rot_n, lin)))


def _local(defs: Definitions, joints: Sequence[JointFrame], qd, r_t, c_t,
           base: tuple | None = None) -> tuple:
    """[ω; v; α; p̈] of the frame (R_t, c_t) in joint frame n, in the frame's own axes:
    :func:`_motion` rotated by R_tᵀ (12 entries, :attr:`FrameKinematics.local`)."""
    parts = _motion(defs, joints, qd, c_t, base)
    return tuple(defs.let(x) for part in parts for x in _apply_t(r_t, part))


def _motion(defs: Definitions, joints: Sequence[JointFrame], qd, c_t,
            base: tuple | None = None) -> tuple[list, list, list, list]:
    """(ω, v, α, p̈) in the last joint frame of the path: the forward pass at q̈ = 0, v
    and p̈ (classical) those of the point c_t (:func:`_bias`)."""
    w, v = ([sp.S.Zero] * 3, [sp.S.Zero] * 3) if base is None else (list(base[0]),
                                                                     list(base[1]))
    aw, av = [sp.S.Zero] * 3, [sp.S.Zero] * 3
    for i, joint in enumerate(joints):
        sw, sv = joint.S
        w, v = joint.motion_to_child(defs, w, v)
        if any(x != 0 for x in aw + av):
            aw, av = joint.motion_to_child(defs, aw, av)
        w = [defs.let(w[k] + sw[k] * qd[i]) for k in range(3)]
        v = [defs.let(v[k] + sv[k] * qd[i]) for k in range(3)]
        cw = cross(w, sw)
        cv = [a + b for a, b in zip(cross(w, sv), cross(v, sw), strict=True)]
        aw = [defs.let(aw[k] + cw[k] * qd[i]) for k in range(3)]
        av = [defs.let(av[k] + cv[k] * qd[i]) for k in range(3)]
    wc = cross(w, c_t)
    vc = [defs.let(v[k] + wc[k]) for k in range(3)]
    ac, wv = cross(aw, c_t), cross(w, vc)
    lin = [defs.let(av[k] + ac[k] + wv[k]) for k in range(3)]
    return w, vc, aw, lin


def _floating_frame_kinematics(robot: Robot, q: Sequence[sp.Symbol], qd: Sequence[sp.Symbol],
                               link: int, home: Matrix, defs: Definitions,
                               local: bool = False) -> FrameKinematics:
    """:func:`frame_kinematics` on a floating base (``robot`` resolved; ``link`` −1: the
    base body itself). q = [p; x, y, z, w; joints], v = [v_b; ω_b; joints]
    (:mod:`codegen.joints.free_flyer`).

    The frame's pose in the base frame (R_f, p_f) and its Jacobians there are the
    fixed-base ones; the base pose (p, R) = (q[0:3], R(quat)) composes in front:
    g = (R R_f, p + R p_f). In the base frame the base coordinates' columns are, in v's
    order, [0; e_k] (v_b) and [e_k; e_k × p_f] (ω_b), [ω; v] as ``local_world_aligned``
    columns (ω and the frame origin's velocity); then

    - ``local_world_aligned``: both halves rotated by R (world axes);
    - ``local``: both halves rotated by R_fᵀ (does not depend on the base pose);
    - ``world``: ω = R ω', v = R v' + p_w × ω (v of the body point at the world origin,
      p_w the frame origin in the world).

    J̇q̇ starts the forward pass from the base's body twist (ω_b, v_b) with zero
    acceleration (Pinocchio's a = 0 on the free-flyer too), then is rotated to world axes.
    """
    from codegen.joints import free_flyer as ff

    n, nb = robot.dof, ff.NV
    qj, qdj = list(q[ff.NQ:]), list(qd[nb:])
    trig = {i: sincos(ff.NQ + i) for i, j in enumerate(robot.joints) if j.kind.trigonometric}
    joints, _, _ = joint_frames(robot, qj, trig, defs)
    identity = [[sp.S.One if a == b else sp.S.Zero for b in range(3)] for a in range(3)]
    zero = [sp.S.Zero] * 3
    if link >= 0:
        zero_trig = {i: (sp.S.Zero, sp.S.One) for i in trig}
        home_joints, _, _ = joint_frames(robot, [sp.S.Zero] * n, zero_trig, _Inline())
        path = robot.support(link)
        p0, o0 = _world_frames([home_joints[i] for i in path], _Inline())[-1]
        frames = dict(zip(path, _world_frames([joints[i] for i in path], defs), strict=True))
        rot_n, o_n = frames[link]
    else:   # the base body: its frame is the base frame
        path, frames = (), {}
        p0, o0, rot_n, o_n = identity, zero, identity, zero
    r_home = [[home[a, b] for b in range(3)] for a in range(3)]
    r_t = [[_clean(sum((p0[k][a] * r_home[k][b] for k in range(3)), sp.S.Zero))
            for b in range(3)] for a in range(3)]
    c_t = [_clean(x) for x in _apply_t(p0, [home[a, 3] - o0[a] for a in range(3)])]
    rot = [[defs.let(sum((rot_n[a][k] * r_t[k][b] for k in range(3)), sp.S.Zero))
            for b in range(3)] for a in range(3)]
    pos = [defs.let(o_n[a] + x) for a, x in enumerate(_apply(rot_n, c_t))]

    base_rot = [[defs.let(x) for x in row] for row in ff.rotation(q[ff.QUATERNION])]
    base_pos = list(q[ff.POSITION])
    world_rot = [[defs.let(sum((base_rot[a][k] * rot[k][b] for k in range(3)), sp.S.Zero))
                  for b in range(3)] for a in range(3)]
    world_pos = [defs.let(base_pos[a] + x) for a, x in enumerate(_apply(base_rot, pos))]
    pose = tuple([*world_rot[0], world_pos[0], *world_rot[1], world_pos[1],
                  *world_rot[2], world_pos[2], 0, 0, 0, 1])

    # [ω; v] columns in the base frame, v the frame origin's velocity, in v's order.
    units = [[sp.S.One if k == a else sp.S.Zero for k in range(3)] for a in range(3)]
    in_base: list[tuple[list, list]] = [(zero, u) for u in units]
    in_base += [(u, [defs.let(x) for x in cross(u, pos)]) for u in units]
    for i, joint in enumerate(joints):
        if i not in frames:
            in_base.append((zero, zero))
            continue
        p_i, o_i = frames[i]
        sw, sv = joint.S
        if joint.revolute:
            w = [defs.let(x) for x in _apply(p_i, sw)]
            offset = [defs.let(pos[a] - o_i[a]) for a in range(3)]
            in_base.append((w, [defs.let(x) for x in cross(w, offset)]))
        else:
            in_base.append((zero, [defs.let(x) for x in _apply(p_i, sv)]))
    columns: dict[str, list] = {f: [] for f in FRAMES}
    for w, v in in_base:
        if all(x == 0 for x in w + v):
            for f in FRAMES:
                columns[f].append(zero + zero)
            continue
        in_frame = [defs.let(x) for x in _apply_t(rot, w) + _apply_t(rot, v)]
        ww = [defs.let(x) for x in _apply(base_rot, w)]
        wv = [defs.let(x) for x in _apply(base_rot, v)]
        moment = cross(world_pos, ww)
        world = [*ww, *(defs.let(wv[k] + moment[k]) for k in range(3))]
        columns["local"].append(in_frame)
        columns["local_world_aligned"].append([*ww, *wv])
        columns["world"].append(world)
    nv = n + nb
    jacobians = {f: tuple(columns[f][j][r] for r in range(6) for j in range(nv))
                 for f in FRAMES}
    base_twist = ff.twist(qd[:nb])
    in_base_bias = _bias(defs, [joints[i] for i in path], [qdj[i] for i in path], rot_n, c_t,
                         base=base_twist)
    bias = tuple(defs.let(x) for x in (*_apply(base_rot, in_base_bias[:3]),
                                       *_apply(base_rot, in_base_bias[3:])))
    extra = _local(defs, [joints[i] for i in path], [qdj[i] for i in path], r_t, c_t,
                   base=base_twist) if local else ()
    return FrameKinematics(tuple(defs.definitions), pose, jacobians, bias, extra)
