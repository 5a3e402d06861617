"""Joint friction and motor armature, added to a rigid-arm :class:`DynamicsModel`.

The derivations (:mod:`codegen.kane`, :mod:`codegen.recursive`) give the rigid arm
M_r(q) q̈ + C(q, q̇) q̇ + G(q) = τ. Each joint may add (see :class:`codegen.robot.Joint`)

- an armature a_i = I_m,i k_r,i² (rotor inertia reflected through the gearbox), so
  M = M_r + diag(a);
- a friction τ_f,i(q̇_i) = F_v q̇_i + F_c sgn(q̇_i) + τ_0 (sgn(0) = 0), or with
  F_c tanh(q̇_i/ε) for a smooth Coulomb term; τ_0 is a constant torque.

:func:`with_joint_terms` returns the model of M q̈ + C q̇ + G + τ_f(q̇) = τ:

====  ==========================================  ==================================
name  expression                                  includes
====  ==========================================  ==================================
M     M_r + diag(a)                               armature
C     Christoffel matrix of M_r (a is constant)   neither
G     G(q)                                        neither
h     C q̇ + G + τ_f(q̇)                            friction
tau   M q̈ + h                                     both
F     τ_f(q̇)                                      friction
====  ==========================================  ==================================

so M q̈ + h = τ holds for every function built from the model, and a model of a robot
without friction or armature is returned unchanged (its generated code is too). The
terms sit at the model level, outside the derivation, so they compose with either.
"""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from codegen.model import DynamicsModel, Matrix
from codegen.robot import Robot


def friction_torque(robot: Robot, qd) -> Matrix:
    """τ_f(q̇) of ``robot`` (n×1), zero for frictionless joints."""
    return Matrix([j.friction.torque(v) if j.friction is not None else sp.S.Zero
                   for j, v in zip(robot.joints, qd, strict=True)])


def armature(robot: Robot) -> list[sp.Expr]:
    """The armatures a_i of ``robot``'s joints (0 where none is given)."""
    return [sp.sympify(j.armature) for j in robot.joints]


def with_joint_terms(model: DynamicsModel) -> DynamicsModel:
    """``model`` with its robot's friction in h, τ and F, and armature on M's diagonal.

    The robot's non-runtime parameters are substituted (as the derivation does), so the
    coefficients are numbers or expressions of the runtime parameters.
    """
    robot = model.robot.resolved()
    has_friction, has_armature = robot.has_friction, robot.has_armature
    if not (has_friction or has_armature):
        return model
    n, base = robot.nv, robot.nv - robot.dof    # a floating base's six have neither
    a = [sp.S.Zero] * base + armature(robot)
    friction = (Matrix([*[sp.S.Zero] * base, *friction_torque(robot, model.qd[base:])])
                if has_friction else Matrix.zeros(n, 1))
    mass = Matrix(model.M + sp.diag(*a)) if has_armature else model.M
    inertial = Matrix([a[i] * model.qdd[i] for i in range(n)])
    return replace(
        model,
        M=mass,
        h=Matrix(model.h + friction),
        tau=Matrix(model.tau + inertial + friction),
        F=friction if has_friction else None,
    )
