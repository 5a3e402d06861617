"""The linear-in-parameters model τ = Y(q, q̇, q̈) π that identification works on.

Standard parameters π (P of them) in the regressor's order; :class:`Layout` says where
each quantity sits. Per link i, ten inertial parameters in its *parameter frame* F_i
(a frame fixed to the link, its pose at home ``frames[i]`` in the base frame):

    m, h = m c (c: the COM in F_i), Ī = the inertia about F_i's origin in F_i's axes,

so that the pseudo-inertia (Wensing, Kim & Slotine 2017)

    J = [[½ tr(Ī) 1 − Ī, h], [hᵀ, m]]

is linear in π, and the link is physically consistent iff J ⪰ 0. Per joint: viscous F_v,
Coulomb F_c (the switch tanh(q̇/ε) with the description's ε, or sgn q̇), offset τ₀ and
armature a, each where the regressor has a column for it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from codegen.robot import NumericRobot, Robot

#: The canonical order of a link's ten inertial parameters in :attr:`Layout.links`.
LINK_FIELDS = ("m", "hx", "hy", "hz", "Ixx", "Ixy", "Ixz", "Iyy", "Iyz", "Izz")
#: The joint terms, in :attr:`Layout.joints` column order.
JOINT_FIELDS = ("viscous", "coulomb", "offset", "armature")

Regressor = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Layout:
    """Where the quantities sit in π.

    Attributes
    ----------
    names
        The P parameter names, e.g. ``link3.Ixy``, ``joint2.coulomb``.
    links
        (n, 10) index into π of each link's parameters in :data:`LINK_FIELDS` order.
    joints
        (n, 4) index into π of each joint's :data:`JOINT_FIELDS`, −1 where absent.
    """

    names: tuple[str, ...]
    links: np.ndarray
    joints: np.ndarray

    @property
    def size(self) -> int:
        return len(self.names)


def pseudo_inertia(p: np.ndarray) -> np.ndarray:
    """The 4×4 pseudo-inertia J of one link's ten parameters (:data:`LINK_FIELDS`)."""
    m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz = p
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    out = np.empty((4, 4))
    out[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    out[:3, 3] = out[3, :3] = (hx, hy, hz)
    out[3, 3] = m
    return out


def _skew_square(c: np.ndarray) -> np.ndarray:
    """cᵀc 1 − c cᵀ, the parallel-axis term of a unit mass at c."""
    return float(c @ c) * np.eye(3) - np.outer(c, c)


@dataclass(frozen=True)
class IdentificationModel:
    """A regressor with its parameter layout, frames and the description's nominal π.

    Attributes
    ----------
    regressor
        Y(q, q̇, q̈) for (N, n) inputs → (N, n, P).
    layout
        :class:`Layout` of π.
    frames
        (n, 4, 4) home poses of the links' parameter frames in the base frame.
    numeric
        The nominal description, evaluated (kinematics, friction ε, gravity).
    joint_names
        The joints' names, for messages and the CSV columns' documentation.
    robot
        The description (its base parameters are derived from it).
    base_regressor
        The generated Y₁(q, q̇, q̈) for (N, n) inputs → (N, n, b), the columns
        :attr:`base` ``.independent`` of Y; None: taken from :attr:`regressor`.
    """

    regressor: Regressor
    layout: Layout
    frames: np.ndarray
    numeric: NumericRobot
    joint_names: tuple[str, ...]
    robot: Robot | None = None
    base_regressor: Regressor | None = None

    @cached_property
    def base(self):
        """The base parameters (:func:`sim.identification.base.of_robot`), derived once."""
        from sim.identification.base import of_robot

        if self.robot is None:
            raise ValueError("an identification model without its description has no "
                             "base parameters; build it with from_package")
        return of_robot(self.robot)

    @property
    def dof(self) -> int:
        return self.numeric.dof

    def Y(self, q, qd, qdd) -> np.ndarray:
        """The regressor stacked over samples, (N, n, P)."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        return np.asarray(self.regressor(q, qd, qdd), dtype=float).reshape(
            len(q), self.dof, self.layout.size)

    def Yb(self, q, qd, qdd) -> np.ndarray:
        """The base regressor stacked over samples, (N, n, b): the generated
        ``base_regressor`` in one batched call (or Y's independent columns)."""
        q, qd, qdd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd))
        if self.base_regressor is None:
            return self.Y(q, qd, qdd)[..., self.base.independent]
        return np.asarray(self.base_regressor(q, qd, qdd), dtype=float).reshape(
            len(q), self.dof, self.base.size)

    def standard(self, numeric: NumericRobot | None = None) -> np.ndarray:
        """π of a description with this model's kinematics (default: the nominal one)."""
        robot = self.numeric if numeric is None else numeric
        pi = np.zeros(self.layout.size)
        for i in range(self.dof):
            rel = np.linalg.solve(self.frames[i], robot.homes[i])   # COM frame in F_i
            rot, c = rel[:3, :3], rel[:3, 3]
            m = robot.inertias[i, 5, 5]
            inertia = rot @ robot.inertias[i, :3, :3] @ rot.T + m * _skew_square(c)
            values = (m, *(m * c), inertia[0, 0], inertia[0, 1], inertia[0, 2],
                      inertia[1, 1], inertia[1, 2], inertia[2, 2])
            pi[self.layout.links[i]] = values
        friction = robot.friction if robot.friction is not None else np.zeros((self.dof, 4))
        armature = robot.armature if robot.armature is not None else np.zeros(self.dof)
        terms = np.column_stack([friction[:, 0], friction[:, 1], friction[:, 3], armature])
        present = self.layout.joints >= 0
        pi[self.layout.joints[present]] = terms[present]
        return pi

    def links_of(self, pi: np.ndarray) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """Per link (m, COM pose at home in the base frame (4×4), inertia about the COM in
        that pose's axes), from π; the COM frame keeps F_i's orientation."""
        out = []
        for i in range(self.dof):
            m, hx, hy, hz, ixx, ixy, ixz, iyy, iyz, izz = pi[self.layout.links[i]]
            c = np.array([hx, hy, hz]) / m
            inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            pose = self.frames[i].copy()
            pose[:3, 3] = self.frames[i][:3, :3] @ c + self.frames[i][:3, 3]
            out.append((float(m), pose, inertia - m * _skew_square(c)))
        return out

    def joint_terms(self, pi: np.ndarray) -> np.ndarray:
        """(n, 4) :data:`JOINT_FIELDS` of π, 0 where the regressor has no column."""
        idx = self.layout.joints
        return np.where(idx >= 0, pi[np.maximum(idx, 0)], 0.0)

    def pseudo_inertias(self, pi: np.ndarray) -> np.ndarray:
        """(n, 4, 4) pseudo-inertias of π."""
        return np.array([pseudo_inertia(pi[row]) for row in self.layout.links])

    def consistency_margin(self, pi: np.ndarray) -> np.ndarray:
        """Per link, the smallest eigenvalue of its pseudo-inertia (≥ 0: consistent)."""
        return np.array([np.linalg.eigvalsh(j)[0] for j in self.pseudo_inertias(pi)])


def layout_from_names(names: Sequence[str], link_names: Sequence[str],
                      joint_names: Sequence[str]) -> Layout:
    """The layout of parameters named ``<link>.<field>`` / ``<joint>.<field>`` with the
    fields of :data:`LINK_FIELDS` (or ``mx, my, mz`` for h) and :data:`JOINT_FIELDS`."""
    aliases = {"mx": "hx", "my": "hy", "mz": "hz", "mcx": "hx", "mcy": "hy", "mcz": "hz",
               "Fv": "viscous", "Fc": "coulomb", "off": "offset", "Ia": "armature"}
    where = {}
    for k, name in enumerate(names):
        owner, _, field = name.rpartition(".")
        where[owner, aliases.get(field, field)] = k
    links = np.array([[where[link, f] for f in LINK_FIELDS] for link in link_names])
    joints = np.array([[where.get((joint, f), -1) for f in JOINT_FIELDS]
                       for joint in joint_names])
    return Layout(tuple(names), links, joints)


def from_package(robot: Robot, package) -> IdentificationModel:
    """The model of ``robot`` with the generated ``regressor`` of ``package`` (a
    :class:`sim.loader.GeneratedPackage` generated from ``robot``).

    π's layout is :mod:`codegen.regressor`'s: per link (m, m c, I about the link frame's
    origin) in the link frame (base axes at home, origin on the joint), then the joints'
    Fv, Fc, off and Ia where the description has them.
    """
    from codegen.regressor import link_origins, parameter_names

    if "regressor" not in package.function_names:
        raise ValueError(f"{package.folder}: no generated regressor; regenerate the package "
                         "with this kanegen (kanegen generate)")
    numeric = robot.numeric()
    values = {prm.symbol: prm.value for prm in robot.parameters}
    frames = np.tile(np.eye(4), (robot.dof, 1, 1))
    for i, origin in enumerate(link_origins(robot)):
        frames[i, :3, 3] = np.array(origin.xreplace(values).evalf(17), dtype=float).ravel()
    layout = layout_from_names(parameter_names(robot), [j.link.name for j in robot.joints],
                               [j.name for j in robot.joints])
    function = package.function("regressor")
    model = IdentificationModel(lambda q, qd, qdd: function(q, qd, qdd), layout, frames,
                                numeric, tuple(j.name for j in robot.joints), robot)
    if "base_regressor" not in package.function_names:
        return model
    generated = package.function("base_regressor")
    with_base = replace(model, base_regressor=lambda q, qd, qdd: generated(q, qd, qdd))
    rng = np.random.default_rng(0)
    state = rng.standard_normal((3, 2, robot.dof))
    Y1 = with_base.Yb(*state)
    if Y1.shape[-1] != with_base.base.size or not np.allclose(
            Y1, model.Y(*state)[..., with_base.base.independent], rtol=1e-12, atol=1e-12):
        raise ValueError(f"{package.folder}: its base_regressor is not the base parameters' "
                         "columns of its regressor; regenerate the package with this kanegen "
                         "(kanegen generate)")
    return with_base
