"""One classical Runge-Kutta step of a generated package's dynamics, and its Jacobian, composed
at run time from the generated ``forward_dynamics`` and ``linearize`` (no generated RK4 code).

With x = (q, q̇), u = τ held over the step, f(x, u) = (q̇, q̈(q, q̇, τ)):

    k₁ = f(x),  k₂ = f(x + dt/2 k₁),  k₃ = f(x + dt/2 k₂),  k₄ = f(x + dt k₃)
    x⁺ = x + dt/6 (k₁ + 2k₂ + 2k₃ + k₄)

and by the chain rule through the stages, with Aᵢ, Bᵢ = ``linearize`` at stage i's state,
J₁ = [I 0], ∂kᵢ = Aᵢ Jᵢ + [0 Bᵢ], J₍ᵢ₊₁₎ = [I 0] + cᵢ dt ∂kᵢ (c = 1/2, 1/2, 1),
∂x⁺/∂(x, u) = [I 0] + dt/6 (∂k₁ + 2∂k₂ + 2∂k₃ + ∂k₄). Every function takes a leading batch
shape (numpy broadcasting), ``dt`` a float.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

__all__ = ["casadi_rk4_step", "rk4_step", "rk4_step_jacobian"]

_C = (0.5, 0.5, 1.0)
_W = (1.0, 2.0, 2.0, 1.0)


def _f(package: ModuleType, x: np.ndarray, u: np.ndarray, n: int, **params) -> np.ndarray:
    return np.concatenate([x[..., n:], package.forward_dynamics(
        np.ascontiguousarray(x[..., :n]), np.ascontiguousarray(x[..., n:]), u, **params)],
        axis=-1)


def rk4_step(package: ModuleType, x, u, dt: float, **params) -> np.ndarray:
    """x⁺ (batch + (2n,)) of one RK4 step of ``package``'s dynamics."""
    n = package.DOF
    x, u = np.asarray(x, float), np.asarray(u, float)
    total, z = np.zeros_like(x), x
    for i in range(4):
        k = _f(package, z, u, n, **params)
        total = total + _W[i] * k
        if i < 3:
            z = x + _C[i] * dt * k
    return x + dt / 6 * total


def rk4_step_jacobian(package: ModuleType, x, u, dt: float, **params):
    """(x⁺, ∂x⁺/∂x (2n × 2n), ∂x⁺/∂u (2n × n)) of one RK4 step, from four ``linearize``."""
    n = package.DOF
    x, u = np.asarray(x, float), np.asarray(u, float)
    eye = np.zeros((3 * n, 3 * n))[: 2 * n]
    eye[:, : 2 * n] = np.eye(2 * n)
    z, jz = x, np.broadcast_to(eye, (*x.shape[:-1], 2 * n, 3 * n))
    total, dtotal = np.zeros_like(x), np.zeros_like(jz)
    for i in range(4):
        q, qd = np.ascontiguousarray(z[..., :n]), np.ascontiguousarray(z[..., n:])
        k = np.concatenate([qd, package.forward_dynamics(q, qd, u, **params)], axis=-1)
        a, b = package.linearize(q, qd, u, **params)
        dk = a @ jz
        dk[..., 2 * n:] += b
        total, dtotal = total + _W[i] * k, dtotal + _W[i] * dk
        if i < 3:
            z, jz = x + _C[i] * dt * k, eye + _C[i] * dt * dk
    jac = eye + dt / 6 * dtotal
    return x + dt / 6 * total, jac[..., : 2 * n], jac[..., 2 * n:]


def casadi_rk4_step(forward_dynamics, n: int, p=None):
    """``casadi.Function`` (x, u, dt) -> x⁺ of one RK4 step, an MX graph of four calls of
    the package's serialized ``forward_dynamics`` Function (which carries the generated
    derivatives as its Jacobian, so CasADi's AD of this step evaluates them)."""
    import casadi

    x, u, dt = casadi.MX.sym("x", 2 * n), casadi.MX.sym("u", n), casadi.MX.sym("dt")
    extra = [p] if p else []

    def f(z):
        return casadi.vertcat(z[n:], forward_dynamics(z[:n], z[n:], u, *extra))

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    return casadi.Function("rk4_step", [x, u, dt], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                           ["x", "u", "dt"], ["x_next"])
