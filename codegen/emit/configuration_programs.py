"""The configuration-manifold functions of a robot (:mod:`codegen.configuration`):

===================  ========  ==================  =========================================
function             inputs    outputs             value
===================  ========  ==================  =========================================
integrate            q, v      q_next (nq,)        q ⊕ v: base M₀ exp6(v_b), joints q + v
difference           q0, q1    v (nv,)             q₁ ⊖ q₀: base log6(M₀⁻¹ M₁), joints q₁ − q₀
normalize            q         q_normalized (nq,)  base quaternion / its norm
neutral              (none)    q_neutral (nq,)     base [0, 0, 0, 0, 0, 0, 1], joints 0
integrate_jacobians  q, v      dq (nv, nv),        d(q ⊕ v)/dq (tangent: Ad(exp6(v_b))⁻¹),
                               dv (nv, nv)         d(q ⊕ v)/dv (Jexp6(v_b)); joints: 1
===================  ========  ==================  =========================================

Pinocchio's free-flyer layout on a floating base: q = [p; x, y, z, w; joints] (nq = n + 7),
v = [v_b; ω_b (base frame); joints] (nv = n + 6). The Jacobians' rows and columns are in
v's order ([linear; angular] for the base, as Pinocchio's ``dIntegrate``), not the
[ω; v] of the twists elsewhere: they are maps of the tangent space v lives in. On a fixed
base nq = nv = n and the maps are the vector space's (q + v, q1 − q0, q, 0, identities).

None takes ``p``: nothing here depends on a runtime parameter. The family needs the robot
only; every expression is branch-free, exact at ω = 0. It is generated for floating robots
(a fixed base's configuration space is the vector space, where q + v needs no function).
"""

from __future__ import annotations

import sympy as sp

from codegen.configuration import configuration_maps
from codegen.emit.function_spec import Family, FunctionSpec, Inputs, Output, Pinocchio
from codegen.emit.program import Program, build_outputs, build_program
from codegen.manifest import Argument
from codegen.model import DynamicsModel
from codegen.robot import Robot

#: The inputs' docs (generated headers, docstrings, manifest).
DOCS = {
    "q": "configuration (floating base: [p; quaternion x, y, z, w; joints], nq)",
    "v": "velocity / tangent vector (floating base: [v; w] in the base frame, joints; nv)",
    "q0": "configuration the difference starts from (nq)",
    "q1": "configuration the difference ends at (nq)",
}

INTEGRATE = FunctionSpec(
    "integrate", "q ⊕ v: the configuration reached from q along v in unit time "
    "(base: M0 exp6(v), joints: q + v).", ("q", "v"),
    (Output("q_next", ("nq",), "q ⊕ v (unit base quaternion)"),),
    pinocchio=Pinocchio("integrate", "pinocchio::integrate(model, s.q[k], s.v[k], g_q)",
                        "g_q", note="pin.integrate (its quaternion's sign: q0·q1 >= 0)"))
DIFFERENCE = FunctionSpec(
    "difference", "q1 ⊖ q0: the tangent vector v with q0 ⊕ v = q1 (base: log6(M0^-1 M1), "
    "joints: q1 - q0).", ("q0", "q1"), (Output("v", ("nv",), "q1 ⊖ q0"),),
    pinocchio=Pinocchio("difference", "pinocchio::difference(model, s.q0[k], s.q1[k], g_v)",
                        "g_v"))
NORMALIZE = FunctionSpec(
    "normalize", "q with its base quaternion divided by its norm.", ("q",),
    (Output("q_normalized", ("nq",), "q, unit base quaternion"),),
    pinocchio=Pinocchio("normalize", "g_q = s.q[k], pinocchio::normalize(model, g_q)", "g_q"))
NEUTRAL = FunctionSpec(
    "neutral", "The neutral configuration: base at the origin, not turned; joints 0.", (),
    (Output("q_neutral", ("nq",), "neutral configuration"),),
    pinocchio=Pinocchio("neutral", "g_q = pinocchio::neutral(model)", "g_q"))
INTEGRATE_JACOBIANS = FunctionSpec(
    "integrate_jacobians", "d(q ⊕ v)/dq and d(q ⊕ v)/dv on the tangent space (base: "
    "Ad(exp6(v))^-1 and the right Jacobian Jexp6(v), rows and columns [v; w]; joints: "
    "identity).", ("q", "v"),
    (Output("dq", ("nv", "nv"), "d(q ⊕ v)/dq (tangent of q)"),
     Output("dv", ("nv", "nv"), "d(q ⊕ v)/dv")), symbol="d_integrate",
    pinocchio=Pinocchio("dIntegrate",
                        "pinocchio::dIntegrate(model, s.q[k], s.v[k], g_dq, pinocchio::ARG0), "
                        "pinocchio::dIntegrate(model, s.q[k], s.v[k], g_dv, pinocchio::ARG1)",
                        "g_dv", note="pin.dIntegrate ARG0 + ARG1"))
SPECS = (INTEGRATE, DIFFERENCE, NORMALIZE, NEUTRAL, INTEGRATE_JACOBIANS)


def configuration_programs(source: Robot | DynamicsModel) -> list[Program]:
    """``integrate``, ``difference``, ``normalize``, ``neutral`` and ``integrate_jacobians``
    of a robot (or of a model's robot; :mod:`codegen.configuration`), one CSE each."""
    robot = source.robot if isinstance(source, DynamicsModel) else source
    maps = configuration_maps(robot)
    nq, nv = robot.nq, robot.nv
    symbols = {"q": maps.q, "v": maps.v, "q0": maps.qa, "q1": maps.qb}
    inputs = Inputs({k: (Argument(k, (len(s),), DOCS[k]), tuple(s)) for k, s in symbols.items()})
    base = ("floating base (free flyer, Pinocchio's layout)" if robot.floating
            else "fixed base: the vector space's map")

    def program(spec: FunctionSpec, exprs) -> Program:
        return build_program(spec.name, f"{spec.summary} {base.capitalize()}.",
                             inputs.of(spec, with_p=False), [],
                             spec.output(nq=nq, nv=nv), [sp.sympify(e) for e in exprs])

    jacobians = build_outputs(
        INTEGRATE_JACOBIANS.name, f"{INTEGRATE_JACOBIANS.summary} {base.capitalize()}.",
        inputs.of(INTEGRATE_JACOBIANS, with_p=False), [],
        [(INTEGRATE_JACOBIANS.output(0, nq=nq, nv=nv), list(maps.dintegrate_dq)),
         (INTEGRATE_JACOBIANS.output(1, nq=nq, nv=nv), list(maps.dintegrate_dv))])
    return [program(INTEGRATE, maps.integrate), program(DIFFERENCE, maps.difference),
            program(NORMALIZE, maps.normalize), program(NEUTRAL, maps.neutral), jacobians]


CONFIGURATION = Family("configuration", SPECS, configuration_programs, floating=True,
                       fixed=False)
