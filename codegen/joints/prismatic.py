"""The prismatic joint: a translation by q along a direction (URDF prismatic).

The description gives a unit direction d and no point (base frame at home); the twist
is ξ = [0; d], nq = nv = 1, and the joint's frame stays at its parent's origin.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import sympy as sp

from codegen.joints.base import JointKind, Matrix, Pose


class Prismatic(JointKind):
    name = "prismatic"
    urdf_types = ("prismatic",)
    urdf_limited = ("prismatic",)
    point = None
    trigonometric = False
    line_style = "--"
    pinocchio_joint = "PZ"
    pinocchio_code = 1

    def motion_subspace(self, axis: Matrix, point: Matrix | None) -> Matrix:
        return Matrix.vstack(sp.zeros(3, 1), axis)

    def exponential(self, screw: Matrix, q: Sequence[sp.Expr],
                    trig: tuple[sp.Expr, sp.Expr] | None = None) -> Pose:
        """ω = 0: R = 1, p = v θ for q = (θ,)."""
        (theta,) = q
        return Matrix(sp.eye(3)), Matrix(screw[3:, 0] * theta)

    def description_geometry(self, screw: np.ndarray) -> dict[str, np.ndarray]:
        return {"axis": screw[3:]}


PRISMATIC = Prismatic()
