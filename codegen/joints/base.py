"""The protocol every joint kind follows (one module per kind beside this one).

A kind is what a description's ``type = "..."`` names: how its joint moves the link it
carries. Conventions (:mod:`codegen.robot`): twists ξ = [ω; v], angular part first, in
the base frame at home (q = 0); a joint's configuration has ``nq`` coordinates and its
velocity ``nv``; the motion subspace S (6 × nv) maps the joint velocity to the twist it
adds, so that the exponential's derivative at q = 0 is S: ∂e^{ξ̂q}/∂q at 0 = ξ̂.
Everything the generator, the loaders and the tools ask of a joint's type is an
attribute or a method here; no module outside :mod:`codegen.joints` compares a joint's
type with a name (tests/test_joints.py checks the source).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np
import sympy as sp

Matrix = sp.ImmutableMatrix
Pose = tuple[Matrix, Matrix]  # (R, p): rotation and position


class JointKind(ABC):
    """One kind of joint, a stateless singleton (``REVOLUTE``, ``PRISMATIC``, ...).

    Attributes
    ----------
    name
        The description's spelling (TOML ``type``, ``Joint.type``).
    urdf_types
        The URDF ``<joint type>`` values imported as this kind.
    urdf_limited
        Those of ``urdf_types`` whose ``<limit>`` bounds the range (URDF's continuous
        joint is a revolute joint without one).
    nq, nv
        Sizes of the joint's configuration and velocity.
    point
        What a description's ``point`` key is for this kind (for the error naming a
        missing one), or None: the kind takes no point, its frame stays at its parent's
        origin.
    trigonometric
        Whether its exponential is written with sin qᵢ and cos qᵢ (the symbols
        ``s_qi``, ``c_qi`` of :func:`codegen.symbols.sincos`), a rotation by the angle
        qᵢ about its axis; such a joint's frame may be turned so that z is the axis
        (:mod:`codegen.frames`).
    line_style
        How ``kanegen show`` draws its axis (a matplotlib line style).
    pinocchio_joint, pinocchio_code
        The Pinocchio joint model about the local z axis (``pin.JointModel<name>``) of
        the reference model (:mod:`sim.pinocchio_model`), and its code in the C++ timing
        loop's numbers (``templates/cpp/pinocchio_loop.cpp.j2``).
    """

    name: str
    urdf_types: tuple[str, ...]
    urdf_limited: tuple[str, ...]
    nq: int = 1
    nv: int = 1
    point: str | None
    trigonometric: bool
    line_style: str
    pinocchio_joint: str
    pinocchio_code: int

    @property
    def has_point(self) -> bool:
        """Whether the description gives a point (on the axis, at the centre)."""
        return self.point is not None

    @abstractmethod
    def motion_subspace(self, axis: Matrix, point: Matrix | None) -> Matrix:
        """S (6 × nv, [ω; v] rows) in the base frame at home, from the description's
        ``axis`` and ``point``; for nv = 1 the joint's screw ξ."""

    @abstractmethod
    def exponential(self, screw: Matrix, q: Sequence[sp.Expr],
                    trig: tuple[sp.Expr, sp.Expr] | None = None) -> Pose:
        """The joint's displacement at its configuration ``q`` (``nq`` coordinates) as
        (R, p): e^{ξ̂θ}, eq. (5), for q = (θ,); ``trig`` = (sin θ, cos θ) (as symbols) when
        the kind is ``trigonometric``, None otherwise."""

    @abstractmethod
    def description_geometry(self, screw: np.ndarray) -> dict[str, np.ndarray]:
        """The description keys (``axis``, ``point``) of a joint with the numeric twist
        ``screw`` (6,): the inverse of :meth:`motion_subspace` (a point on the line)."""

    def __repr__(self) -> str:
        return f"<joint kind {self.name}>"
