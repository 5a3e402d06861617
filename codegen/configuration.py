"""The configuration manifold of a robot: integrate, difference, normalize, neutral and
the Jacobians of integrate, as SymPy expressions.

Conventions (Pinocchio's, :mod:`codegen.joints.free_flyer`): on a floating base
(:attr:`codegen.robot.Robot.floating`) q = [p (3); quaternion x, y, z, w (4); joints (n)]
(nq = n + 7) and v = [v_b (3); ω_b (3), base frame; joint velocities (n)] (nv = n + 6);
on a fixed base q and v are the n joint coordinates and velocities (nq = nv = n).
Every joint (revolute, prismatic) is a vector space, so only the base is a Lie group:

- ``integrate(q, v)`` = q ⊕ v (nq): the base M₁ = M₀ exp6(v_base)
  (:func:`codegen.joints.free_flyer.integrate`), the joints q + v;
- ``difference(q0, q1)`` = q₁ ⊖ q₀ (nv): log6(M₀⁻¹ M₁) of the base, q₁ − q₀ of the joints,
  so integrate(q0, difference(q0, q1)) = q1 (its quaternion up to sign);
- ``normalize(q)`` (nq): the base quaternion divided by its norm, the rest as is;
- ``neutral`` (nq numbers): base [0, 0, 0, 0, 0, 0, 1], joints 0;
- ``dintegrate_dq(q, v)``, ``dintegrate_dv(q, v)`` (nv × nv): Pinocchio's ``dIntegrate``
  ARG0 and ARG1, derivatives on the tangent space: q ⊕ v ⊕ δ's base is
  (q ⊕ v) ⊕ (Ad(exp6(v))⁻¹ δ) for a change δ of q (as q ⊕ δ), and exp6(v + δ) =
  exp6(v) exp6(Jexp6(v) δ) for a change δ of v; the identity on the joints.

A non-unit base quaternion in q is taken as the orientation it names (q/|q|): integrate
returns a unit quaternion, difference does not depend on the norms. On a fixed base the
maps are the vector space's (q + v, q1 − q0, the identity).

Every expression is branch-free (no Piecewise) and accurate at small angles, ω = 0
exactly included (:func:`codegen.joints.free_flyer.coefficients`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from codegen.joints import free_flyer
from codegen.robot import Robot
from codegen.symbols import vector

__all__ = ["ConfigurationMaps", "configuration_maps", "difference", "dintegrate_dq",
           "dintegrate_dv", "integrate", "neutral", "normalize"]


def _split(robot: Robot) -> tuple[int, int]:
    """(base's nq, base's nv): (7, 6) on a floating base, else (0, 0)."""
    return (free_flyer.NQ, free_flyer.NV) if robot.floating else (0, 0)


def _check(robot: Robot, q: Sequence, v: Sequence | None = None) -> None:
    if len(q) != robot.nq or (v is not None and len(v) != robot.nv):
        raise ValueError(f"{robot.name}: q of {len(q)} and v of "
                         f"{None if v is None else len(v)} entries; nq = {robot.nq}, "
                         f"nv = {robot.nv}")


def integrate(robot: Robot, q: Sequence[sp.Expr], v: Sequence[sp.Expr]) -> list[sp.Expr]:
    """q ⊕ v (nq entries): exp6 on the base (floating), q + v on the joints."""
    _check(robot, q, v)
    bq, bv = _split(robot)
    base = free_flyer.integrate(q[:bq], v[:bv]) if robot.floating else []
    return base + [q[bq + i] + v[bv + i] for i in range(robot.dof)]


def difference(robot: Robot, q0: Sequence[sp.Expr], q1: Sequence[sp.Expr]) -> list[sp.Expr]:
    """q₁ ⊖ q₀ (nv entries): log6(M₀⁻¹ M₁) of the base (floating), q₁ − q₀ of the joints."""
    _check(robot, q0)
    _check(robot, q1)
    bq, _ = _split(robot)
    base = free_flyer.difference(q0[:bq], q1[:bq]) if robot.floating else []
    return base + [q1[bq + i] - q0[bq + i] for i in range(robot.dof)]


def normalize(robot: Robot, q: Sequence[sp.Expr]) -> list[sp.Expr]:
    """q with the base quaternion divided by its norm (nq entries; q itself on a fixed base)."""
    _check(robot, q)
    bq, _ = _split(robot)
    base = free_flyer.normalize(q[:bq]) if robot.floating else []
    return base + list(q[bq:])


def neutral(robot: Robot) -> tuple[sp.Integer, ...]:
    """The neutral configuration (nq numbers): base [0, 0, 0, 0, 0, 0, 1], joints 0."""
    base = free_flyer.NEUTRAL if robot.floating else ()
    return tuple(sp.Integer(e) for e in (*base, *[0] * robot.dof))


def _block_diagonal(robot: Robot, block: list[list[sp.Expr]]) -> sp.Matrix:
    """The nv × nv matrix of ``block`` (6 × 6, on a floating base) and the identity."""
    out = sp.eye(robot.nv)
    for i, row in enumerate(block):
        for j, e in enumerate(row):
            out[i, j] = e
    return out


def dintegrate_dq(robot: Robot, q: Sequence[sp.Expr], v: Sequence[sp.Expr]) -> sp.Matrix:
    """d(q ⊕ v)/dq on the tangent space (nv × nv): Ad(exp6(v_base))⁻¹ on the base
    (:func:`codegen.joints.free_flyer.dintegrate_dq`), the identity on the joints."""
    _check(robot, q, v)
    _, bv = _split(robot)
    return _block_diagonal(robot, free_flyer.dintegrate_dq(v[:bv]) if robot.floating else [])


def dintegrate_dv(robot: Robot, q: Sequence[sp.Expr], v: Sequence[sp.Expr]) -> sp.Matrix:
    """d(q ⊕ v)/dv (nv × nv): Jexp6(v_base) on the base
    (:func:`codegen.joints.free_flyer.dintegrate_dv`), the identity on the joints."""
    _check(robot, q, v)
    _, bv = _split(robot)
    return _block_diagonal(robot, free_flyer.dintegrate_dv(v[:bv]) if robot.floating else [])


@dataclass(frozen=True)
class ConfigurationMaps:
    """Every map of :mod:`codegen.configuration` on symbol vectors of one robot.

    Attributes
    ----------
    q, v
        The symbols ``q1..q_nq``, ``v1..v_nv`` (inputs of integrate, normalize and the
        Jacobians).
    qa, qb
        ``qa1..``, ``qb1..``: difference's q0 and q1 (nq each).
    integrate, difference, normalize
        The flat expressions (nq, nv, nq).
    neutral
        nq numbers.
    dintegrate_dq, dintegrate_dv
        nv × nv matrices.
    """

    robot: Robot
    q: tuple[sp.Symbol, ...]
    v: tuple[sp.Symbol, ...]
    qa: tuple[sp.Symbol, ...]
    qb: tuple[sp.Symbol, ...]
    integrate: list[sp.Expr]
    difference: list[sp.Expr]
    normalize: list[sp.Expr]
    neutral: tuple[sp.Integer, ...]
    dintegrate_dq: sp.Matrix
    dintegrate_dv: sp.Matrix


def configuration_maps(robot: Robot) -> ConfigurationMaps:
    """:class:`ConfigurationMaps` of ``robot`` on the symbols ``q``, ``v``, ``qa``, ``qb``."""
    q, v = vector("q", robot.nq), vector("v", robot.nv)
    qa, qb = vector("qa", robot.nq), vector("qb", robot.nq)
    return ConfigurationMaps(robot, q, v, qa, qb, integrate(robot, q, v),
                             difference(robot, qa, qb), normalize(robot, q), neutral(robot),
                             dintegrate_dq(robot, q, v), dintegrate_dv(robot, q, v))
