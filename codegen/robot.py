"""Robot description (a serial chain or a kinematic tree) in product-of-exponentials form.

Conventions (Murray, Li & Sastry; Lynch & Park; the paper's eqs. 1-7):

- Twist ξ = [ω; v], angular part first. A revolute joint with unit axis ω through
  the point p has ξ = [ω; -ω × p]; a prismatic joint with unit direction d has
  ξ = [0; d]. Axes and points are given in the base frame at the home
  configuration q = 0.
- Each joint moves one link. A link's frame sits at its centre of mass (COM); its
  pose at home is g_sl(0) = (R, c). Its inertia I is about the COM, in that frame,
  so its spatial inertia in [ω; v] order is 𝓜 = diag(I, m·1₃).
- Forward kinematics: g_sl_i(q) = Π_{j ∈ κ(i)} e^{ξ̂ⱼqⱼ} g_sl_i(0), the product over the
  joints κ(i) that support link i (its path to the base), base first; for a serial
  chain κ(i) = {1, …, i}.
- Trees: joints in depth-first order from the base (Pinocchio's URDF order), with a
  parent array λ: λ(i) < i is the joint whose link joint i is mounted on, −1 for the
  base (:attr:`Robot.parent_array`). A serial chain has λ(i) = i − 1.
- Floating base (:attr:`Robot.base`): the base link moves freely. Configuration
  q = [p; (x, y, z, w); q_joints] (base position in the world, unit quaternion of its
  orientation), velocity v = [v_b; ω_b; q̇_joints] with the base's linear and angular
  velocity in its own frame: Pinocchio's free-flyer, nq = n + 7, nv = n + 6
  (:mod:`codegen.joints.free_flyer` has the map to the [ω; v] twists and the gravity
  rotated into the base frame). Axes, points and link poses stay in the base frame.
- Joint friction and motor armature (:class:`JointFriction`, ``Joint.armature``) make
  the dynamics M(q) q̈ + C(q, q̇) q̇ + G(q) + τ_f(q̇) = τ, with the armature on M's
  diagonal; see :mod:`codegen.joint_terms`.

Every quantity is a SymPy expression of named parameters. A *runtime* parameter
stays a symbol through the derivation and becomes an input of generated code;
the others are substituted by their values first (:meth:`Robot.resolved`).
The loaders (TOML, DH, URDF) live in :mod:`codegen.loaders`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import sympy as sp

from codegen.joints import JointKind, joint_kind

Matrix = sp.ImmutableMatrix
#: Contact types (:attr:`Robot.contacts`) and their rows in the contact Jacobian.
CONTACT_TYPES = ("point", "6d")
CONTACT_ROWS = {"point": 3, "6d": 6}


@dataclass(frozen=True)
class Parameter:
    """A named robot parameter with its default value.

    ``runtime=True`` keeps it a symbol, so generated code takes it as an input.
    """

    name: str
    value: float
    runtime: bool = False
    unit: str = ""
    doc: str = ""

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name, real=True)


@dataclass(frozen=True)
class Link:
    """A rigid link: COM frame at home (rotation, position), mass, inertia about the COM."""

    name: str
    mass: sp.Expr
    com: Matrix
    rotation: Matrix
    inertia: Matrix

    @property
    def home(self) -> Matrix:
        """g_sl(0), the 4×4 pose of the COM frame at home in the base frame."""
        return Matrix(sp.BlockMatrix([[self.rotation, self.com], [sp.zeros(1, 3), sp.eye(1)]]))

    @property
    def spatial_inertia(self) -> Matrix:
        """𝓜 = diag(I, m·1₃) in the COM frame, [ω; v] order."""
        return Matrix(sp.diag(self.inertia, self.mass * sp.eye(3)))


@dataclass(frozen=True)
class JointFriction:
    """Friction torque (or force) of one joint, as a function of its velocity q̇:

    τ_f(q̇) = F_v q̇ + F_c sgn(q̇) + τ_0, with sgn(0) = 0, or with ``smooth`` = ε,
    τ_f(q̇) = F_v q̇ + F_c tanh(q̇/ε) + τ_0.

    ``offset`` τ_0 is a constant torque, present at every velocity (e.g. the bias of an
    identified asymmetric model, or of a torque sensor); without it q̇ τ_f ≥ 0, friction
    only dissipates. Every coefficient is a SymPy expression of the robot's parameters;
    F_v, F_c ≥ 0 and ε > 0 are checked by the loaders at the default values.
    """

    viscous: sp.Expr = sp.S.Zero
    coulomb: sp.Expr = sp.S.Zero
    smooth: sp.Expr | None = None
    offset: sp.Expr = sp.S.Zero

    def torque(self, qd: sp.Expr) -> sp.Expr:
        """τ_f(q̇) as a SymPy expression (sgn printed branch-free by every backend)."""
        switch = sp.sign(qd) if self.smooth is None else sp.tanh(qd / self.smooth)
        return self.viscous * qd + self.coulomb * switch + self.offset

    @property
    def is_zero(self) -> bool:
        """Whether every coefficient is exactly 0 (no term is generated)."""
        return all(sp.sympify(c) == 0 for c in (self.viscous, self.coulomb, self.offset))

    def substituted(self, subs: Mapping) -> JointFriction:
        def s(expr):
            return sp.sympify(expr).xreplace(subs) if expr is not None else None

        return JointFriction(s(self.viscous), s(self.coulomb), s(self.smooth), s(self.offset))


@dataclass(frozen=True)
class Joint:
    """A one-degree-of-freedom joint and the link it moves.

    ``type`` names its kind (a key of :data:`codegen.joints.KINDS`: ``"revolute"``,
    ``"prismatic"``), which :attr:`kind` is; ``point`` is None for a kind without one.
    ``friction`` (None: frictionless) and ``armature`` (the motor's rotor inertia
    reflected through the gearbox, I_m k_r², added to M's diagonal; 0 by default) are
    the joint's drive terms. ``velocity_limit`` and ``acceleration_limit`` (|q̇| and |q̈|
    bounds, rad/s and rad/s² or m/s and m/s²; None: not given) document the joint's
    range, as ``limits`` does; excitation trajectories respect them.
    """

    name: str
    type: str
    axis: Matrix
    point: Matrix | None
    link: Link
    limits: tuple[float, float] | None = None
    friction: JointFriction | None = None
    armature: sp.Expr = sp.S.Zero
    velocity_limit: float | None = None
    acceleration_limit: float | None = None

    @property
    def kind(self) -> JointKind:
        """The joint's kind (:mod:`codegen.joints`), what its ``type`` names."""
        return joint_kind(self.type)

    @property
    def screw(self) -> Matrix:
        """ξ = [ω; -ω × p] (revolute) or [0; d] (prismatic), base frame at home: the
        kind's motion subspace."""
        return self.kind.motion_subspace(self.axis, self.point)


@dataclass(frozen=True)
class Frame:
    """A named frame rigidly attached to the link moved by joint ``link`` (0-based index;
    −1: the floating base's body, :attr:`Robot.base`), with 4×4 pose ``home`` in the base
    frame at q = 0 (a URDF link's origin frame, or a description's ``[[frame]]``); its
    kinematics are generated as ``<function>_<name>``."""

    name: str
    link: int
    home: Matrix


@dataclass(frozen=True)
class Robot:
    """A kinematic tree (a serial chain by default): joints, gravity, parameters, tool frame.

    Attributes
    ----------
    parents
        λ(i) per joint: the index of the joint whose link joint i is mounted on, −1 for
        the base, λ(i) < i (depth-first order). Empty: a serial chain, λ(i) = i − 1
        (:attr:`parent_array` gives λ either way).
    gravity
        Gravity acceleration in the base frame, e.g. [0, 0, -g].
    tool
        4×4 pose at home of an end-effector frame attached to the last link, or None.
    frames
        Further frames whose kinematics are generated on request (:class:`Frame`).
    source
        Where the description came from (a file path), for error messages.
    depends
        Further files the description reads (the URDF of a URDF-based TOML): part of
        its staleness hash.
    base
        The floating base's link (its COM frame and inertia in the base frame), or None:
        the base is fixed to the world (:attr:`floating`).
    contacts
        Rigid contacts declared at generation time, (frame name, type) in order: each
        names one of :attr:`frames` (a frame on request, required, not added), type
        ``"point"`` (3 rows: the frame origin's linear velocity held at 0) or ``"6d"``
        (6 rows: the frame's whole twist). Floating bases only; the ``contacts`` family
        (:mod:`codegen.contacts`) is generated from them.
    """

    name: str
    joints: tuple[Joint, ...]
    gravity: Matrix
    parameters: tuple[Parameter, ...] = ()
    tool: Matrix | None = None
    description: str = ""
    frames: tuple[Frame, ...] = ()
    source: str = field(default="<memory>", compare=False)
    depends: tuple[str, ...] = field(default=(), compare=False)
    parents: tuple[int, ...] = ()
    base: Link | None = None
    contacts: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        if self.parents and (len(self.parents) != len(self.joints) or any(
                not -1 <= p < i for i, p in enumerate(self.parents))):
            raise ValueError(f"{self.name}: parents {self.parents} is not a parent array "
                             f"of {len(self.joints)} joints (−1 ≤ λ(i) < i)")
        if self.contacts:   # the loaders' one-line errors come first (codegen.loaders.contacts)
            names = [f.name for f in self.frames]
            frames = [name for name, _ in self.contacts]
            if (self.base is None or len(set(frames)) != len(frames)
                    or any(f not in names for f in frames)
                    or any(t not in CONTACT_TYPES for _, t in self.contacts)):
                raise ValueError(f"{self.name}: contacts {self.contacts} must name distinct "
                                 f"frames on request of a floating base ({names}) with a type "
                                 f"in {CONTACT_TYPES}")

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def floating(self) -> bool:
        """Whether the base moves freely (a free-flyer root joint, :attr:`base`)."""
        return self.base is not None

    @property
    def nq(self) -> int:
        """Size of the configuration q: n, or n + 7 on a floating base."""
        return self.dof + (7 if self.floating else 0)

    @property
    def nv(self) -> int:
        """Size of the velocity v (and of q̈, τ, M's side): n, or n + 6 floating."""
        return self.dof + (6 if self.floating else 0)

    @property
    def contact_rows(self) -> int:
        """m, the rows of the contact Jacobian: 3 per point contact, 6 per 6d one."""
        return sum(CONTACT_ROWS[kind] for _, kind in self.contacts)

    @property
    def parent_array(self) -> tuple[int, ...]:
        """λ(i) per joint, −1 for the base (i − 1 for a serial chain)."""
        return self.parents or tuple(range(-1, self.dof - 1))

    @property
    def velocity_parents(self) -> tuple[int, ...]:
        """λ per velocity coordinate, the tree of M's sparsity: :attr:`parent_array` on a
        fixed base; on a floating one the free-flyer's six coordinates as a chain in
        front of the joints, the root joints' parent its last."""
        if not self.floating:
            return self.parent_array
        return (*range(-1, 5), *(p + 6 if p >= 0 else 5 for p in self.parent_array))

    @property
    def is_chain(self) -> bool:
        """Whether every joint is mounted on the previous one (λ(i) = i − 1)."""
        return self.parent_array == tuple(range(-1, self.dof - 1))

    def support(self, i: int) -> tuple[int, ...]:
        """κ(i): the joints from the base to joint i (included), base first."""
        path, j = [], i
        while j >= 0:
            path.append(j)
            j = self.parent_array[j]
        return tuple(reversed(path))

    def children(self, i: int) -> tuple[int, ...]:
        """The joints mounted on joint i's link (i = −1: on the base), in order."""
        return tuple(j for j, p in enumerate(self.parent_array) if p == i)

    @property
    def links(self) -> tuple[Link, ...]:
        return tuple(joint.link for joint in self.joints)

    @property
    def has_friction(self) -> bool:
        """Whether some joint has a friction term that is not exactly 0."""
        return any(j.friction is not None and not j.friction.is_zero for j in self.joints)

    @property
    def has_armature(self) -> bool:
        """Whether some joint has an armature that is not exactly 0."""
        return any(sp.sympify(j.armature) != 0 for j in self.joints)

    @property
    def runtime_parameters(self) -> tuple[Parameter, ...]:
        return tuple(p for p in self.parameters if p.runtime)

    def values(self, overrides: Mapping[str, float] | None = None) -> dict[str, float]:
        """All parameter values by name: defaults, then ``overrides``."""
        values = {p.name: p.value for p in self.parameters}
        for key, value in (overrides or {}).items():
            if key not in values:
                raise KeyError(f"{self.name} has no parameter {key!r}; known: {sorted(values)}")
            values[key] = float(value)
        return values

    def with_runtime(self, names: Iterable[str]) -> Robot:
        """A copy in which exactly the parameters ``names`` are runtime parameters."""
        chosen = set(names)
        unknown = chosen - {p.name for p in self.parameters}
        if unknown:
            raise KeyError(f"{self.name} has no parameters {sorted(unknown)}")
        params = tuple(replace(p, runtime=p.name in chosen) for p in self.parameters)
        return replace(self, parameters=params)

    def resolved(self) -> Robot:
        """This robot with every non-runtime parameter replaced by its value."""
        subs = {p.symbol: sp.sympify(p.value) for p in self.parameters if not p.runtime}
        if not subs:
            return self

        def s(expr):
            return expr.xreplace(subs) if expr is not None else None

        def link(value: Link) -> Link:
            return replace(value, mass=s(value.mass), com=s(value.com),
                           rotation=s(value.rotation), inertia=s(value.inertia))

        joints = tuple(
            replace(
                j,
                axis=s(j.axis),
                point=s(j.point),
                link=link(j.link),
                friction=j.friction.substituted(subs) if j.friction is not None else None,
                armature=s(sp.sympify(j.armature)),
            )
            for j in self.joints
        )
        frames = tuple(replace(f, home=s(f.home)) for f in self.frames)
        return replace(self, joints=joints, gravity=s(self.gravity), tool=s(self.tool),
                       frames=frames, base=link(self.base) if self.base is not None else None)

    def numeric(self, overrides: Mapping[str, float] | None = None) -> NumericRobot:
        """Evaluate the description to numpy arrays at the given parameter values."""
        values = self.values(overrides)
        subs = {p.symbol: sp.Float(values[p.name], 17) for p in self.parameters}

        def ev(expr) -> np.ndarray:
            return np.array(sp.Matrix(expr).xreplace(subs).evalf(17), dtype=float)

        def sc(expr) -> float:
            return float(sp.sympify(expr).xreplace(subs).evalf(17))

        return NumericRobot(
            screws=np.array([ev(j.screw).ravel() for j in self.joints]),
            homes=np.array([ev(j.link.home) for j in self.joints]),
            inertias=np.array([ev(j.link.spatial_inertia) for j in self.joints]),
            gravity=ev(self.gravity).ravel(),
            tool=ev(self.tool) if self.tool is not None else None,
            parents=np.array(self.parent_array, dtype=int),
            armature=np.array([sc(j.armature) for j in self.joints]),
            friction=np.array([
                [sc(f.viscous), sc(f.coulomb), sc(f.smooth) if f.smooth is not None else 0.0,
                 sc(f.offset)]
                if f is not None else [0.0, 0.0, 0.0, 0.0]
                for f in (j.friction for j in self.joints)]),
            base_home=ev(self.base.home) if self.base is not None else None,
            base_inertia=ev(self.base.spatial_inertia) if self.base is not None else None,
        )


@dataclass(frozen=True)
class NumericRobot:
    """A robot description evaluated to numbers, the input of :mod:`sim.numeric`.

    Attributes
    ----------
    screws
        (n, 6) joint twists ξᵢ = [ω; v] in the base frame at home.
    homes
        (n, 4, 4) COM-frame poses at home g_sl_i(0).
    inertias
        (n, 6, 6) spatial inertias diag(I, m·1₃) in the COM frames.
    gravity
        (3,) gravity acceleration in the base frame.
    tool
        (4, 4) tool frame at home, or None.
    armature
        (n,) reflected rotor inertias added to M's diagonal, or None (zeros).
    friction
        (n, 4) per joint [F_v, F_c, ε (0: sgn), τ₀] of :class:`JointFriction`, or None.
    parents
        (n,) parent array λ (−1: the base), or None (a serial chain).
    base_home, base_inertia
        A floating base's COM frame (4, 4) in the base frame and its spatial inertia
        (6, 6) there, or None (a fixed base).
    """

    screws: np.ndarray
    homes: np.ndarray
    inertias: np.ndarray
    gravity: np.ndarray
    tool: np.ndarray | None = None
    armature: np.ndarray | None = None
    friction: np.ndarray | None = None
    parents: np.ndarray | None = None
    base_home: np.ndarray | None = None
    base_inertia: np.ndarray | None = None

    @property
    def dof(self) -> int:
        return len(self.screws)

    @property
    def floating(self) -> bool:
        return self.base_inertia is not None

    @property
    def parent_array(self) -> np.ndarray:
        """λ(i) per joint, −1 for the base (i − 1 for a serial chain)."""
        return self.parents if self.parents is not None else np.arange(-1, self.dof - 1)
