"""The revolute joint: a rotation by the angle q about a line (URDF revolute, continuous).

The description gives a unit axis ω and a point p on it (base frame at home); the
twist is ξ = [ω; −ω × p], nq = nv = 1.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp

from codegen.joints.base import JointKind, Matrix, Pose
from codegen.lie import hat


class Revolute(JointKind):
    name = "revolute"
    urdf_types = ("revolute", "continuous")
    urdf_limited = ("revolute",)
    point = "a point on the revolute axis"
    trigonometric = True
    line_style = "-"
    pinocchio_joint = "RZ"
    pinocchio_code = 0

    def motion_subspace(self, axis: Matrix, point: Matrix | None) -> Matrix:
        assert point is not None
        return Matrix.vstack(axis, -axis.cross(point))

    def exponential(self, screw: Matrix, q: Sequence[sp.Expr],
                    trig: tuple[sp.Expr, sp.Expr] | None = None) -> Pose:
        """|ω| = 1: R = 1 + ω̂ s + ω̂²(1 − c), p = (1 − R)(ω × v) + ω ωᵀ v θ, with
        (s, c) = ``trig``, sin θ and cos θ."""
        assert trig is not None
        (theta,), (s, c) = q, trig
        w, v = screw[:3, 0], screw[3:, 0]
        wh = hat(w)
        rot = (sp.eye(3) + wh * s + wh * wh * (1 - c)).applyfunc(sp.expand)
        pos = ((sp.eye(3) - rot) * w.cross(v) + w * (w.T * v)[0] * theta).applyfunc(sp.expand)
        return Matrix(rot), Matrix(pos)

    def description_geometry(self, screw: np.ndarray) -> dict[str, np.ndarray]:
        """axis ω and the point ω × v, the foot of the perpendicular from the origin."""
        w, v = screw[:3], screw[3:]
        return {"axis": w, "point": np.cross(w, v)}


REVOLUTE = Revolute()
