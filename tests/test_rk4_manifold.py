"""The linearization and the RKMK4 step Jacobian on solo12's configuration manifold
(:mod:`sim.rk4_manifold`): A, B against central differences of the generated forward
dynamics along ``integrate`` and against Pinocchio's ``computeABADerivatives`` on its own
URDF parser's free-flyer model; the step Jacobian against central differences of
:func:`sim.rk4.rk4_step_manifold` measured by ``difference`` at q⁺; batches."""

from __future__ import annotations

import importlib

import numpy as np
import pinocchio as pin
import pytest
from tolerances import assert_close

from codegen.loaders import shipped_path
from sim.rk4 import linearize, rk4_step_manifold
from sim.rk4_manifold import linearize_manifold, rk4_step_manifold_jacobian

NAME = "solo12"


@pytest.fixture(scope="module")
def pkg():
    return importlib.import_module(f"generated.{NAME}")


def _state(pkg, rng):
    q = np.asarray(pkg.neutral(), float).copy()
    quaternion = rng.normal(size=4)
    q[:3], q[3:7] = rng.normal(size=3), quaternion / np.linalg.norm(quaternion)
    q[7:] = rng.uniform(-1.5, 1.5, q.size - 7)
    n = q.size - 1
    return q, rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)


def _central(f, x, eps=1e-6):
    """Columns (f(x + ε eⱼ) − f(x − ε eⱼ)) / 2ε."""
    eye = np.eye(x.size)
    return np.stack([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in eye], axis=-1)


def test_linearize_matches_central_differences_and_pinocchio(pkg):
    rng = np.random.default_rng(29)
    reference = pin.buildModelFromUrdf(str(shipped_path(NAME)), pin.JointModelFreeFlyer())
    data = reference.createData()
    for _ in range(2):
        q, v, tau = _state(pkg, rng)
        n = v.size
        a, b = linearize_manifold(pkg, q, v, tau)
        assert (a.shape, b.shape) == ((2 * n, 2 * n), (2 * n, n))

        def f(x, q=q, v=v, tau=tau, n=n):   # (v, q̈) at (q ⊕ δq, v + δv, τ + δτ)
            vel = v + x[n:2 * n]
            return np.concatenate([vel, pkg.forward_dynamics(pkg.integrate(q, x[:n]), vel,
                                                             tau + x[2 * n:])])

        numeric = _central(f, np.zeros(3 * n))
        assert_close(a, numeric[:, :2 * n], 1e-6, "A by differences")
        assert_close(b, numeric[:, 2 * n:], 1e-6, "B by differences")
        pin.computeABADerivatives(reference, data, q, v, tau)
        expected_a = np.block([[np.zeros((n, n)), np.eye(n)], [data.ddq_dq, data.ddq_dv]])
        minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        assert_close(a, expected_a, 1e-9, "A (Pinocchio)")
        assert_close(b, np.vstack([np.zeros((n, n)), minv]), 1e-9, "B (Pinocchio)")
        dispatched = linearize(pkg, q, v, tau)
        assert_close(dispatched[0], a, 0.0, "sim.rk4.linearize dispatches")


@pytest.mark.parametrize("dt", [1e-2, 5e-2])
def test_step_jacobian_matches_central_differences(pkg, dt):
    rng = np.random.default_rng(int(dt * 1000))
    q, v, u = _state(pkg, rng)
    n = v.size
    q_next, v_next, jx, ju = rk4_step_manifold_jacobian(pkg, q, v, u, dt)
    nominal = rk4_step_manifold(pkg, q, v, u, dt)
    assert_close(q_next, nominal[0], 0.0, "q+ is rk4_step_manifold's")
    assert_close(v_next, nominal[1], 0.0, "v+ is rk4_step_manifold's")

    def step(x):   # (δq⁺ = difference(q⁺, ·), v⁺) of the perturbed step
        qq, vv = rk4_step_manifold(pkg, pkg.integrate(q, x[:n]), v + x[n:2 * n],
                                   u + x[2 * n:], dt)
        return np.concatenate([pkg.difference(q_next, qq), vv])

    numeric = _central(step, np.zeros(3 * n))
    ours = np.concatenate([jx, ju], axis=-1)
    assert_close(ours, numeric, 1e-6, f"step Jacobian dt={dt}")
    # not the vector-space answer: the base's rotation couples δq's blocks
    assert np.abs(jx[:6, :6] - np.eye(6)).max() > 1e-4


def test_batches_and_a_fixed_base_is_refused(pkg):
    rng = np.random.default_rng(3)
    states = [_state(pkg, rng) for _ in range(3)]
    q, v, u = (np.array(x).reshape(3, 1, -1) for x in zip(*states, strict=True))
    a, b = linearize_manifold(pkg, q, v, u)
    assert b.shape == (3, 1, 36, 18)
    out = rk4_step_manifold_jacobian(pkg, q, v, u, 1e-2)
    assert a.shape == (3, 1, 36, 36) and out[2].shape == (3, 1, 36, 36)
    for k, s in enumerate(states):
        one = rk4_step_manifold_jacobian(pkg, *s, 1e-2)
        for batched, single in zip(out, one, strict=True):
            assert_close(batched[k, 0], single, 1e-14, "batch row")
        assert_close(a[k, 0], linearize_manifold(pkg, *s)[0], 1e-14, "batched A")
    # the package's attributes (sim.package_hints): the same compositions bound to it
    q0, v0, u0 = states[0]
    for got, want in zip(pkg.rk4_step_manifold_jacobian(q0, v0, u0, 1e-2),
                         rk4_step_manifold_jacobian(pkg, q0, v0, u0, 1e-2), strict=True):
        assert_close(got, want, 0.0, "package attribute")
    assert_close(pkg.linearize(q0, v0, u0)[0], linearize_manifold(pkg, q0, v0, u0)[0], 0.0,
                 "package linearize")
    fixed = importlib.import_module("generated.planar2")
    with pytest.raises(ValueError, match="floating base"):
        linearize_manifold(fixed, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])


@pytest.mark.parametrize("size", [1e-3, 0.9])
def test_inverse_jacobian_derivative_against_differences(pkg, size):
    """∂(J(θ)⁻¹ w)/∂θ of the dexp⁻¹ series against central differences of the generated
    J = ``integrate_jacobians``' second output, small and large θ; past 1 rad, refused."""
    from sim.rk4_manifold import _inverse_jacobian_derivative

    rng = np.random.default_rng(4)
    q, _, _ = _state(pkg, rng)
    theta = rng.normal(size=18)
    theta[:6] *= size / np.linalg.norm(theta[3:6])
    w = rng.normal(size=18)

    def rate(t):
        return np.linalg.solve(pkg.integrate_jacobians(q, t)[1], w)

    numeric = _central(rate, theta)
    assert_close(_inverse_jacobian_derivative(theta, w), numeric[:6, :6], 1e-8,
                 f"H at |θ_ω| = {size}")
    assert_close(numeric[:, 6:], np.zeros((18, 12)), 1e-8, "H zero on the joints")
    assert_close(numeric[6:], np.zeros((12, 18)), 1e-8, "H zero on the joints")
    theta[3:6] *= 1.5 / size
    with pytest.raises(ValueError, match="smaller dt"):
        _inverse_jacobian_derivative(theta, w)
