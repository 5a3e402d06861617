"""The configuration-manifold maps (codegen.configuration, codegen.joints.free_flyer) and
their programs (codegen.emit.configuration_programs) against Pinocchio and against a
60-digit reference (mpmath's expm and logm of the 4×4 twist)."""

from __future__ import annotations

import dataclasses

import mpmath as mp
import numpy as np
import pytest
import sympy as sp

from codegen import dynamics
from codegen.configuration import configuration_maps
from codegen.emit.configuration_programs import CONFIGURATION
from codegen.joints import free_flyer
from tests.random_robots import random_robot

pin = pytest.importorskip("pinocchio")

N = 3   # joints after the base
TOL = 1e-12
#: |ω| of the small-angle cases (and near π).
ANGLES = (0.0, 1e-9, 1e-6, 1e-3, np.pi - 1e-6)


def _robot(floating: bool):
    robot = random_robot(5, N)
    return dataclasses.replace(robot, base=robot.joints[0].link) if floating else robot


def _pin_model(floating: bool):
    model = pin.Model()
    parent = 0
    if floating:
        parent = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "base")
    for k, joint in enumerate((pin.JointModelRX(), pin.JointModelPY(), pin.JointModelRZ())):
        parent = model.addJoint(parent, joint, pin.SE3.Random(), f"j{k}")
    return model


class Maps:
    """The lambdified maps of one robot."""

    def __init__(self, floating: bool):
        m = configuration_maps(_robot(floating))
        self.nq, self.nv = m.robot.nq, m.robot.nv
        self.integrate = sp.lambdify([m.q, m.v], m.integrate, "numpy")
        self.difference = sp.lambdify([m.qa, m.qb], m.difference, "numpy")
        self.normalize = sp.lambdify([m.q], m.normalize, "numpy")
        self.dq = sp.lambdify([m.q, m.v], m.dintegrate_dq, "numpy")
        self.dv = sp.lambdify([m.q, m.v], m.dintegrate_dv, "numpy")
        self.neutral = np.array(m.neutral, dtype=float)

    def __getattr__(self, name):   # call_<map>: its output as a float array
        if name.startswith("call_"):
            fn = getattr(self, name[5:])
            return lambda *a: np.array(fn(*a), dtype=float)
        raise AttributeError(name)


@pytest.fixture(scope="module")
def floating():
    return Maps(True), _pin_model(True)


@pytest.fixture(scope="module")
def fixed():
    return Maps(False), _pin_model(False)


def _state(rng, model, angle=None):
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    v = rng.normal(size=model.nv)
    if angle is not None:
        v[3:6] *= angle / np.linalg.norm(v[3:6])
    return q, v


def _same_quaternion(a, b, tol=TOL):
    """a == b, their base quaternions up to sign."""
    sign = 1.0 if a[3:7] @ b[3:7] >= 0 else -1.0
    a = a.copy()
    a[3:7] *= sign
    np.testing.assert_allclose(a, b, rtol=0, atol=tol)


def test_matches_pinocchio(floating):
    """Random states, |ω| in [0.3, 3] (below, Pinocchio 4.1's Jexp6 loses digits: 3e-11 at
    |ω| = 0.01, 9e-9 at 1e-3; the small angles are compared with the 60-digit reference)."""
    maps, model = floating
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(maps.neutral, pin.neutral(model))
    for _ in range(20):
        q, v = _state(rng, model, angle=rng.uniform(0.3, 3.0))
        np.testing.assert_allclose(maps.call_integrate(q, v), pin.integrate(model, q, v),
                                   rtol=0, atol=TOL)
        q1 = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        np.testing.assert_allclose(maps.call_difference(q, q1), pin.difference(model, q, q1),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(maps.call_dq(q, v), pin.dIntegrate(model, q, v, pin.ARG0),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(maps.call_dv(q, v), pin.dIntegrate(model, q, v, pin.ARG1),
                                   rtol=0, atol=TOL)
        scaled = q.copy()
        scaled[3:7] *= rng.uniform(0.2, 5.0)
        np.testing.assert_allclose(maps.call_normalize(scaled),
                                   pin.normalize(model, scaled), rtol=0, atol=TOL)


def test_large_rotation_is_pinocchio_up_to_sign(floating):
    """Past θ = π our quaternion is quat0 ⊗ exp(ω) (continuous in v), Pinocchio's the one
    with quat0·quat1 ≥ 0: the same rotation."""
    maps, model = floating
    rng = np.random.default_rng(1)
    for angle in (3.5, 5.0, 9.0):
        q, v = _state(rng, model, angle)
        _same_quaternion(maps.call_integrate(q, v), pin.integrate(model, q, v))
        np.testing.assert_allclose(maps.call_dv(q, v), pin.dIntegrate(model, q, v, pin.ARG1),
                                   rtol=0, atol=1e-11)


# -- the 60-digit reference
mp.mp.dps = 60


def _twist_exp(v):
    x = mp.zeros(4, 4)
    x[0, 1], x[0, 2], x[1, 2] = -v[5], v[4], -v[3]
    x[1, 0], x[2, 0], x[2, 1] = v[5], -v[4], v[3]
    for i in range(3):
        x[i, 3] = v[i]
    return mp.expm(x)


def _log(m):
    x = mp.logm(m)
    return [x[0, 3], x[1, 3], x[2, 3], x[2, 1], x[0, 2], x[1, 0]]


def _pose(q):
    x, y, z, w = (mp.mpf(e) for e in q[3:7])
    n = mp.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    m = mp.matrix([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), q[0]],
                   [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), q[1]],
                   [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), q[2]],
                   [0, 0, 0, 1]])
    return m


def _reference_jexp6(v):
    """Jexp6 by central differences of log6(exp6(v)⁻¹ exp6(v ± h e_k)), h = 1e-25."""
    v = [mp.mpf(e) for e in v]
    inverse = mp.inverse(_twist_exp(v))
    h = mp.mpf("1e-25")
    out = np.zeros((6, 6))
    for k in range(6):
        plus, minus = list(v), list(v)
        plus[k] += h
        minus[k] -= h
        a, b = _log(inverse * _twist_exp(plus)), _log(inverse * _twist_exp(minus))
        out[:, k] = [float((a[i] - b[i]) / (2 * h)) for i in range(6)]
    return out


@pytest.mark.parametrize("angle", ANGLES)
def test_small_angles_and_near_pi(floating, angle):
    """At ω = 0 exactly, 1e-9, 1e-6, 1e-3 and π − 1e-6: integrate's position, difference
    and dIntegrate ARG1 against the 60-digit reference, ARG0 and the rest against
    Pinocchio; all to 1e-12 (Pinocchio 4.1's Jexp6 is off by ~1e-8 at |ω| = 1e-3, its
    Taylor branch: our ARG1 is compared with the reference there)."""
    maps, model = floating
    rng = np.random.default_rng(int(angle * 1e9) % 2**32)
    q, v = _state(rng, model, angle if angle else 1.0)
    if not angle:
        v[3:6] = 0.0
    out = maps.call_integrate(q, v)
    assert np.all(np.isfinite(out))
    m1 = _pose(q) * _twist_exp([mp.mpf(e) for e in v[:6]])
    np.testing.assert_allclose(out[:3], [float(m1[i, 3]) for i in range(3)], rtol=0, atol=TOL)
    _same_quaternion(out, pin.integrate(model, q, v))
    jacobian = maps.call_dv(q, v)
    assert np.all(np.isfinite(jacobian))
    np.testing.assert_allclose(jacobian[:6, :6], _reference_jexp6(v[:6]), rtol=0, atol=TOL)
    np.testing.assert_allclose(maps.call_dq(q, v), pin.dIntegrate(model, q, v, pin.ARG0),
                               rtol=0, atol=TOL)
    # difference of two configurations ``angle`` apart, against log6 of the reference
    q1 = maps.call_integrate(q, v)
    d = maps.call_difference(q, q1)
    assert np.all(np.isfinite(d))
    # exp6(d) = M0⁻¹ M1 in 60 digits (mpmath's logm is unreliable near θ = π)
    relative = mp.inverse(_pose(q)) * _pose(q1) - _twist_exp([mp.mpf(e) for e in d[:6]])
    assert max(abs(float(e)) for e in relative) < TOL
    np.testing.assert_allclose(d, v, rtol=0, atol=1e-11)


def test_coefficients_finite_at_zero_and_accurate():
    """Every coefficient of free_flyer.coefficients, at θ_s(0) and at small, threshold
    and large angles, against its 60-digit closed form."""
    t = sp.Symbol("t", positive=True)
    numeric = {k: sp.lambdify([t], e, "numpy") for k, e in free_flyer.coefficients(t).items()}
    x = lambda s: s / 2   # noqa: E731
    exact = {
        "sinc": lambda s: mp.sin(s) / s, "a": lambda s: (1 - mp.cos(s)) / s**2,
        "b": lambda s: (s - mp.sin(s)) / s**3,
        "da": lambda s: (s * mp.sin(s) - 2 * (1 - mp.cos(s))) / s**4,
        "db": lambda s: (s * (1 - mp.cos(s)) - 3 * (s - mp.sin(s))) / s**5,
        "d": lambda s: (1 - x(s) * mp.cot(x(s))) / s**2}
    limit = {"sinc": 1, "a": 0.5, "b": 1 / 6, "da": -1 / 12, "db": -1 / 60, "d": 1 / 12}
    zero = float(sp.sqrt(free_flyer.TINY))
    for name, fn in numeric.items():
        assert fn(zero) == pytest.approx(limit[name], rel=1e-15), name
        for angle in (1e-9, 1e-6, 1e-3, 0.5, 1.0, 1.5, 2.0, 2.5, np.pi - 1e-6, 5.0):
            if name == "d" and angle > np.pi:
                continue
            value = exact[name](mp.mpf(angle))
            assert fn(angle) == pytest.approx(float(value), rel=1e-13), (name, angle)


def test_round_trips_and_non_unit_quaternions(floating):
    maps, model = floating
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, v = _state(rng, model, angle=rng.uniform(0.0, 3.0))
        np.testing.assert_allclose(maps.call_difference(q, maps.call_integrate(q, v)), v,
                                   rtol=0, atol=1e-11)
        q1 = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        _same_quaternion(maps.call_integrate(q, maps.call_difference(q, q1)), q1)
        # a non-unit quaternion is the orientation it names: integrate as the normalised
        # one (and returns a unit quaternion), difference unchanged
        scaled, scaled1 = q.copy(), q1.copy()
        scaled[3:7] *= rng.uniform(0.2, 5.0)
        scaled1[3:7] *= rng.uniform(0.2, 5.0)
        np.testing.assert_allclose(maps.call_integrate(scaled, v), maps.call_integrate(q, v),
                                   rtol=0, atol=TOL)
        np.testing.assert_allclose(maps.call_difference(scaled, scaled1),
                                   maps.call_difference(q, q1), rtol=0, atol=1e-11)


def test_difference_at_half_turn(floating):
    """w = 0 exactly (θ = π): the hemisphere sign is +1, φ = π u/|u|."""
    maps, _ = floating
    q0, q1 = maps.neutral.copy(), maps.neutral.copy()
    q1[3:7] = [0.0, 1.0, 0.0, 0.0]
    d = maps.call_difference(q0, q1)
    np.testing.assert_allclose(d[3:6], [0.0, np.pi, 0.0], rtol=0, atol=TOL)
    _same_quaternion(maps.call_integrate(q0, d), q1)


def test_fixed_base(fixed):
    maps, model = fixed
    rng = np.random.default_rng(3)
    assert (maps.nq, maps.nv) == (N, N)
    q, v, q1 = rng.normal(size=N), rng.normal(size=N), rng.normal(size=N)
    np.testing.assert_allclose(maps.call_integrate(q, v), pin.integrate(model, q, v), atol=TOL)
    np.testing.assert_allclose(maps.call_difference(q, q1), pin.difference(model, q, q1),
                               atol=TOL)
    np.testing.assert_array_equal(maps.call_normalize(q), q)
    np.testing.assert_array_equal(maps.neutral, pin.neutral(model))
    np.testing.assert_array_equal(maps.call_dq(q, v), np.eye(N))
    np.testing.assert_array_equal(maps.call_dv(q, v), np.eye(N))


def _evaluate(program, *inputs):
    """A program's outputs at numeric inputs (its straight line, substituted in order)."""
    values = {s: sp.Float(float(x), 17)
              for (_, symbols), vec in zip(program.inputs, inputs, strict=True)
              for s, x in zip(symbols, vec, strict=True)}
    for symbol, expr in program.assignments:
        values[symbol] = sp.Float(float(expr.xreplace(values).evalf(17)), 17)
    return [np.array([float(sp.sympify(e).xreplace(values).evalf(17)) for e in exprs])
            .reshape(arg.shape) for arg, exprs in program.outputs]


@pytest.mark.parametrize("is_floating", [True, False])
def test_family_programs(is_floating):
    robot = _robot(is_floating)
    programs = {p.name: p for p in CONFIGURATION.programs(dynamics.derive(robot))}
    assert list(programs) == [s.name for s in CONFIGURATION.specs]
    nq, nv = robot.nq, robot.nv
    shapes = {name: [a.shape for a, _ in p.outputs] for name, p in programs.items()}
    assert shapes == {"integrate": [(nq,)], "difference": [(nv,)], "normalize": [(nq,)],
                      "neutral": [(nq,)], "integrate_jacobians": [(nv, nv), (nv, nv)]}
    model = _pin_model(is_floating)
    rng = np.random.default_rng(4)
    q, v = _state(rng, model, 0.7 if is_floating else None)
    q1 = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    np.testing.assert_allclose(_evaluate(programs["integrate"], q, v)[0],
                               pin.integrate(model, q, v), atol=TOL)
    np.testing.assert_allclose(_evaluate(programs["difference"], q, q1)[0],
                               pin.difference(model, q, q1), atol=TOL)
    np.testing.assert_array_equal(_evaluate(programs["neutral"])[0], pin.neutral(model))
    dq, dv = _evaluate(programs["integrate_jacobians"], q, v)
    np.testing.assert_allclose(dq, pin.dIntegrate(model, q, v, pin.ARG0), atol=TOL)
    np.testing.assert_allclose(dv, pin.dIntegrate(model, q, v, pin.ARG1), atol=TOL)


def test_casadi_differentiates_integrate_at_zero_rotation():
    """CasADi's AD of the checked-in solo12 ``integrate`` at v = 0 (and a rotation of
    1e-120) is finite and equals central differences of the numpy ``integrate`` (∂/∂v in
    q's coordinates). With θ_s² = φ·φ + 1e-200 the ratios' derivatives overflowed
    (inf · 0 = NaN in the position rows' angular columns below |φ| ~ 1e-90)."""
    from pathlib import Path

    import casadi as ca

    folder = Path(__file__).resolve().parents[1] / "generated" / "solo12"
    integrate = ca.Function.load(str(folder / "solo12_integrate.casadi"))
    q_sym, v_sym = ca.SX.sym("q", 19), ca.SX.sym("v", 18)
    jac = ca.Function("integrate_dv", [q_sym, v_sym], [ca.jacobian(integrate(q_sym, v_sym), v_sym)])
    rng = np.random.default_rng(5)
    q = rng.uniform(-1, 1, 19)
    q[3:7] /= np.linalg.norm(q[3:7])
    from generated.solo12 import solo12_numpy

    for tiny in (0.0, 1e-120):
        v = np.zeros(18)
        v[3] = tiny
        ad = np.array(jac(q, v))
        assert np.all(np.isfinite(ad)), f"rotation {tiny}"
        # q ⊕ v moves the position by R ρ and the quaternion by ½ quat ⊗ [φ; 0] at v = 0
        numeric = np.array([(np.asarray(solo12_numpy.integrate(q, v + 1e-7 * e))
                             - np.asarray(solo12_numpy.integrate(q, v - 1e-7 * e))) / 2e-7
                            for e in np.eye(18)]).T
        np.testing.assert_allclose(ad, numeric, rtol=0, atol=1e-7)
