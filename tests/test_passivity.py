"""``passivity_torque`` (issue 13, item 5): τ = M q̈_r + C(q, q̇) q̇_r + G + τ_f(q̇) by one
recursive pass equals the sum of the separate generated functions (every shipped robot,
every backend), reduces to ``inverse_dynamics`` at q̇_r = q̇, q̈_r = q̈, and its C (the
columns τ(q, q̇, e_j, 0) − τ(q, q̇, 0, 0)) is the Christoffel matrix of finite differences
of M, so Ṁ − 2C is skew; random chains with friction and armature against the numeric
path."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import sympy as sp
from conftest import SHIPPED
from hypothesis import HealthCheck, given, settings
from random_robots import chains, random_robot
from test_friction import with_terms
from tolerances import assert_close

from codegen.loaders import load_robot
from codegen.passivity import passivity_terms
from codegen.symbols import joint_symbols, vector
from sim import numeric

BACKENDS = ("c", "numpy", "casadi-c")


def functions(name: str, backend: str):
    """``call(function, *args)`` of one backend of ``generated.<name>`` (default p)."""
    pkg = importlib.import_module(f"generated.{name}")
    module = {"c": pkg, "numpy": pkg.PACKAGE.numpy, "casadi-c": None}[backend]
    if module is None:
        module = pkg.PACKAGE.casadi_c
    return (lambda fn, *args, **kw: np.asarray(getattr(module, fn)(*args, **kw), dtype=float),
            pkg)


def assembled(call, names, q, qd, qd_r, qdd_r) -> np.ndarray:
    """M q̈_r + C q̇_r + G + τ_f from the separate generated functions."""
    out = (call("mass_matrix", q) @ qdd_r + call("coriolis_matrix", q, qd) @ qd_r
           + call("gravity", q))
    return out + call("friction_torque", qd) if "friction_torque" in names else out


def draws(n: int, count: int, seed: int = 5):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-2.0, 2.0, (4, n)) for _ in range(count)]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", SHIPPED)
def test_equals_the_separate_functions(name, backend):
    call, pkg = functions(name, backend)
    names = pkg.PACKAGE.manifest.function_names
    for q, qd, qd_r, qdd_r in draws(pkg.DOF, 3):
        assert_close(call("passivity_torque", q, qd, qd_r, qdd_r),
                     assembled(call, names, q, qd, qd_r, qdd_r), 1e-12, f"{name} {backend}")


@pytest.mark.parametrize("name", SHIPPED)
def test_reduces_to_inverse_dynamics(name):
    call, pkg = functions(name, "c")
    for q, qd, qdd, _ in draws(pkg.DOF, 3, seed=6):
        assert_close(call("passivity_torque", q, qd, qd, qdd),
                     call("inverse_dynamics", q, qd, qdd), 1e-12, name)


def christoffel_by_differences(call, q, qd, eps: float = 1e-6) -> np.ndarray:
    """C_ab = Σ_k ½(∂_k M_ab + ∂_b M_ak − ∂_a M_bk) q̇_k, ∂M by central differences."""
    n = len(q)
    dm = np.array([(call("mass_matrix", q + eps * e) - call("mass_matrix", q - eps * e))
                   / (2 * eps) for e in np.eye(n)])          # [k, a, b]
    gamma = 0.5 * (dm.transpose(1, 2, 0) + dm.transpose(1, 0, 2) - dm)
    return gamma @ qd


@pytest.mark.parametrize("name", SHIPPED)
def test_its_coriolis_matrix_is_christoffel_and_keeps_m_dot_minus_2c_skew(name):
    call, pkg = functions(name, "c")
    n = pkg.DOF
    eps = 1e-6
    for q, qd, _, _ in draws(n, 2, seed=7):
        zero = np.zeros(n)
        base = call("passivity_torque", q, qd, zero, zero)
        coriolis = np.column_stack([call("passivity_torque", q, qd, e, zero) - base
                                    for e in np.eye(n)])
        assert_close(coriolis, christoffel_by_differences(call, q, qd), 1e-6, f"{name} C")
        m_dot = (call("mass_matrix", q + eps * qd) - call("mass_matrix", q - eps * qd)) / (
            2 * eps)
        skew = m_dot - 2 * coriolis
        assert_close(skew + skew.T, np.zeros((n, n)), 1e-6, f"{name} Ṁ − 2C skew")


def test_batched_and_runtime_parameters():
    """A leading batch axis gives the single calls; non-default p reach every term."""
    call, pkg = functions("puma560_friction", "c")
    params = pkg.PACKAGE.manifest.param_defaults
    assert params, "puma560_friction has runtime parameters"
    p = np.asarray(params) * np.random.default_rng(8).uniform(0.5, 1.5, len(params))
    states = np.array(draws(pkg.DOF, 5, seed=8))           # (5, 4, n)
    batch = call("passivity_torque", *states.transpose(1, 0, 2), p=p)
    names = pkg.PACKAGE.manifest.function_names
    for k, (q, qd, qd_r, qdd_r) in enumerate(states):
        single = call("passivity_torque", q, qd, qd_r, qdd_r, p=p)
        assert np.array_equal(batch[k], single)
        ref = (call("mass_matrix", q, p=p) @ qdd_r + call("coriolis_matrix", q, qd, p=p) @ qd_r
               + call("gravity", q, p=p))
        if "friction_torque" in names:
            ref = ref + call("friction_torque", qd, p=p)
        assert_close(single, ref, 1e-12, "non-default p")


def numeric_reference(robot, q, qd, qd_r, qdd_r) -> np.ndarray:
    """The numeric path (POE brackets, independent of the recursion) assembled."""
    return (numeric.mass_matrix(robot, q) @ qdd_r + numeric.coriolis_matrix(robot, q, qd) @ qd_r
            + numeric.gravity(robot, q) + numeric.friction_torque(robot, qd))


def lambdified(robot):
    n = robot.dof
    q, qd, _ = joint_symbols(n)
    qd_r, qdd_r = vector("qd_r", n), vector("qdd_r", n)
    definitions, tau = passivity_terms(robot, q, qd, qd_r, qdd_r)
    params = [p.symbol for p in robot.runtime_parameters]
    return sp.lambdify([q, qd, qd_r, qdd_r, params], tau, modules="numpy",
                       cse=lambda e: (definitions, e))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains)
def test_random_chains_with_friction_and_armature_match_the_numeric_path(chain):
    seed, dof = chain
    rng = np.random.default_rng(seed)
    robot = with_terms(random_robot(seed, dof), rng, smooth=True)
    f = lambdified(robot)
    numeric_robot = robot.numeric()
    for _ in range(2):
        q, qd, qd_r, qdd_r = rng.uniform(-np.pi, np.pi, (4, dof))
        tau = np.asarray(f(q, qd, qd_r, qdd_r, []), dtype=float).ravel()
        assert_close(tau, numeric_reference(numeric_robot, q, qd, qd_r, qdd_r), 1e-10,
                     f"random chain {seed}/{dof}")


def test_the_classic_two_velocity_recursion_would_not_be_christoffel():
    """Why the Christoffel-consistent force: at the COM, the moment of B(v) v_r is
    ½[ω × I ω_r + ω_r × I ω − I(ω × ω_r)] = −ω × Σ ω_r (what the pass computes), while the
    classic recursion (f = 𝓘α + v ×* 𝓘v_r, Niemeyer–Slotine) has ω × I ω_r; the two agree
    at ω_r = ω only. One random body."""
    rng = np.random.default_rng(9)
    a = rng.normal(size=(3, 3))
    inertia = a @ a.T + np.eye(3)
    second = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    w, wr = rng.normal(size=(2, 3))
    ours = -np.cross(w, second @ wr)
    christoffel = 0.5 * (np.cross(w, inertia @ wr) + np.cross(wr, inertia @ w)
                         - inertia @ np.cross(w, wr))
    classic = np.cross(w, inertia @ wr)
    assert_close(ours, christoffel, 1e-14, "B(v) v_r at the COM")
    assert np.abs(classic - christoffel).max() > 1e-3
    assert_close(-np.cross(w, second @ w), np.cross(w, inertia @ w), 1e-14, "ω_r = ω")


def test_a_robot_without_friction_has_no_friction_term():
    robot = load_robot("planar2")
    n = robot.dof
    f = lambdified(robot)
    p = [x.value for x in robot.runtime_parameters]
    zero = np.zeros(n)
    q = np.array([0.3, -0.4])
    tau = np.asarray(f(q, zero, zero, zero, p), dtype=float).ravel()
    assert_close(tau, numeric.gravity(robot.numeric(), q), 1e-12, "τ(q, 0, 0, 0) = G(q)")
