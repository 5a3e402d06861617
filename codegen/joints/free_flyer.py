"""The free-flyer root joint of a floating base: its coordinates and the map to twists.

A floating robot (:attr:`codegen.robot.Robot.base`) has Pinocchio's free-flyer layout
in front of its joints' coordinates:

- configuration ``q[0:7]`` = [p; x, y, z, w]: the base frame's origin in the world and
  the unit quaternion of its orientation R (world ← base), scalar last;
- velocity ``v[0:6]`` = [v_b; ω_b]: the linear velocity of the base origin and the
  angular velocity, both in the base frame (the body twist, linear part first); q̈, τ
  and M's first six rows and columns use the same order, τ[0:6] = [f; n] the wrench on
  the base in its frame.

Inside the derivation twists stay [ω; v] (:mod:`codegen.robot`): the body twist of the
base is ξ_b = [ω_b; v_b] = :func:`twist` (v[0:6]); this module is the one place that
swaps the halves. Gravity enters the base's dynamics only through its direction in the
base frame, g_b = Rᵀ g (:func:`gravity_in_base`); M does not depend on the base's pose.

A non-unit quaternion is normalised: :func:`rotation` is the rotation of q/|q| (one
division), so every generated dynamics function sees the orientation it names.
"""

from __future__ import annotations

from collections.abc import Sequence

import sympy as sp

#: Sizes of the free-flyer's configuration and velocity.
NQ, NV = 7, 6
#: Where the base position and quaternion (x, y, z, w) sit in q.
POSITION, QUATERNION = slice(0, 3), slice(3, 7)
#: Where the base's linear and angular velocity (base frame) sit in v.
LINEAR, ANGULAR = slice(0, 3), slice(3, 6)
#: The neutral configuration of the base: at the origin, not turned.
NEUTRAL = (0, 0, 0, 0, 0, 0, 1)


def twist(v: Sequence[sp.Expr]) -> tuple[list[sp.Expr], list[sp.Expr]]:
    """(ω, v) of the base's body twist [ω; v] from the free-flyer velocity [v_b; ω_b]."""
    return list(v[ANGULAR]), list(v[LINEAR])


def generalized_force(moment: Sequence[sp.Expr], force: Sequence[sp.Expr]) -> list[sp.Expr]:
    """The free-flyer's τ = [f; n] from a wrench (n, f) on the base in its frame."""
    return [*force, *moment]


def rotation(quaternion: Sequence[sp.Expr]) -> list[list[sp.Expr]]:
    """R (world ← base) of the quaternion (x, y, z, w) normalised: with s = 2 / |q|²,
    R = 1 + s (w û + û²) for u = (x, y, z), the rotation of q / |q|."""
    x, y, z, w = quaternion
    s = 2 / (x * x + y * y + z * z + w * w)
    return [[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]]


def gravity_in_base(rot: Sequence[Sequence[sp.Expr]], gravity: Sequence[sp.Expr]
                    ) -> list[sp.Expr]:
    """g_b = Rᵀ g: the world's gravity in the base frame."""
    return [sum((rot[k][a] * gravity[k] for k in range(3)), sp.S.Zero) for a in range(3)]
