"""The symbolic Kane model: the paper's closed form (eq. 43), structure, numeric agreement."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp
from conftest import default_params, evaluate, evaluator_of, model_of
from tolerances import assert_close

from codegen.kane import derive
from sim import numeric


def test_planar2_equals_paper_eq43_exactly():
    """M, C, G of planar2 minus eq. (43) simplifies to zero, symbol for symbol."""
    model = model_of("planar2")
    m1, m2, l1, r1, r2, i1, i2, g = sp.symbols("m1 m2 l1 r1 r2 I1 I2 g", real=True)
    (q1, q2), (qd1, qd2) = model.q, model.qd
    c2, s2, s12 = sp.cos(q2), sp.sin(q2), sp.sin(q1 + q2)
    m12 = m2 * (r2**2 + l1 * r2 * c2) + i2
    mass = sp.Matrix([[m1 * r1**2 + m2 * (l1**2 + r2**2 + 2 * l1 * r2 * c2) + i1 + i2, m12],
                      [m12, m2 * r2**2 + i2]])
    h = m2 * l1 * r2 * s2
    coriolis = sp.Matrix([[-h * qd2, -h * (qd1 + qd2)], [h * qd1, 0]])
    gravity = sp.Matrix([(m1 * r1 + m2 * l1) * g * sp.sin(q1) + m2 * g * r2 * s12,
                         m2 * g * r2 * s12])
    for derived, paper in ((model.M, mass), (model.C, coriolis), (model.G, gravity)):
        assert sp.simplify(sp.Matrix(model.expanded(derived)) - paper) == sp.zeros(*paper.shape)
    assert sp.simplify(sp.Matrix(model.expanded(model.h)) - (coriolis * sp.Matrix(model.qd)
                                                             + gravity)) == sp.zeros(2, 1)


def test_model_is_read_only_and_documents_its_inputs():
    model = model_of("planar2")
    with pytest.raises(dataclasses.FrozenInstanceError):
        model.M = None
    assert [str(s) for s in model.q] == ["q1", "q2"]
    assert [str(s) for s in model.inputs["qdd"]] == ["qdd1", "qdd2"]
    assert [str(s) for s in model.params] == ["m1", "m2", "l1", "l2", "r1", "r2", "I1", "I2", "g"]
    assert set(model.timings) >= {"kinematics", "partial velocities", "mass matrix",
                                  "christoffel", "gravity", "inverse dynamics"}
    # sin and cos of every joint are computed once, as the first definitions.
    assert [str(s) for s, _ in model.definitions[:4]] == ["s_q1", "c_q1", "s_q2", "c_q2"]
    defined = [s for s, _ in model.definitions]
    assert len(defined) == len(set(defined))


def test_definitions_are_in_dependency_order():
    model = model_of("puma560")
    known = set(model.q) | set(model.qd) | set(model.qdd) | set(model.params)
    for symbol, expr in model.definitions:
        assert expr.free_symbols <= known, f"{symbol} uses an undefined symbol"
        known.add(symbol)
    for name in ("M", "C", "G", "h", "tau"):
        assert model.output(name).free_symbols <= known


def test_constants_are_substituted_and_runtime_parameters_kept():
    robot = model_of("planar2").robot.with_runtime(["m2"])
    model = derive(robot)
    assert [str(p) for p in model.params] == ["m2"]
    full = model.expanded(model.M)
    assert {str(s) for s in full.free_symbols} - {"q1", "q2"} == {"m2"}


def check_against_numeric(model, f, robot, rng, params=None, states=3):
    numeric_robot = robot.numeric(params)
    p = np.array([robot.values(params)[p.name] for p in robot.runtime_parameters])
    for _ in range(states):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        got = evaluate(model, f, q, qd, qdd, p)
        assert_close(got["M"], numeric.mass_matrix(numeric_robot, q), 1e-10, "M")
        assert_close(got["C"], numeric.coriolis_matrix(numeric_robot, q, qd), 1e-10, "C")
        assert_close(got["G"], numeric.gravity(numeric_robot, q), 1e-10, "G")
        assert_close(got["h"], numeric.nonlinear_effects(numeric_robot, q, qd), 1e-10, "h")
        assert_close(got["tau"], numeric.inverse_dynamics(numeric_robot, q, qd, qdd), 1e-10, "τ")


def test_shipped_symbolic_model_matches_numeric_path(shipped, rng):
    model = model_of(shipped)
    check_against_numeric(model, evaluator_of(shipped), model_of(shipped).robot, rng)


def test_runtime_parameters_change_the_model_like_the_numeric_path(rng):
    model = model_of("planar2")
    robot = model.robot
    scaled = {p.name: p.value * rng.uniform(0.5, 1.5) for p in robot.runtime_parameters}
    check_against_numeric(model, evaluator_of("planar2"), robot, rng, params=scaled)
    assert default_params(model).shape == (9,)
