"""The regressor's generated functions (see :mod:`codegen.regressor` for π's convention):

====================  ================  ======  ==========================================
function              inputs            output  equation
====================  ================  ======  ==========================================
regressor             q, qd, qdd, p     (n, P)  τ = Y(q, q̇, q̈) π (with friction, armature)
standard_parameters   p                 (P,)    π of the description
base_regressor        q, qd, qdd, p     (n, b)  τ = Y₁ π_b (Y's independent columns)
base_parameters       pi[, p]           (b,)    π_b = π₁ + K π₂ (:mod:`codegen.base_parameters`)
====================  ================  ======  ==========================================

and on a fixed base the passivity (Slotine–Li) regressor, with the same columns:

=========================  ======================  ======  ====================================
function                   inputs                  output  equation
=========================  ======================  ======  ====================================
passivity_regressor        q, qd, qd_r, qdd_r, p   (n, P)  M q̈_r + C q̇_r + G + τ_f(q̇) = Y_r π
base_passivity_regressor   q, qd, qd_r, qdd_r, p   (n, b)  the same = Y_r1 π_b (base_regressor's
                                                           columns)
=========================  ======================  ======  ====================================

(``passivity_torque``'s terms: C the Christoffel matrix, the friction of the actual q̇, the
armature's column q̈_r). The base parameters' relations hold for it too: τ_r depends on π
through M(q) and G(q) only (C is M's Christoffel matrix), which π_b determines.

On a floating base n is the velocity's size nv = n_joints + 6 (the free-flyer's rows
[f; n] first) and π starts with the base link's ten, in the base frame.

``standard_parameters`` gives the nominal π without SymPy (at the runtime parameters'
values when the description has some; it takes no input when it has none). The outputs'
docs (manifest, C header, docstrings) name every entry: Y's and π's columns by
:func:`codegen.regressor.parameter_names`, Y₁'s by its standard column, π_b's by its
expression π_b[k] = π₁[k] + Σ K[k, l] π₂[l].
"""

from __future__ import annotations

import sympy as sp

from codegen.base_parameters import base_parameters
from codegen.emit.function_spec import (
    JOINT_TERMS,
    Family,
    FunctionSpec,
    Output,
    Pinocchio,
    standard_inputs,
)
from codegen.emit.program import Program, build_program, select_outputs
from codegen.regressor import (
    LINK_PARAMETERS,
    derive_passivity_regressor,
    derive_regressor,
    standard_parameters,
)
from codegen.robot import Robot

#: One line on π's layout, for the generated docs.
LAYOUT = (f"per link ({', '.join(LINK_PARAMETERS)}) in its link frame (base axes at home, "
          "origin on the joint, I about the origin), then per joint its Fv, Fc, off "
          "(friction law) and Ia (armature) where the description has them")
#: A floating base's: its link's ten first, in the base frame.
FLOATING_LAYOUT = ("the floating base link's ten in the base frame (origin and axes, I about "
                   "the origin) first, then " + LAYOUT)


def layout(robot: Robot) -> str:
    """π's layout in one line (:data:`LAYOUT`, or :data:`FLOATING_LAYOUT`)."""
    return FLOATING_LAYOUT if robot.floating else LAYOUT

REGRESSOR = FunctionSpec(
    "regressor", "Joint-torque regressor Y: tau = Y(q, qd, qdd) pi.", ("q", "qd", "qdd"),
    (Output("Y", ("n", "P")),), reference="sim.bench.cases:regressor_reference",
    reference_takes_robot=True,
    pinocchio=Pinocchio("computeJointTorqueRegressor",
                        "pinocchio::computeJointTorqueRegressor(model, data, s.q[k], s.qd[k], "
                        "s.qdd[k])", "data.jointTorqueRegressor", convert="regressor_map"),
    terms=JOINT_TERMS, bench=True)
STANDARD_PARAMETERS = FunctionSpec(
    "standard_parameters", "Standard parameters pi of the description.", (),
    (Output("pi", ("P",)),))
BASE_REGRESSOR = FunctionSpec(
    "base_regressor", "Base regressor Y1 (Y's independent columns): tau = Y1 pi_b.",
    ("q", "qd", "qdd"), (Output("Y1", ("n", "b")),),
    reference="sim.bench.cases:base_regressor_reference", reference_takes_robot=True,
    terms=JOINT_TERMS, bench=True)
BASE_PARAMETERS = FunctionSpec(
    "base_parameters", "Base parameters pi_b = pi1 + K pi2.", ("pi",), (Output("pi_b", ("b",)),))
PASSIVITY_REGRESSOR = FunctionSpec(
    "passivity_regressor", "Passivity regressor Y_r: M qdd_r + C(q, qd) qd_r + G + tau_f(qd) "
    "= Y_r(q, qd, qd_r, qdd_r) pi.", ("q", "qd", "qd_r", "qdd_r"), (Output("Y_r", ("n", "P")),),
    symbol="Y_r", reference="sim.bench.cases:passivity_regressor_reference",
    reference_takes_robot=True, terms=JOINT_TERMS, bench=True)
BASE_PASSIVITY_REGRESSOR = FunctionSpec(
    "base_passivity_regressor", "Base passivity regressor Y_r1 (base_regressor's columns): "
    "M qdd_r + C qd_r + G + tau_f = Y_r1 pi_b.", ("q", "qd", "qd_r", "qdd_r"),
    (Output("Y_r1", ("n", "b")),), symbol="Y_r1",
    reference="sim.bench.cases:base_passivity_regressor_reference", reference_takes_robot=True,
    terms=JOINT_TERMS, bench=True)


def _named(what: str, names) -> str:
    return f"{what}: " + ", ".join(f"{k}: {name}" for k, name in enumerate(names))


def regressor_programs(robot: Robot) -> list[Program]:
    """``regressor``, ``standard_parameters``, ``base_regressor`` and ``base_parameters`` of
    ``robot`` (``base_regressor`` is ``regressor``'s program, pruned), then on a fixed base
    ``passivity_regressor`` and ``base_passivity_regressor`` (the same, of the passivity
    torque). They need the robot only, not its derived model:
    :func:`codegen.emit.pipeline.generate` builds them in a worker process while it
    derives the model."""
    reg = derive_regressor(robot)
    n, size = reg.Y.shape
    inputs = standard_inputs(reg.q, reg.qd, reg.qdd, reg.params)
    regressor = build_program(REGRESSOR.name, f"Joint-torque regressor Y: tau = Y pi, pi "
                              f"{layout(robot)}.", inputs.of(REGRESSOR), reg.definitions,
                              REGRESSOR.output(doc=_named("columns", reg.names), n=n, P=size),
                              list(reg.Y))
    base = base_parameters(reg.robot, reg)
    programs = [
        regressor,
        build_program(STANDARD_PARAMETERS.name, f"Standard parameters pi of the description "
                      f"({size}): {layout(robot)}.", inputs.of(STANDARD_PARAMETERS), [],
                      STANDARD_PARAMETERS.output(doc=_named("entries", reg.names), P=size),
                      list(standard_parameters(robot))),
        *base_programs(reg, regressor, base),
    ]
    if not robot.floating:   # the passivity regressor is a fixed base's only (not yet floating)
        programs += passivity_programs(robot, base)
    return programs


def passivity_programs(robot: Robot, base) -> list[Program]:
    """``passivity_regressor`` of a fixed-base ``robot`` and ``base_passivity_regressor``
    (its program pruned to the columns ``base`` keeps: ``base_regressor``'s)."""
    reg = derive_passivity_regressor(robot)
    n, size = reg.Y.shape
    inputs = (standard_inputs(reg.q, reg.qd, reg.qdd, reg.params)
              .plus("qd_r", "reference velocities (Slotine-Li qd_r)", reg.qd_r)
              .plus("qdd_r", "reference accelerations (Slotine-Li qdd_r)", reg.qdd_r))
    terms = (" + tau_f(qd)" if robot.has_friction else "") + (
        " (armature column qdd_r)" if robot.has_armature else "")
    program = build_program(
        PASSIVITY_REGRESSOR.name, f"Passivity (Slotine-Li) regressor Y_r: M(q) qdd_r + "
        f"C(q, qd) qd_r + G(q){terms} = Y_r pi, C the Christoffel matrix (passivity_torque), "
        f"pi {layout(robot)}.", inputs.of(PASSIVITY_REGRESSOR), reg.definitions,
        PASSIVITY_REGRESSOR.output(doc=_named("columns", reg.names), n=n, P=size), list(reg.Y))
    kept = [i * size + k for i in range(n) for k in base.independent]   # Y_r row-major
    return [program, select_outputs(
        program, BASE_PASSIVITY_REGRESSOR.name, f"Base passivity regressor Y_r1 ({base.rank} "
        "columns of Y_r, base_regressor's): M qdd_r + C qd_r + G + tau_f = Y_r1 pi_b.",
        BASE_PASSIVITY_REGRESSOR.output(doc=_named(
            "columns (the standard ones kept)", [reg.names[k] for k in base.independent]),
            n=n, b=base.rank), kept)]


def _readable(base) -> list[str]:
    """π_b's entries as text (K's floats to 6 digits when it is not exact: the text of
    ``sp.N(e, 6)``, its Floats rounded in place, without evaluating the sum again)."""
    names = sp.symbols(base.names, real=True) if base.names else ()
    out = base.expressions(names)
    if base.exact:
        return [str(e) for e in out]
    return [str(e.xreplace({f: sp.Float(f, 6) for f in e.atoms(sp.Float)})) for e in out]


def base_programs(reg, regressor: Program, base) -> list[Program]:
    """``base_regressor`` (Y's independent columns: ``regressor``'s code, pruned) and
    ``base_parameters`` (π → π_b) of ``base`` (:func:`codegen.base_parameters.base_parameters`
    of ``reg``)."""
    n = reg.Y.shape[0]
    b, size = base.rank, len(base.names)
    pi = tuple(sp.Symbol(f"pi{k + 1}", real=True) for k in range(size))
    columns = reg.Y.shape[1]
    kept = [i * columns + k for i in range(n) for k in base.independent]   # Y row-major
    how = "exact" if base.exact else "least squares at the default parameters"
    expressions = base.expressions(pi)
    used = set().union(*(sp.sympify(e).free_symbols for e in expressions)) & set(reg.params)
    inputs = standard_inputs(reg.q, reg.qd, reg.qdd, reg.params).plus(
        "pi", "standard parameters (see standard_parameters)", pi)
    return [
        select_outputs(regressor, BASE_REGRESSOR.name, f"Base regressor Y1 ({b} independent "
                       f"columns of Y, rank tolerance {base.tolerance:.1e}): tau = Y1 pi_b.",
                       BASE_REGRESSOR.output(doc=_named(
                           "columns (the standard ones kept)",
                           [reg.names[k] for k in base.independent]), n=n, b=b), kept),
        build_program(BASE_PARAMETERS.name, f"Base parameters pi_b = pi1 + K pi2 ({b} of "
                      f"{size}; K {how}).", inputs.of(BASE_PARAMETERS, with_p=bool(used)), [],
                      BASE_PARAMETERS.output(doc=_named("entries", _readable(base)), b=b),
                      expressions),
    ]


REGRESSORS = Family("regressors", (REGRESSOR, STANDARD_PARAMETERS, BASE_REGRESSOR,
                                   BASE_PARAMETERS, PASSIVITY_REGRESSOR,
                                   BASE_PASSIVITY_REGRESSOR), regressor_programs,
                    source="robot", floating=True)
"""On a floating base without the passivity regressors (:func:`regressor_programs`)."""
