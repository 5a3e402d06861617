"""``passivity_torque(q, qd, qd_r, qdd_r[, p]) -> tau``: the Slotine–Li torque
τ = M(q) q̈_r + C(q, q̇) q̇_r + G(q) + τ_f(q̇) as one Program.

Its recursion (one Newton–Euler pass with two velocities, C the Christoffel matrix) and
its conventions are :mod:`codegen.passivity`'s; this module declares the function and
builds its program, for fixed and floating bases (C the Christoffel matrix of
``coriolis_matrix``, Pinocchio's ``computeCoriolisMatrix`` on a free flyer). No Pinocchio
counterpart: the bench compares it with M q̈_r + C q̇_r + G + τ_f assembled from the
numeric path (fixed bases; a floating one has no numeric path).
"""

from __future__ import annotations

from codegen.emit.function_spec import (
    JOINT_TERMS,
    Family,
    FunctionSpec,
    Output,
    standard_inputs,
)
from codegen.emit.program import Program, build_program
from codegen.model import DynamicsModel
from codegen.passivity import passivity_terms
from codegen.symbols import vector

PASSIVITY_TORQUE = FunctionSpec(
    "passivity_torque", "Slotine-Li torque tau = M qdd_r + C(q, qd) qd_r + G + tau_f(qd).",
    ("q", "qd", "qd_r", "qdd_r"), (Output("tau", ("n",)),), symbol="τ_r",
    reference="sim.bench.cases:passivity_reference", terms=JOINT_TERMS,
    bench=True)


def passivity_programs(model: DynamicsModel) -> list[Program]:
    """``passivity_torque`` of ``model``, one CSE (a floating base's: nv rows, q̇_r and
    q̈_r of nv in the velocity's order, [v; ω] of the base in its frame first)."""
    n = model.robot.nv
    qd_r, qdd_r = vector("qd_r", n), vector("qdd_r", n)
    inputs = (standard_inputs(model.q, model.qd, model.qdd, model.params)
              .plus("qd_r", "reference velocities (Slotine-Li qd_r)", qd_r)
              .plus("qdd_r", "reference accelerations (Slotine-Li qdd_r)", qdd_r))
    robot = model.robot
    terms = (" + tau_f(qd)" if robot.has_friction else "") + (
        "; M includes the armature" if robot.has_armature else "")
    doc = (f"Passivity (Slotine-Li) torque tau = M(q) qdd_r + C(q, qd) qd_r + G(q){terms}, "
           "C the Christoffel matrix; one recursive pass (Newton-Euler with two velocities).")
    definitions, tau = passivity_terms(robot, model.q, model.qd, qd_r, qdd_r)
    return [build_program(PASSIVITY_TORQUE.name, doc, inputs.of(PASSIVITY_TORQUE), definitions,
                          PASSIVITY_TORQUE.output(n=n), tau)]


PASSIVITY = Family("passivity", (PASSIVITY_TORQUE,), passivity_programs, floating=True)
