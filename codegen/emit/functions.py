"""The generated function set of a robot, as :class:`~codegen.emit.program.Program` objects.

Names and argument order are the public API of ``generated.<robot>``:

===================  ====================  ======  =====================================
function             inputs                output  equation
===================  ====================  ======  =====================================
mass_matrix          q, p                  (n, n)  M(q)
coriolis_matrix      q, qd, p              (n, n)  C(q, q̇), Christoffel
gravity              q, p                  (n,)    G(q)
nonlinear_effects    q, qd, p              (n,)    h = C(q, q̇) q̇ + G(q)
inverse_dynamics     q, qd, qdd, p         (n,)    τ = M q̈ + C q̇ + G
forward_dynamics     q, qd, tau, p         (n,)    q̈ = M⁻¹ (τ − h), unrolled LDLᵀ
===================  ====================  ======  =====================================

``p`` holds the runtime parameters in the order of the robot description and is
absent when there are none.

A robot with joint friction τ_f(q̇) or motor armature (:mod:`codegen.joint_terms`) has
the model M q̈ + C q̇ + G + τ_f = τ: ``mass_matrix`` includes the armature,
``nonlinear_effects`` (h = C q̇ + G + τ_f), ``inverse_dynamics``, ``forward_dynamics``
and the control laws include both, ``coriolis_matrix`` and ``gravity`` neither; with
friction, ``friction_torque(qd, p) -> τ_f`` is generated too. A robot without either
generates exactly the rigid-arm set above. The control laws (:func:`control_programs`) add
``ntsm_torque`` and ``fntsm_torque``; their symbolic laws come from
:mod:`codegen.control`, which knows nothing of Programs.

Each function is declared once, as the :class:`~codegen.emit.function_spec.FunctionSpec`
below (families :data:`DYNAMICS` and :data:`CONTROL`); the builders take its name, inputs
(:func:`~codegen.emit.function_spec.standard_inputs`) and output from it. q̈'s LDLᵀ is
:mod:`codegen.ldlt`'s.
"""

from __future__ import annotations

from codegen.control import GainSymbols, PDSymbols, baseline_law, control_law
from codegen.emit.function_spec import (
    ARMATURE,
    FRICTION,
    JOINT_TERMS,
    Family,
    FunctionSpec,
    Output,
    Pinocchio,
    standard_inputs,
)
from codegen.emit.program import Program, build_program
from codegen.gains import BASELINES, GAINS_LAYOUT, PD_GAINS_LAYOUT, PROGRAMS
from codegen.ldlt import factorize, solve
from codegen.model import Definitions, DynamicsModel
from codegen.symbols import vector

_SQUARE, _VECTOR = ("n", "n"), ("n",)

MASS_MATRIX = FunctionSpec(
    "mass_matrix", "Joint-space mass matrix M(q), armature on the diagonal.", ("q",),
    (Output("M", _SQUARE),), symbol="M", reference="sim.numeric:mass_matrix",
    pinocchio=Pinocchio("crba", "pinocchio::crba(model, data, s.q[k])", "data.M",
                        convert="mirror_upper"),
    terms=frozenset((ARMATURE,)), model_output="M", bench=True)
CORIOLIS_MATRIX = FunctionSpec(
    "coriolis_matrix", "Christoffel Coriolis matrix C(q, qd).", ("q", "qd"),
    (Output("C", _SQUARE),), symbol="C", reference="sim.numeric:coriolis_matrix",
    pinocchio=Pinocchio("computeCoriolisMatrix",
                        "pinocchio::computeCoriolisMatrix(model, data, s.q[k], s.qd[k])",
                        "data.C"),
    model_output="C", bench=True)
GRAVITY = FunctionSpec(
    "gravity", "Gravity torques G(q).", ("q",), (Output("G", _VECTOR),), symbol="G",
    reference="sim.numeric:gravity",
    pinocchio=Pinocchio("computeGeneralizedGravity",
                        "pinocchio::computeGeneralizedGravity(model, data, s.q[k])", "data.g"),
    model_output="G", bench=True)
NONLINEAR_EFFECTS = FunctionSpec(
    "nonlinear_effects", "h = C(q, qd) qd + G(q) + tau_f(qd).", ("q", "qd"),
    (Output("h", _VECTOR),), symbol="h", reference="sim.numeric:nonlinear_effects",
    pinocchio=Pinocchio("nonLinearEffects",
                        "pinocchio::nonLinearEffects(model, data, s.q[k], s.qd[k])", "data.nle"),
    terms=frozenset((FRICTION,)), model_output="h", bench=True)
INVERSE_DYNAMICS = FunctionSpec(
    "inverse_dynamics", "tau = M(q) qdd + C(q, qd) qd + G(q) + tau_f(qd).", ("q", "qd", "qdd"),
    (Output("tau", _VECTOR),), symbol="τ", reference="sim.numeric:inverse_dynamics",
    pinocchio=Pinocchio("rnea", "pinocchio::rnea(model, data, s.q[k], s.qd[k], s.qdd[k])",
                        "data.tau"),
    terms=JOINT_TERMS, model_output="tau", bench=True)
FORWARD_DYNAMICS = FunctionSpec(
    "forward_dynamics", "qdd = M(q)^-1 (tau - h(q, qd)), unrolled LDL^T.", ("q", "qd", "tau"),
    (Output("qdd", _VECTOR),), symbol="q̈", reference="sim.numeric:forward_dynamics",
    pinocchio=Pinocchio("aba", "pinocchio::aba(model, data, s.q[k], s.qd[k], s.tau[k])",
                        "data.ddq"),
    terms=JOINT_TERMS, bench=True)
FRICTION_TORQUE = FunctionSpec(
    "friction_torque", "Joint friction tau_f(qd) (robots with friction only).", ("qd",),
    (Output("tau_f", _VECTOR),), symbol="τ_f", reference="sim.numeric:friction_torque",
    terms=frozenset((FRICTION,)))

#: The rigid-arm set, in output order (``friction_torque`` follows with friction).
FUNCTION_NAMES = tuple(s.name for s in (MASS_MATRIX, CORIOLIS_MATRIX, GRAVITY,
                                        NONLINEAR_EFFECTS, INVERSE_DYNAMICS, FORWARD_DYNAMICS))


def dynamics_programs(model: DynamicsModel) -> list[Program]:
    """The six dynamics functions of ``model`` (and ``friction_torque``), one CSE each."""
    n = model.robot.nv
    inputs = standard_inputs(model.q, model.qd, model.qdd, model.params)
    tau = inputs.arguments["tau"][1]

    extra = Definitions(prefix="fd")
    rhs = [t - h for t, h in zip(tau, model.h, strict=True)]
    qdd = solve(factorize(model.M, model.robot.velocity_parents, extra), rhs, extra)
    fd_definitions = list(model.definitions) + extra.definitions

    robot = model.robot
    arm = " (armature on the diagonal)" if robot.has_armature else ""
    tf = " + tau_f(qd)" if robot.has_friction else ""
    table = [
        (MASS_MATRIX, f"Joint-space mass matrix M(q){arm}.", model.M),
        (CORIOLIS_MATRIX, "Christoffel Coriolis matrix C(q, qd).", model.C),
        (GRAVITY, "Gravity torques G(q).", model.G),
        (NONLINEAR_EFFECTS, f"h = C(q, qd) qd + G(q){tf}.", model.h),
        (INVERSE_DYNAMICS, f"tau = M(q) qdd + C(q, qd) qd + G(q){tf}{arm}.", model.tau),
    ]
    programs = [
        build_program(spec.name, doc, inputs.of(spec), model.definitions, spec.output(n=n),
                      list(expr))
        for spec, doc, expr in table
    ]
    programs.append(build_program(
        FORWARD_DYNAMICS.name, f"qdd = M(q)^-1 (tau - C(q, qd) qd - G(q){tf.replace('+', '-')})"
        f"{arm}, unrolled LDL^T.", inputs.of(FORWARD_DYNAMICS), fd_definitions,
        FORWARD_DYNAMICS.output(n=n), qdd))
    if robot.has_friction:
        programs.append(build_program(
            FRICTION_TORQUE.name, friction_doc(robot), inputs.of(FRICTION_TORQUE), [],
            FRICTION_TORQUE.output(n=n), list(model.output("F"))))
    return programs


DYNAMICS = Family("dynamics", (MASS_MATRIX, CORIOLIS_MATRIX, GRAVITY, NONLINEAR_EFFECTS,
                               INVERSE_DYNAMICS, FORWARD_DYNAMICS, FRICTION_TORQUE),
                  dynamics_programs, floating=True)


def friction_doc(robot) -> str:
    """The doc line of ``friction_torque``: the law and which joints use tanh."""
    smooth = [j.name for j in robot.joints if j.friction is not None
              and j.friction.smooth is not None]
    law = ("Joint friction tau_f = Fv qd + Fc sgn(qd) + offset, sgn(0) = 0"
           + (f"; tanh(qd/eps) instead of sgn at {', '.join(smooth)}" if smooth else "") + ".")
    return law


_CONTROL_INPUTS = ("q", "qd", "q_ref", "qd_ref", "qdd_ref", "gains")
NTSM_TORQUE = FunctionSpec(
    PROGRAMS["ntsm"], "NTSM sliding-mode torque (eq. 31 surface) on the model's M and h.",
    _CONTROL_INPUTS, (Output("tau", _VECTOR),), symbol="NTSM", terms=JOINT_TERMS)
FNTSM_TORQUE = FunctionSpec(
    PROGRAMS["fntsm"], "FNTSM sliding-mode torque (eqs. 34-35) on the model's M and h.",
    _CONTROL_INPUTS, (Output("tau", _VECTOR),), symbol="FNTSM",
    reference="sim.bench.cases:fntsm_reference", terms=JOINT_TERMS, bench=True)
COMPUTED_TORQUE = FunctionSpec(
    BASELINES["computed_torque"], "Computed torque tau = M (qdd_ref + Kd e2 + Kp e1) + C qd + G "
    "on the model's M and h.", _CONTROL_INPUTS, (Output("tau", _VECTOR),), symbol="CT",
    terms=JOINT_TERMS)
PD_GRAVITY = FunctionSpec(
    BASELINES["pd_gravity"], "PD + gravity compensation tau = Kp e1 + Kd e2 + G(q).",
    _CONTROL_INPUTS, (Output("tau", _VECTOR),), symbol="PD+G")
#: Law (codegen.gains.PROGRAMS) -> its spec.
_LAWS = {"ntsm": NTSM_TORQUE, "fntsm": FNTSM_TORQUE}


def control_programs(model: DynamicsModel) -> list[Program]:
    """``ntsm_torque`` and ``fntsm_torque`` of ``model``, one CSE each.

    ``M a + C q̇ + G`` is the model's inverse dynamics τ(q, q̇, q̈ = a): the law's
    definitions come first, then ``q̈ := a``, then the model's definitions, so the
    Kane terms are computed once (about 8 % fewer operations than forming M and
    h = C q̇ + G apart and multiplying M a for the PUMA 560).
    """
    n = model.robot.dof
    refs = {name: vector(name, n) for name in ("q_ref", "qd_ref", "qdd_ref")}
    gains = GainSymbols.make(n)
    inputs = (standard_inputs(model.q, model.qd, model.qdd, model.params)
              .plus("q_ref", "reference positions", refs["q_ref"])
              .plus("qd_ref", "reference velocities", refs["qd_ref"])
              .plus("qdd_ref", "reference accelerations", refs["qdd_ref"])
              .plus("gains", f"gains {GAINS_LAYOUT}; phi <= 0: sgn(s), phi > 0: sat(s/phi); "
                    "mass_scaled 0 or 1; error_scale 1 (rad) or 180/pi (deg)", gains.flat))
    docs = {
        "ntsm": "NTSM torque (eq. 31 surface): tau = M (qdd_ref + u + m K sw(s)) + C qd + G "
                "+ (1 - m) K sw(s), s = E1 + c sig(E2)^(p/q), "
                "u = (q/p) c^-1 sig(E2)^(2-p/q) / kappa, E = kappa e.",
        "fntsm": "FNTSM torque (eqs. 34-35): tau = M (qdd_ref + u + m K sw(s)) + C qd + G "
                 "+ (1 - m) K sw(s), s = E1 + beta sig(E1)^r + c sig(E2)^(p/q), "
                 "u = (q/p) c^-1 (1 + r beta |E1|^(r-1)) sig(E2)^(2-p/q) / kappa, E = kappa e.",
    }
    programs = []
    for law in PROGRAMS:
        spec = _LAWS[law]
        result = control_law(law, model.q, model.qd, refs["q_ref"], refs["qd_ref"],
                             refs["qdd_ref"], gains)
        definitions = [*result.definitions, *zip(model.qdd, result.acceleration, strict=True),
                       *model.definitions]
        tau = [t + d for t, d in zip(model.tau, result.direct, strict=True)]
        doc = docs[law]
        if model.robot.has_friction or model.robot.has_armature:
            doc += " The model terms M and h include the joints' armature and friction."
        programs.append(build_program(spec.name, doc, inputs.of(spec), definitions,
                                      spec.output(n=n), tau))
    return programs


def baseline_programs(model: DynamicsModel) -> list[Program]:
    """``computed_torque`` (the model's inverse dynamics at q̈ = q̈_ref + K_d e2 + K_p e1,
    its definitions after the law's, as the sliding-mode laws) and ``pd_gravity``
    (K_p e1 + K_d e2 + G), one CSE each."""
    n = model.robot.dof
    refs = {name: vector(name, n) for name in ("q_ref", "qd_ref", "qdd_ref")}
    gains = PDSymbols.make(n)
    inputs = (standard_inputs(model.q, model.qd, model.qdd, model.params)
              .plus("q_ref", "reference positions", refs["q_ref"])
              .plus("qd_ref", "reference velocities", refs["qd_ref"])
              .plus("qdd_ref", "reference accelerations", refs["qdd_ref"])
              .plus("gains", f"gains {PD_GAINS_LAYOUT}, every value > 0", gains.flat))
    terms = model.robot.has_friction or model.robot.has_armature
    programs = []
    for spec in (COMPUTED_TORQUE, PD_GRAVITY):
        law = baseline_law(spec.name, model.q, model.qd, refs["q_ref"], refs["qd_ref"],
                           refs["qdd_ref"], gains)
        if law.acceleration is not None:
            definitions = [*law.definitions, *zip(model.qdd, law.acceleration, strict=True),
                           *model.definitions]
            tau = list(model.tau)
            doc = ("Computed torque: tau = M (qdd_ref + Kd e2 + Kp e1) + C qd + G, "
                   "e1 = q_ref - q, e2 = qd_ref - qd."
                   + (" M and h include the joints' armature and friction." if terms else ""))
        else:
            definitions = [*law.definitions, *model.definitions]
            tau = [f + g for f, g in zip(law.feedback, model.G, strict=True)]
            doc = ("PD + gravity compensation: tau = Kp e1 + Kd e2 + G(q), e1 = q_ref - q, "
                   "e2 = qd_ref - qd (qdd_ref unused" + ("; no friction compensation)."
                                                         if model.robot.has_friction else ")."))
        programs.append(build_program(spec.name, doc, inputs.of(spec), definitions,
                                      spec.output(n=n), tau))
    return programs


def control_and_baseline_programs(model: DynamicsModel) -> list[Program]:
    """The paper's laws (:func:`control_programs`), then the baselines."""
    return control_programs(model) + baseline_programs(model)


CONTROL = Family("control", (NTSM_TORQUE, FNTSM_TORQUE, COMPUTED_TORQUE, PD_GRAVITY),
                 control_and_baseline_programs)
