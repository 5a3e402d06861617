"""The derivative functions: Pinocchio's analytical derivatives, finite differences of our
own functions, and the identities between them (∂q̈/∂τ · M = I, A and B of sim.rk4.linearize);
the RK4 step composed of them (sim.rk4 in numpy and CasADi, kg_rk4.h in C).

Derivatives are opt-in: panda ships with them; planar2 and puma560_friction are
generated here with them into a temporary folder."""

from __future__ import annotations

import ctypes
import importlib
import json

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from generation import generate_into, import_generated
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pinocchio_reference import pinocchio_model
from random_robots import random_robot

from codegen.emit.derivative_programs import derivative_programs
from codegen.loaders import load_robot
from codegen.recursive import derive
from sim import numeric, rk4
from sim.toolchain import compile_shared

RTOL = 1e-9


def close(ours, ref, rtol, what):
    scale = max(1.0, float(np.abs(ref).max()))
    err = float(np.abs(np.asarray(ours) - ref).max()) / scale
    assert err <= rtol, f"{what}: relative error {err:.2e} > {rtol:.0e}"


#: robots generated here with derivatives (name -> with CasADi); panda ships with them
GENERATED_HERE = {"planar2": ("casadi",), "puma560_friction": ()}
WITH_DERIVATIVES = ["panda", *GENERATED_HERE]


@pytest.fixture(scope="module")
def derivative_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("derivatives")
    for name, backends in GENERATED_HERE.items():
        generate_into(root, name, backends=backends, derivatives=True)
    return root


@pytest.fixture(scope="module")
def package(derivative_root):
    cache = {}

    def load(name: str):
        if name not in cache:
            cache[name] = (importlib.import_module(f"generated.{name}") if name == "panda"
                           else import_generated(derivative_root, name))
        return cache[name]
    return load


def friction_slope(robot, qd):
    """diag ∂τ_f/∂q̇ in closed form: F_v + F_c (1 − tanh²(q̇/ε))/ε for a smooth Coulomb
    term, F_v alone for a sgn one (its derivative away from q̇ = 0)."""
    slope = np.zeros(len(qd))
    for i, joint in enumerate(robot.resolved().joints):
        fr = joint.friction
        if fr is None:
            continue
        slope[i] = float(fr.viscous)
        if fr.smooth is not None:
            eps = float(fr.smooth)
            slope[i] += float(fr.coulomb) * (1 - np.tanh(qd[i] / eps) ** 2) / eps
    return np.diag(slope)


def pinocchio_derivatives(pm, q, qd, qdd):
    data = pm.createData()
    dq, dv, _ = pin.computeRNEADerivatives(pm, data, q, qd, qdd)
    tau = pin.rnea(pm, data, q, qd, qdd).copy()
    pin.computeABADerivatives(pm, data, q, qd, tau)
    minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
    return dq.copy(), dv.copy(), tau, data.ddq_dq.copy(), data.ddq_dv.copy(), minv


@pytest.mark.parametrize("name", WITH_DERIVATIVES)
def test_generated_derivatives_match_pinocchio(name, rng, package):
    """∂τ = computeRNEADerivatives, ∂q̈ = computeABADerivatives (with armature); Pinocchio
    has no joint friction: ours adds diag(∂τ_f/∂q̇) to ∂τ/∂q̇, checked apart."""
    pkg, robot = package(name), load_robot(name)
    pm = pinocchio_model(robot)
    for _ in range(3):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        dq, dv, tau, aq, av, minv = pinocchio_derivatives(pm, q, qd, qdd)
        slope = friction_slope(robot, qd)
        ours_q, ours_v = pkg.inverse_dynamics_derivatives(q, qd, qdd)
        close(ours_q, dq, RTOL, f"{name} dtau/dq")
        close(ours_v, dv + slope, RTOL, f"{name} dtau/dqd")
        tau = tau + numeric.friction_torque(robot.numeric(), qd)
        fq, fv, ft = pkg.forward_dynamics_derivatives(q, qd, tau)
        close(ft, minv, RTOL, f"{name} dqdd/dtau")
        close(fq, aq, RTOL, f"{name} dqdd/dq")
        close(fv, av - minv @ slope, RTOL, f"{name} dqdd/dqd")
        close(ft @ pkg.mass_matrix(q), np.eye(robot.dof), RTOL, f"{name} M^-1 M")


@pytest.mark.parametrize("name", ["planar2", "puma560_friction", "panda"])
def test_derivatives_match_central_differences_of_our_functions(name, rng, package):
    """∂τ, ∂q̈, A, B and the RK4 Jacobian (sim.rk4) against central differences (1e-6)."""
    pkg = package(name)
    n, h, tol = pkg.DOF, 1e-6, 1e-6
    q, qd, qdd = rng.uniform(-1, 1, size=(3, n))
    qd = np.where(np.abs(qd) < 0.05, 0.3, qd)   # away from a sgn friction's jump

    def jac(f, x, *rest, split=None):
        cols = []
        for k in range(len(x)):
            e = np.zeros(len(x))
            e[k] = h
            cols.append((f(x + e, *rest) - f(x - e, *rest)) / (2 * h))
        return np.array(cols).T

    dq, dv = pkg.inverse_dynamics_derivatives(q, qd, qdd)
    close(dq, jac(lambda x: pkg.inverse_dynamics(x, qd, qdd), q), tol, "dtau/dq")
    close(dv, jac(lambda x: pkg.inverse_dynamics(q, x, qdd), qd), tol, "dtau/dqd")
    tau = pkg.inverse_dynamics(q, qd, qdd)
    fq, fv, ft = pkg.forward_dynamics_derivatives(q, qd, tau)
    close(fq, jac(lambda x: pkg.forward_dynamics(x, qd, tau), q), tol, "dqdd/dq")
    close(fv, jac(lambda x: pkg.forward_dynamics(q, x, tau), qd), tol, "dqdd/dqd")
    close(ft, jac(lambda x: pkg.forward_dynamics(q, qd, x), tau), tol, "dqdd/dtau")
    a, b = rk4.linearize(pkg, q, qd, tau)
    x = np.concatenate([q, qd])

    def f(xx, u):
        return np.concatenate([xx[n:], pkg.forward_dynamics(xx[:n], xx[n:], u)])

    close(a, jac(f, x, tau), tol, "A")
    close(b, jac(lambda u: f(x, u), tau), tol, "B")
    dt = 0.01
    x_next, jx, ju = rk4.rk4_step_jacobian(pkg, x, tau, dt)
    close(x_next, rk4.rk4_step(pkg, x, tau, dt), 1e-14, "rk4 x+")
    close(jx, jac(lambda xx: rk4.rk4_step(pkg, xx, tau, dt), x), tol, "dx+/dx")
    close(ju, jac(lambda u: rk4.rk4_step(pkg, x, u, dt), tau), tol, "dx+/du")
    k1 = f(x, tau)
    k2 = f(x + dt / 2 * k1, tau)
    k3 = f(x + dt / 2 * k2, tau)
    k4 = f(x + dt * k3, tau)
    close(x_next, x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), 1e-12, "rk4 formula")


@pytest.mark.parametrize("name", WITH_DERIVATIVES)
def test_dtau_dqd_is_twice_the_christoffel_matrix(name, rng, package):
    """h = C(q, q̇) q̇ is quadratic in q̇ with Christoffel symbols symmetric in their last two
    indices, so ∂τ/∂q̇ = 2 C(q, q̇) + diag(∂τ_f/∂q̇): the generated ∂τ/∂q̇ against twice the
    generated coriolis_matrix and the numeric path's C (sim.numeric)."""
    pkg, robot = package(name), load_robot(name)
    num = robot.numeric()
    for _ in range(3):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, robot.dof))
        qd = np.where(np.abs(qd) < 0.05, 0.3, qd)   # away from a sgn friction's jump
        dv = pkg.inverse_dynamics_derivatives(q, qd, qdd)[1] - friction_slope(robot, qd)
        close(dv, 2 * pkg.coriolis_matrix(q, qd), RTOL, f"{name} dtau/dqd = 2C")
        close(dv, 2 * numeric.coriolis_matrix(num, q, qd), RTOL, f"{name} 2C numeric")


def test_sgn_friction_differentiates_to_zero_away_from_rest(rng, package):
    """puma560_friction's sgn Coulomb terms add only F_v to ∂τ/∂q̇ (their derivative is 0)."""
    robot = load_robot("puma560_friction")
    sgn = [i for i, j in enumerate(robot.resolved().joints)
           if j.friction is not None and j.friction.smooth is None and j.friction.coulomb != 0]
    assert sgn, "puma560_friction has sgn Coulomb friction"
    pm = pinocchio_model(robot)
    q, qd, qdd = rng.uniform(-1, 1, size=(3, robot.dof))
    _, dv, *_ = pinocchio_derivatives(pm, q, qd, qdd)
    fv = np.array([float(j.friction.viscous) if j.friction else 0.0
                   for j in robot.resolved().joints])
    ours = package("puma560_friction").inverse_dynamics_derivatives(q, qd, qdd)[1]
    close((ours - dv)[:, sgn], np.diag(fv)[:, sgn], RTOL, "sgn friction")


def test_tuples_batches_out_and_the_numpy_backend(rng, package):
    """Several outputs: a tuple; batched; out= a tuple, filled in place; numpy agrees."""
    pkg = package("planar2")
    q, qd, tau = rng.uniform(-1, 1, size=(3, 5, 2))
    result = pkg.forward_dynamics_derivatives(q, qd, tau)
    assert isinstance(result, tuple) and [r.shape for r in result] == [(5, 2, 2)] * 3
    out = tuple(np.empty((5, 2, 2)) for _ in range(3))
    again = pkg.forward_dynamics_derivatives(q, qd, tau, out=out)
    assert all(a is b for a, b in zip(again, out, strict=True))
    for a, b in zip(result, again, strict=True):
        np.testing.assert_array_equal(a, b)
    slow = pkg.PACKAGE.numpy.forward_dynamics_derivatives(q, qd, tau)
    for a, b in zip(result, slow, strict=True):
        close(a, b, 1e-12, "numpy backend")
    for k in range(5):
        one = pkg.forward_dynamics_derivatives(q[k], qd[k], tau[k])
        for a, b in zip(one, result, strict=True):
            np.testing.assert_array_equal(a, b[k])
    numpy_module = pkg.PACKAGE.numpy
    for backend in (pkg.forward_dynamics_derivatives, numpy_module.forward_dynamics_derivatives):
        with pytest.raises(TypeError, match="out must be a tuple of 3 arrays"):
            backend(q, qd, tau, out=out[0])
        with pytest.raises(ValueError, match="must not share memory"):
            backend(q, qd, tau, out=(out[0], out[0], out[1]))
        with pytest.raises(ValueError, match="out must have shape"):
            backend(q, qd, tau, out=(out[0], out[1], np.empty((5, 4))))
        # the outputs are written in place while the inputs are read: no aliasing
        flat = np.zeros(60)
        parts = tuple(flat[20 * k: 20 * (k + 1)].reshape(5, 2, 2) for k in range(3))
        with pytest.raises(ValueError, match="must not share memory with input qd"):
            backend(q, flat[30:40].reshape(5, 2), tau, out=parts)
        with pytest.raises(TypeError, match="out must"):
            backend(q, qd, tau, out=(out[0], out[1], [[0.0] * 2] * 2))
    # linearize: the extension's, and sim.rk4's numpy composition on the numpy backend
    ab = np.full((5, 4, 4), np.nan), np.full((5, 4, 2), np.nan)
    got = rk4.linearize(numpy_module, q, qd, tau, out=ab)
    assert all(a is b for a, b in zip(got, ab, strict=True))
    for a, b in zip(pkg.PACKAGE.c.linearize(q, qd, tau), ab, strict=True):
        close(a, b, 1e-12, "linearize, numpy backend")
    with pytest.raises(ValueError, match="linearize: out must have shape"):
        pkg.PACKAGE.c.linearize(q, qd, tau, out=(ab[0], np.empty((5, 4, 4))))


def test_several_outputs_written_in_place_for_any_batch_and_thread_count(rng, package):
    """The tuple's arrays are written directly, state by state: a batch (2-d batch shape,
    shared inputs, keyword parameters, an empty batch) equals its states one by one, and a
    batch that runs on threads (>= 2 KG_THREAD_MIN states) is bitwise the same for 1 and 2
    threads and equal to the numpy backend."""
    pkg = package("planar2")
    idd, fdd = pkg.inverse_dynamics_derivatives, pkg.forward_dynamics_derivatives
    q, qd = rng.uniform(-1, 1, size=(2, 2, 3, 2))
    tau = rng.uniform(-1, 1, 2)                       # shared across the batch
    man = pkg.PACKAGE.manifest
    p = np.array(man.param_defaults)
    p[list(man.param_names).index("g")] = 3.0
    for fn in (fdd, idd):
        batch = fn(q, qd, tau, g=3.0)
        assert all(b.shape == (2, 3, 2, 2) for b in batch)
        for i, j in np.ndindex(2, 3):
            one = fn(q[i, j], qd[i, j], tau, p=p)
            for a, b in zip(one, batch, strict=True):
                np.testing.assert_array_equal(a, b[i, j])
        empty = fn(np.empty((0, 2)), np.empty((0, 2)), tau)
        assert all(e.shape == (0, 2, 2) for e in empty)
    n = 5000
    q, qd, tau = rng.uniform(-1, 1, size=(3, n, 2))
    one = fdd(q, qd, tau, threads=1)
    two = tuple(np.full((n, 2, 2), np.nan) for _ in range(3))
    assert fdd(q, qd, tau, threads=2, out=two) is not None
    slow = pkg.PACKAGE.numpy.forward_dynamics_derivatives(q, qd, tau)
    for a, b, c in zip(one, two, slow, strict=True):
        np.testing.assert_array_equal(a, b)
        close(a, c, 1e-12, "threaded batch against numpy")
    with pytest.raises(ValueError, match="threads must be >= 1"):
        fdd(q, qd, tau, threads=0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'x'"):
        fdd(q, qd, tau, x=1)


def test_casadi_functions_carry_the_generated_jacobian(rng, package):
    """The serialized forward_dynamics gives the generated derivatives to AD, also through
    the RK4 step composed of it (sim.rk4.casadi_rk4_step); sim.rk4.casadi_linearize = the
    C extension's linearize."""
    import casadi

    pkg = package("planar2")
    fns = pkg.PACKAGE.casadi_functions
    p = list(pkg.PACKAGE.manifest.param_defaults)
    x = casadi.MX.sym("x", 4)
    u = casadi.MX.sym("u", 2)
    fd = rk4.with_generated_jacobian(fns)
    step = rk4.casadi_rk4_step(fd, 2, p)
    jac = casadi.Function("j", [x, u], [casadi.jacobian(step(x, u, 0.01), x)])
    x0, u0 = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 2)
    _, jx, _ = rk4.rk4_step_jacobian(pkg, x0, u0, 0.01)
    close(np.array(jac(x0, u0)), jx, 1e-12, "rk4_step's casadi Jacobian")
    lin = rk4.casadi_linearize(fns)
    assert lin.name_out() == ["A", "B"]
    for ours, c_ext in zip(lin(x0[:2], x0[2:], u0, [*p[:-1], 3.0]),
                           pkg.PACKAGE.c.linearize(x0[:2], x0[2:], u0, g=3.0), strict=True):
        close(np.array(ours), c_ext, 1e-12, "casadi linearize")
    q = casadi.MX.sym("q", 2)
    jq = casadi.Function("j", [q], [casadi.jacobian(fd(q, u0[:2] * 0, u0, p), q)])
    fq, _, _ = pkg.forward_dynamics_derivatives(x0[:2], np.zeros(2), u0)
    close(np.array(jq(x0[:2])), fq, 1e-12, "forward_dynamics' casadi Jacobian")


def _evaluator(program):
    """``f(*inputs) -> [outputs]`` of a Program, by SymPy's lambdify of its assignments;
    a Solve epilogue (its targets hold B) by numpy.linalg.solve of L D Lᵀ from its
    factors: independent of the backends' row sweeps."""
    groups = [list(symbols) for _, symbols in program.inputs]
    mats = [sp.Matrix(list(e)) for _, e in program.outputs]
    mats += [sp.Matrix(list(s.exprs)) for s in program.solves]
    shapes = [a.shape for a, _ in program.outputs]
    f = sp.lambdify(groups, mats, modules="numpy",
                    cse=lambda e: (list(program.assignments), e))

    def evaluate(*args):
        values = [np.asarray(v, float).ravel() for v in f(*args)]
        outs = [v.reshape(s) for v, s in zip(values[:len(shapes)], shapes, strict=True)]
        for solve, factors in zip(program.solves, values[len(shapes):], strict=True):
            n = len(solve.inv_d)
            lower = np.eye(n)
            lower[np.tril_indices(n, -1)] = factors[:n * (n - 1) // 2]
            mass = lower @ np.diag(1 / factors[n * (n - 1) // 2:]) @ lower.T
            for t in solve.targets:
                outs[t] = solve.scale * np.linalg.solve(mass, outs[t])
        return outs
    return evaluate


def _program_functions(model):
    wanted = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")
    return {p.name: _evaluator(p) for p in derivative_programs(model) if p.name in wanted}


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), dof=st.integers(1, 4))
def test_random_chains_with_prismatic_joints_match_pinocchio(seed, dof):
    robot = random_robot(seed, dof)
    model = derive(robot)
    fns = _program_functions(model)
    pm = pinocchio_model(model.robot)
    rng = np.random.default_rng(seed)
    q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, dof))
    dq, dv, tau, aq, av, minv = pinocchio_derivatives(pm, q, qd, qdd)
    ours_q, ours_v = fns["inverse_dynamics_derivatives"](q, qd, qdd)
    close(ours_q, dq, RTOL, "random dtau/dq")
    close(ours_v, dv, RTOL, "random dtau/dqd")
    fq, fv, ft = fns["forward_dynamics_derivatives"](q, qd, tau)
    close(fq, aq, RTOL, "random dqdd/dq")
    close(fv, av, RTOL, "random dqdd/dqd")
    close(ft, minv, RTOL, "random dqdd/dtau")
    close(ours_v, 2 * numeric.coriolis_matrix(model.robot.numeric(), q, qd), RTOL,
          "random dtau/dqd = 2C")


def test_kg_rk4_in_c_matches_the_numpy_composition(package, derivative_root, tmp_path, rng):
    """<robot>_linearize and <robot>_rk4_step(_jacobian) of kg_rk4.h (the package's C on
    its own, and the extension's entries that sim.rk4 calls) = the numpy composition."""
    pkg = package("planar2")
    folder = derivative_root / "planar2"
    lib = ctypes.CDLL(str(compile_shared([folder / "planar2.c"], tmp_path / "libp2.so",
                                         include_dirs=[folder])))
    x, u = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 2)
    dt, p = np.array([0.02]), np.array(pkg.PACKAGE.manifest.param_defaults)
    x_next, jx, ju = np.empty(4), np.empty((4, 4)), np.empty((4, 2))

    def ptr(a):
        return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    lib.planar2_rk4_step_jacobian(ptr(x), ptr(u), ptr(dt), ptr(p), ptr(x_next), ptr(jx),
                                  ptr(ju))
    ref = rk4.rk4_step_jacobian_numpy(pkg, x, u, 0.02)
    for ours, theirs, what in zip((x_next, jx, ju), ref, ("x+", "dx+/dx", "dx+/du"),
                                  strict=True):
        close(ours, theirs, 1e-13, f"kg_rk4 {what}")
    step = np.empty(4)
    lib.planar2_rk4_step(ptr(x), ptr(u), ptr(dt), ptr(p), ptr(step))
    np.testing.assert_array_equal(step, x_next)
    a, b = np.full((4, 4), np.nan), np.full((4, 2), np.nan)   # every entry written
    lib.planar2_linearize(ptr(x[:2]), ptr(x[2:]), ptr(u), ptr(p), ptr(a), ptr(b))
    for ours, theirs in zip((a, b), rk4.linearize_numpy(pkg, x[:2], x[2:], u), strict=True):
        np.testing.assert_array_equal(ours, theirs)
    qs, vs, us = rng.uniform(-1, 1, (3, 5, 2))
    ab = np.full((5, 4, 4), np.nan), np.full((5, 4, 2), np.nan)
    assert pkg.PACKAGE.c.linearize(qs, vs, us, out=ab, g=3.0) is not None
    for via_sim, via_out, numpy_only in zip(rk4.linearize(pkg, qs, vs, us, g=3.0), ab,
                                            rk4.linearize_numpy(pkg, qs, vs, us, g=3.0),
                                            strict=True):
        np.testing.assert_array_equal(via_sim, via_out)
        np.testing.assert_array_equal(via_sim, numpy_only)
    assert rk4.linearize(pkg, qs, vs, us, g=2.0)[0][0, 2, 1] != ab[0][0, 2, 1]   # g is used
    # the extension: the same C, one state and batches, parameters, out=
    ext = pkg.PACKAGE.c
    for a, b in zip(ext.rk4_step_jacobian(x, u, dt), (x_next, jx, ju), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(rk4.rk4_step(pkg, x, u, 0.02), x_next)
    xs, us = rng.uniform(-1, 1, (6, 4)), rng.uniform(-1, 1, (6, 2))
    g = {"g": 3.0}
    out = (np.empty((6, 4)), np.empty((6, 4, 4)), np.empty((6, 4, 2)))
    got = rk4.rk4_step_jacobian(pkg, xs, us, 0.02, **g)
    assert ext.rk4_step_jacobian(xs, us, dt, out=out, **g) is not None
    for a, b, c in zip(got, out, rk4.rk4_step_jacobian_numpy(pkg, xs, us, 0.02, **g),
                       strict=True):
        np.testing.assert_array_equal(a, b)
        close(a, c, 1e-13, "batched rk4_step_jacobian")
    close(rk4.rk4_step(pkg, xs, us, 0.02, **g), rk4.rk4_step_numpy(pkg, xs, us, 0.02, **g),
          1e-13, "batched rk4_step")
    with pytest.raises(ValueError, match="rk4_step: dt must have shape"):
        ext.rk4_step(x, u, 0.02)


def test_derivatives_are_opt_in(tmp_path):
    """Without [codegen] derivatives the functions are absent; a bad value is one line."""
    from codegen.loaders import RobotSpecError, codegen_options

    assert codegen_options("panda") == {"derivatives": True}
    assert codegen_options("planar2") == {"derivatives": False}
    source = (load_robot("planar2").source)
    text = open(source, encoding="utf-8").read()
    good, bad = tmp_path / "good.toml", tmp_path / "bad.toml"
    good.write_text(text + "\n[codegen]\nderivatives = true\n", encoding="utf-8")
    bad.write_text(text + "\n[codegen]\nderivatives = \"yes\"\n", encoding="utf-8")
    assert codegen_options(good) == {"derivatives": True}
    assert load_robot(good).dof == 2   # the robot loaders accept the table
    with pytest.raises(RobotSpecError, match=r"bad\.toml.*codegen\.derivatives.*true or false"):
        codegen_options(bad)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(text + "\n[codegen]\nderivative = true\n", encoding="utf-8")
    with pytest.raises(RobotSpecError, match=r"unknown key.*derivatives"):
        codegen_options(wrong)
    names = set(importlib.import_module("generated.planar2").PACKAGE.function_names)
    assert not names & {"inverse_dynamics_derivatives", "forward_dynamics_derivatives"}


def test_generate_flag_and_a_bad_codegen_table_on_the_command_line(tmp_path):
    """generate --derivatives adds the functions; a bad [codegen] is one line, no traceback."""
    from click.testing import CliRunner

    from codegen.cli import main

    args = ["generate", "--no-compile", "--no-casadi", "--out", str(tmp_path)]
    result = CliRunner().invoke(main, [*args, "--derivatives", "planar2"])
    assert result.exit_code == 0, result.output
    manifest = json.loads((tmp_path / "planar2" / "manifest.json").read_text())
    names = {f["name"] for f in manifest["functions"]}
    assert {"inverse_dynamics_derivatives", "forward_dynamics_derivatives"} <= names
    source = open(load_robot("planar2").source, encoding="utf-8").read()
    bad = tmp_path / "bad.toml"
    bad.write_text(source + "\n[codegen]\nderivatives = 1\n", encoding="utf-8")
    result = CliRunner().invoke(main, [*args, str(bad)])
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert "codegen.derivatives" in result.output and "true or false" in result.output
