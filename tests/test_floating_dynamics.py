"""Dynamics on a floating base against Pinocchio's free-flyer, to 1e-9 relative.

Random trees and chains on a free-flying base (:func:`floating`: a random base link in
front of :func:`random_robots.random_tree`'s joints), the derivation's M, C, G, h, τ and
whole generated packages (compiled C and numpy, batched: q̈ against ``aba`` too), in
Pinocchio's convention: q = [p; quaternion (x, y, z, w); joints], v = [v; ω] of the base
in its own frame, derivatives with respect to q's tangent (``computeRNEADerivatives``,
``computeABADerivatives``). Physics of the floating robot: C v + G = h, Ṁ − 2C skew-symmetric, M
independent of the base's pose, the centre of mass falling at g whatever the state when
no torque acts, and, without gravity, the spatial momentum and the energy conserved
along an RK4 run on the configuration manifold.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from conftest import ALL_SHIPPED, FLOATING_SHIPPED
from generation import import_generated
from hypothesis import HealthCheck, given, settings
from pinocchio_reference import dynamics
from random_robots import random_inertia, random_tree, trees
from test_tree_dynamics import pinocchio_derivatives
from tolerances import assert_close

from codegen import dynamics as derivation
from codegen import floating_derivatives
from codegen.emit import generate
from codegen.loaders import load_robot, shipped_path
from codegen.robot import Link, Robot
from sim.pinocchio_model import pinocchio_model
from sim.rk4 import rk4_step_manifold

Matrix = sp.ImmutableMatrix


def floating(robot: Robot, seed: int) -> Robot:
    """``robot`` on a free-flying base link of random mass, COM, COM frame and inertia."""
    rng = np.random.default_rng([seed, 7])
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    base = Link("base", sp.Float(rng.uniform(0.5, 5.0)), Matrix(rng.uniform(-0.2, 0.2, 3)),
                Matrix(rotation), Matrix(random_inertia(rng)))
    return replace(robot, base=base)


def random_state(robot: Robot, rng: np.random.Generator):
    """(q, v, a): a random unit quaternion, joint angles, velocities and accelerations."""
    q = np.concatenate([rng.uniform(-1, 1, 3), _unit(rng.normal(size=4)),
                        rng.uniform(-np.pi, np.pi, robot.dof)])
    v, a = rng.uniform(-2, 2, size=(2, robot.nv))
    return q, v, a


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x)


def lambdified(model):
    f = model.lambdify(["M", "C", "G", "h", "tau"], ["q", "qd", "qdd"])

    def evaluate(q, v, a):
        M, C, G, h, tau = (np.asarray(x, dtype=float) for x in f(q, v, a))
        return {"M": M, "C": C, "G": G.ravel(), "h": h.ravel(), "tau": tau.ravel()}

    return evaluate


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees)
def test_random_floating_trees_agree_with_pinocchio(tree):
    seed, dof = tree
    robot = floating(random_tree(seed, min(dof, 5)), seed)
    model = derivation.derive(robot)
    assert model.M.shape == (robot.nv, robot.nv) and len(model.q) == robot.nq
    f, reference = lambdified(model), pinocchio_model(robot)
    rng = np.random.default_rng(seed)
    for _ in range(2):
        q, v, a = random_state(robot, rng)
        ours, ref = f(q, v, a), dynamics(reference, q, v, a)
        for key in ("M", "C", "G", "h", "tau"):
            assert_close(ours[key], ref[key], 1e-9, f"{robot.name} floating {key}")


def test_floating_physics():
    """C v + G = h; Ṁ − 2C skew (finite differences along v); M independent of the base
    pose; with τ = 0 the centre of mass accelerates at g (Pinocchio's COM kinematics)."""
    robot = floating(random_tree(20261224, 5), 3)
    model = derivation.derive(robot)
    f, reference = lambdified(model), pinocchio_model(robot)
    data = reference.createData()
    rng = np.random.default_rng(5)
    q, v, a = random_state(robot, rng)
    at = f(q, v, a)
    assert_close(at["C"] @ v + at["G"], at["h"], 1e-12, "C v + G = h")
    eps = 1e-6
    plus = f(pin.integrate(reference, q, eps * v), v, a)["M"]
    minus = f(pin.integrate(reference, q, -eps * v), v, a)["M"]
    m_dot = (plus - minus) / (2 * eps)
    skew = m_dot - 2 * at["C"]
    assert_close(skew + skew.T, np.zeros_like(skew), 1e-6, "Mdot - 2C skew")
    moved = q.copy()
    moved[:7] = np.concatenate([rng.normal(size=3), _unit(rng.normal(size=4))])
    assert_close(f(moved, v, a)["M"], at["M"], 1e-13, "M independent of the base pose")
    qdd = np.linalg.solve(at["M"], -at["h"])
    pin.centerOfMass(reference, data, q, v, qdd)
    gravity = np.array(robot.numeric().gravity)
    assert_close(data.acom[0], gravity, 1e-9, "COM acceleration")


def _two_chains() -> Robot:
    """puma560's chain on a floating base (with its runtime parameters)."""
    return replace(floating(load_robot(shipped_path("puma560")), 11), name="puma_floating")


@pytest.fixture(scope="module", params=["tree", "chain"])
def package(request, tmp_path_factory):
    """(robot, compiled package, numpy module) of a generated floating robot."""
    if request.param == "tree":
        robot = replace(floating(random_tree(20261225, 6), 1), name="floating_tree_pkg")
    else:
        robot = _two_chains()
    root = tmp_path_factory.mktemp("floating")
    frameworks = tuple(b for b in ("jax", "torch") if importlib.util.find_spec(b) is not None)
    generate(robot, root, derivatives=True, backends=frameworks)
    pkg = import_generated(root, robot.name)
    return robot, pkg, import_generated(root, f"{robot.name}.{robot.name}_numpy")


def test_generated_floating_robot_agrees_with_pinocchio(package):
    robot, pkg, numpy_module = package
    reference = pinocchio_model(robot)
    rng = np.random.default_rng(8)
    states = [random_state(robot, rng) for _ in range(3)]
    q, v, a = (np.array(x) for x in zip(*states, strict=True))
    refs = [dynamics(reference, *s) for s in states]
    ref = {k: np.array([r[k] for r in refs]) for k in refs[0]}
    for backend, f in (("c", pkg), ("numpy", numpy_module)):
        def close(ours, expected, what, backend=backend):
            assert_close(np.asarray(ours), expected, 1e-9, f"{robot.name} {backend} {what}")

        close(f.mass_matrix(q), ref["M"], "M")
        close(f.coriolis_matrix(q, v), ref["C"], "C")
        close(f.gravity(q), ref["G"], "G")
        close(f.nonlinear_effects(q, v), ref["h"], "h")
        close(f.inverse_dynamics(q, v, a), ref["tau"], "tau")
        close(f.forward_dynamics(q, v, ref["tau"]), ref["qdd"], "qdd (aba)")
        close(f.forward_dynamics(q[0], v[0], ref["tau"][0]), ref["qdd"][0], "qdd one state")
        ours_dq, ours_dv = f.inverse_dynamics_derivatives(q, v, a)
        ours_aq, ours_av, ours_minv = f.forward_dynamics_derivatives(q, v, ref["tau"])
        for k, state in enumerate(states):
            dq, dv, aq, av, minv = pinocchio_derivatives(reference, *state, ref["tau"][k])
            close(ours_dq[k], dq, "dtau/dq (tangent)")
            close(ours_dv[k], dv, "dtau/dv")
            close(ours_aq[k], aq, "dqdd/dq (tangent)")
            close(ours_av[k], av, "dqdd/dv")
            close(ours_minv[k], minv, "dqdd/dtau")


def test_jax_and_torch_on_a_floating_base(package):
    """The JAX and PyTorch views equal the C; JAX's jacfwd in v is the generated ∂τ/∂v,
    in q it is the derivative in q's coordinates (nv × nq, the straight line's autodiff:
    the generated ∂τ/∂q is on the tangent), as torch's gradient; both against differences."""
    robot, pkg, _ = package
    jax = pytest.importorskip("jax")
    torch = pytest.importorskip("torch")
    jax.config.update("jax_enable_x64", True)
    j, t = pkg.PACKAGE.jax, pkg.PACKAGE.torch
    q, v, a = random_state(robot, np.random.default_rng(13))
    for name, args in (("mass_matrix", (q,)), ("inverse_dynamics", (q, v, a)),
                       ("forward_dynamics", (q, v, a)), ("integrate", (q, v))):
        expected = getattr(pkg, name)(*args)
        assert_close(np.asarray(getattr(j, name)(*args)), expected, 1e-12, f"jax {name}")
        assert_close(getattr(t, name)(*map(torch.as_tensor, args)).numpy(), expected, 1e-12,
                     f"torch {name}")
    assert_close(np.asarray(jax.jacfwd(j.inverse_dynamics, argnums=1)(q, v, a)),
                 pkg.inverse_dynamics_derivatives(q, v, a)[1], 1e-12, "jax dtau/dv")
    eps = 1e-6
    coordinates = np.column_stack([
        (pkg.inverse_dynamics(q + eps * e, v, a) - pkg.inverse_dynamics(q - eps * e, v, a))
        / (2 * eps) for e in np.eye(robot.nq)])
    dq = np.asarray(jax.jacfwd(j.inverse_dynamics, argnums=0)(q, v, a))
    assert dq.shape == (robot.nv, robot.nq)
    assert_close(dq, coordinates, 1e-7, "jax dtau/dq (coordinates)")
    qt = torch.tensor(q, requires_grad=True)
    t.inverse_dynamics(qt, torch.as_tensor(v), torch.as_tensor(a)).sum().backward()
    assert_close(qt.grad.numpy(), coordinates.sum(axis=0), 1e-7, "torch grad q")


def test_generated_floating_normalises_the_quaternion(package):
    """A quaternion of any length stands for its unit quaternion (the documented rule)."""
    robot, pkg, numpy_module = package
    rng = np.random.default_rng(9)
    q, v, a = random_state(robot, rng)
    scaled = q.copy()
    scaled[3:7] *= 3.7
    for f in (pkg, numpy_module):
        assert_close(f.inverse_dynamics(scaled, v, a), f.inverse_dynamics(q, v, a), 1e-12,
                     "tau with a scaled quaternion")
        assert_close(f.gravity(scaled), f.gravity(q), 1e-12, "G with a scaled quaternion")


def test_generated_floating_robot_shapes(package):
    robot, pkg, _ = package
    q = np.zeros(robot.nq)
    q[6] = 1.0
    assert pkg.mass_matrix(q).shape == (robot.nv, robot.nv)
    with pytest.raises(ValueError, match=str(robot.nq)):
        pkg.mass_matrix(np.zeros(robot.nv))


def test_free_floating_robot_conserves_momentum_and_energy(package):
    """No gravity (the chain's runtime g = 0), no torque: the spatial momentum about the
    world origin and the kinetic energy ½ vᵀ M v have zero rates under the generated q̈
    (central differences along the motion on the manifold), and stay put to 1e-10 over
    0.1 s of :func:`sim.rk4.rk4_step_manifold` (RKMK4 with the generated integrate and its
    Jacobian; adding the stages' velocities in the tangent space instead drifts by 1e-8,
    second order, Pinocchio's aba alike)."""
    robot, pkg, _ = package
    if "g" not in {p.name for p in robot.runtime_parameters}:
        pytest.skip("this robot's gravity is built in; the chain's runtime g = 0 floats free")
    reference = pinocchio_model(robot)
    data = reference.createData()
    rng = np.random.default_rng(10)
    q, v, _ = random_state(robot, rng)
    tau = np.zeros(robot.nv)

    def momentum(q, v):
        pin.forwardKinematics(reference, data, q, v)
        total = pin.Force.Zero()
        for i in range(1, reference.njoints):
            total += data.oMi[i].act(reference.inertias[i] * data.v[i])
        return total.vector.copy()

    def energy(q, v):
        return 0.5 * v @ pkg.mass_matrix(q, g=0.0) @ v

    eps, a = 1e-5, pkg.forward_dynamics(q, v, tau, g=0.0)
    ahead = pkg.integrate(q, eps * v), v + eps * a
    behind = pkg.integrate(q, -eps * v), v - eps * a
    scale = np.abs(momentum(q, v)).max()
    assert_close((momentum(*ahead) - momentum(*behind)) / (2 * eps) / scale, np.zeros(6), 1e-8,
                 "momentum rate")
    assert_close((energy(*ahead) - energy(*behind)) / (2 * eps) / energy(q, v), 0.0, 1e-8,
                 "energy rate")
    start = momentum(q, v), energy(q, v)
    for _ in range(200):
        q, v = rk4_step_manifold(pkg, q, v, tau, 5e-4, g=0.0)
    assert_close(momentum(q, v), start[0], 1e-10, "spatial momentum after 0.1 s")
    assert_close(energy(q, v), start[1], 1e-10, "kinetic energy after 0.1 s")
    assert abs(np.linalg.norm(q[3:7]) - 1) < 1e-14


def test_shipped_floating_flags_are_the_descriptions():
    """The shipped table's ``floating`` says what loading the description gives."""
    for name in ALL_SHIPPED:
        assert load_robot(name).floating == (name in FLOATING_SHIPPED), name
    assert {"solo12", "talos_reduced"} <= set(FLOATING_SHIPPED)


@pytest.mark.parametrize("name", FLOATING_SHIPPED)
def test_shipped_floating_robots_agree_with_pinocchios_urdf_parser(name):
    """generated/<robot> (checked in; C and numpy) against Pinocchio's own URDF parser with
    a ``JointModelFreeFlyer`` root, on the shipped file: dynamics, ``aba``, the derivatives
    when generated and the configuration maps (``integrate``, ``difference``, ``normalize``,
    ``neutral``)."""
    pkg = importlib.import_module(f"generated.{name}")
    numpy_module = importlib.import_module(f"generated.{name}.{name}_numpy")
    robot = load_robot(name)
    reference = pin.buildModelFromUrdf(str(shipped_path(name)), pin.JointModelFreeFlyer())
    assert (reference.nq, reference.nv) == (robot.nq, robot.nv)
    rng = np.random.default_rng(12)
    states = [random_state(robot, rng) for _ in range(3)]
    q, v, a = (np.array(x) for x in zip(*states, strict=True))
    refs = [dynamics(reference, *s) for s in states]
    ref = {k: np.array([r[k] for r in refs]) for k in refs[0]}
    step = 0.3 * rng.uniform(-1, 1, size=v.shape)
    q1 = np.array([pin.integrate(reference, x, d) for x, d in zip(q, step, strict=True)])
    derivatives = [pinocchio_derivatives(reference, *s, ref["tau"][k])
                   for k, s in enumerate(states)]
    for backend, f in (("c", pkg), ("numpy", numpy_module)):
        def close(ours, expected, what, backend=backend):
            assert_close(np.asarray(ours), expected, 1e-9, f"{name} {backend} {what}")

        close(f.mass_matrix(q), ref["M"], "M")
        close(f.coriolis_matrix(q, v), ref["C"], "C")
        close(f.gravity(q), ref["G"], "G")
        close(f.nonlinear_effects(q, v), ref["h"], "h")
        close(f.inverse_dynamics(q, v, a), ref["tau"], "tau")
        close(f.forward_dynamics(q, v, ref["tau"]), ref["qdd"], "qdd (aba)")
        close(f.integrate(q, step), q1, "integrate")
        close(f.difference(q, q1), step, "difference")
        close(f.normalize(np.concatenate([q[:, :3], 2 * q[:, 3:7], q[:, 7:]], axis=1)), q,
              "normalize")
        close(f.neutral(), pin.neutral(reference), "neutral")
        if not hasattr(f, "inverse_dynamics_derivatives"):
            continue
        dq, dv = f.inverse_dynamics_derivatives(q, v, a)
        aq, av, minv = f.forward_dynamics_derivatives(q, v, ref["tau"])
        for k, (pdq, pdv, paq, pav, pminv) in enumerate(derivatives):
            close(dq[k], pdq, "dtau/dq")
            close(dv[k], pdv, "dtau/dv")
            close(aq[k], paq, "dqdd/dq")
            close(av[k], pav, "dqdd/dv")
            close(minv[k], pminv, "dqdd/dtau")


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees)
def test_floating_derivative_recursion_equals_forward_mode(tree):
    """∂τ/∂(q, v) by the recursion (codegen.floating_derivatives) equals forward-mode
    differentiation of the whole inverse-dynamics program, on random floating trees."""
    seed, dof = tree
    robot = floating(random_tree(seed, min(dof, 4)), seed)
    model = derivation.derive(robot)
    q, v, a = random_state(robot, np.random.default_rng(seed))
    values = []
    for rows_of in (floating_derivatives.inverse_dynamics_rows,
                    floating_derivatives.forward_mode_rows):
        rows, extra = rows_of(model)
        definitions = [*model.definitions, *extra]
        f = sp.lambdify([list(model.q), list(model.qd), list(model.qdd)], rows,
                        modules="numpy", cse=lambda e, d=definitions: (d, e))
        values.append(np.array(f(q, v, a), dtype=float))
    assert_close(values[0], values[1], 1e-10, f"{robot.name}: recursion against forward mode")
