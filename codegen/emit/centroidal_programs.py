"""The centre of mass and centroidal momentum of a floating robot, as Programs.

=============================  ========  ========  =========================================
function                       inputs    output    value
=============================  ========  ========  =========================================
center_of_mass                 q         (3,)      c, world
center_of_mass_jacobian        q         (3, nv)   J_c: ċ = J_c v
center_of_mass_drift           q, qd     (3,)      J̇_c v: c̈ at q̈ = 0
centroidal_momentum_matrix     q         (6, nv)   A_G, rows [k_G; l]
centroidal_momentum            q, qd     (6,)      h_G = A_G v = [k_G; l]
centroidal_momentum_bias       q, qd     (6,)      Ȧ_G v: ḣ_G at q̈ = 0
=============================  ========  ========  =========================================

Generated for floating robots only. q = [p; x, y, z, w; joints] (nq), qd = v =
[v_b; ω_b; joints] (nv, the base's rates in its frame). k_G is the angular momentum about
the centre of mass, l = m ċ the linear momentum, both in world axes: **moment first**,
kanegen's order for wrenches and momenta. Pinocchio's ``data.Ag``, ``hg`` and ``dhg``
are [l; k_G]: ours with the two halves of the rows swapped. The counterparts:
``centerOfMass``, ``jacobianCenterOfMass``, ``centerOfMass(q, v, 0)``'s ``acom[0]``,
``computeCentroidalMap``, ``computeCentroidalMomentum`` and
``computeCentroidalMomentumTimeVariation(q, v, 0)``'s ``dhg``.

The derivation and its conventions: :mod:`codegen.centroidal` (M's base rows moved to
the centre of mass, and the base wrench of the RNEA without gravity, on the model's
definitions). ``p`` is an input only when the outputs use a runtime parameter (a mass,
say; g never enters).
"""

from __future__ import annotations

import sympy as sp

from codegen.centroidal import centroidal
from codegen.emit.function_spec import Family, FunctionSpec, Output, Pinocchio, standard_inputs
from codegen.emit.program import Program, build_program, prune
from codegen.model import DynamicsModel

_ROWS = ("rows [k_G; l]: angular momentum about the CoM, then linear momentum, world axes "
         "(Pinocchio's [l; k_G] swapped)")
CENTER_OF_MASS = FunctionSpec(
    "center_of_mass", "Centre of mass c(q) of the whole robot in the world frame.",
    ("q",), (Output("c", (3,)),), symbol="c",
    pinocchio=Pinocchio("centerOfMass", "pinocchio::centerOfMass(model, data, s.q[k])",
                        "data.com[0]"),
    bench=True)
CENTER_OF_MASS_JACOBIAN = FunctionSpec(
    "center_of_mass_jacobian", "Jacobian J_c(q) of the centre of mass, world axes: "
    "cdot = J_c v, columns in v's order (the free-flyer's six (v_b, w_b) first).",
    ("q",), (Output("J_c", (3, "n")),), symbol="J_c",
    pinocchio=Pinocchio("jacobianCenterOfMass",
                        "pinocchio::jacobianCenterOfMass(model, data, s.q[k])", "data.Jcom"),
    bench=True)
CENTER_OF_MASS_DRIFT = FunctionSpec(
    "center_of_mass_drift", "Jdot_c(q, v) v: the centre of mass's acceleration at qdd = 0, "
    "world axes (cddot = J_c qdd + Jdot_c v).",
    ("q", "qd"), (Output("a_c", (3,)),), symbol="J̇_c v",
    pinocchio=Pinocchio("centerOfMass",
                        "pinocchio::centerOfMass(model, data, s.q[k], s.qd[k], g_zero)",
                        "data.acom[0]", zero_acceleration=True, data="acom[0]",
                        note="pin.centerOfMass(q, v, 0).acom"),
    bench=True)
CENTROIDAL_MOMENTUM_MATRIX = FunctionSpec(
    "centroidal_momentum_matrix", f"Centroidal momentum matrix A_G(q): h_G = A_G v, {_ROWS}; "
    "columns in v's order.",
    ("q",), (Output("A_G", (6, "n")),), symbol="A_G",
    pinocchio=Pinocchio("computeCentroidalMap",
                        "pinocchio::computeCentroidalMap(model, data, s.q[k])", "data.Ag",
                        "angular_first(data.Ag)", convert="linear_first"),
    bench=True)
CENTROIDAL_MOMENTUM = FunctionSpec(
    "centroidal_momentum", f"Centroidal momentum h_G(q, v) = A_G v, {_ROWS}.",
    ("q", "qd"), (Output("h_G", (6,)),), symbol="h_G",
    pinocchio=Pinocchio("computeCentroidalMomentum",
                        "pinocchio::computeCentroidalMomentum(model, data, s.q[k], s.qd[k])",
                        "data.hg.angular()", "angular_first(data.hg.toVector())",
                        convert="linear_first"),
    bench=True)
CENTROIDAL_MOMENTUM_BIAS = FunctionSpec(
    "centroidal_momentum_bias", f"Adot_G(q, v) v: the rate of h_G at qdd = 0, {_ROWS} "
    "(hdot_G = A_G qdd + Adot_G v; no gravity).",
    ("q", "qd"), (Output("dh_G", (6,)),), symbol="Ȧ_G v",
    pinocchio=Pinocchio("computeCentroidalMomentumTimeVariation",
                        "pinocchio::computeCentroidalMomentumTimeVariation(model, data, s.q[k], "
                        "s.qd[k], g_zero)", "data.dhg.angular()",
                        "angular_first(data.dhg.toVector())", convert="linear_first",
                        zero_acceleration=True,
                        note="pin.computeCentroidalMomentumTimeVariation(q, v, 0)"),
    bench=True)
SPECS = (CENTER_OF_MASS, CENTER_OF_MASS_JACOBIAN, CENTER_OF_MASS_DRIFT,
         CENTROIDAL_MOMENTUM_MATRIX, CENTROIDAL_MOMENTUM, CENTROIDAL_MOMENTUM_BIAS)


def centroidal_programs(model: DynamicsModel) -> list[Program]:
    """The six functions of :data:`SPECS`, in that order, on the model's definitions."""
    robot = model.robot
    cen = centroidal(model)
    definitions = [*model.definitions, *cen.definitions]
    inputs = standard_inputs(model.q, model.qd, params=model.params)
    params = set(model.params)

    def program(spec: FunctionSpec, exprs) -> Program:
        exprs = [sp.sympify(e) for e in exprs]
        used = set().union(*(e.free_symbols for e in exprs),
                           *(e.free_symbols for _, e in prune(definitions, exprs)))
        return build_program(spec.name, spec.summary,
                             inputs.of(spec, with_p=bool(used & params)), definitions,
                             spec.output(n=robot.nv), exprs)

    return [program(CENTER_OF_MASS, cen.com), program(CENTER_OF_MASS_JACOBIAN, cen.com_jacobian),
            program(CENTER_OF_MASS_DRIFT, cen.com_drift),
            program(CENTROIDAL_MOMENTUM_MATRIX, cen.matrix),
            program(CENTROIDAL_MOMENTUM, cen.momentum),
            program(CENTROIDAL_MOMENTUM_BIAS, cen.bias)]


CENTROIDAL = Family("centroidal", SPECS, centroidal_programs, floating=True, fixed=False)
