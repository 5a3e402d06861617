"""Compositions of a generated package's derivative functions, at run time (no generated code):
the linearization, one classical Runge-Kutta step and its Jacobian, and for CasADi the
``forward_dynamics`` Function with the generated derivatives as its Jacobian, the
linearization and the RK4 step as Functions.

With x = (q, q̇), u = τ held over the step, f(x, u) = (q̇, q̈(q, q̇, τ)):

    k₁ = f(x),  k₂ = f(x + dt/2 k₁),  k₃ = f(x + dt/2 k₂),  k₄ = f(x + dt k₃)
    x⁺ = x + dt/6 (k₁ + 2k₂ + 2k₃ + k₄)

and by the chain rule through the stages, with Aᵢ, Bᵢ = :func:`linearize` at stage i's state,
J₁ = [I 0], ∂kᵢ = Aᵢ Jᵢ + [0 Bᵢ], J₍ᵢ₊₁₎ = [I 0] + cᵢ dt ∂kᵢ (c = 1/2, 1/2, 1),
∂x⁺/∂(x, u) = [I 0] + dt/6 (∂k₁ + 2∂k₂ + 2∂k₃ + ∂k₄). Every function takes a leading batch
shape (numpy broadcasting), ``dt`` a float.

:func:`linearize`, :func:`rk4_step` and :func:`rk4_step_jacobian` call the package's
compiled ``linearize`` and ``rk4_step(_jacobian)`` (``kg_rk4.h``, the same composition in
C: panda's step Jacobian from Python 73 µs in numpy, 10 µs in C, 2026-12-15) when its
extension has them, the numpy composition (:func:`linearize_numpy`, :func:`rk4_step_numpy`,
:func:`rk4_step_jacobian_numpy`) otherwise. On a floating base, :func:`rk4_step_manifold`
steps on the configuration manifold, and :mod:`sim.rk4_manifold` (re-exported here) gives
its Jacobian and the linearization in q's tangent (:func:`linearize` of a floating
package is :func:`linearize_manifold`).
"""

from __future__ import annotations

import functools
from types import ModuleType

import numpy as np

from sim.rk4_manifold import linearize_manifold, rk4_step_manifold_jacobian

__all__ = ["casadi_linearize", "casadi_rk4_step", "linearize", "linearize_manifold",
           "linearize_numpy", "rk4_step", "rk4_step_jacobian", "rk4_step_jacobian_numpy",
           "rk4_step_manifold", "rk4_step_manifold_jacobian", "rk4_step_numpy", "rkmk4_step",
           "with_generated_jacobian"]

_C = (0.5, 0.5, 1.0)
_W = (1.0, 2.0, 2.0, 1.0)


def _f(package: ModuleType, x: np.ndarray, u: np.ndarray, n: int, **params) -> np.ndarray:
    return np.concatenate([x[..., n:], package.forward_dynamics(
        np.ascontiguousarray(x[..., :n]), np.ascontiguousarray(x[..., n:]), u, **params)],
        axis=-1)


def linearize(package: ModuleType, q, qd, tau, **params):
    """A = ∂f/∂x (2n × 2n), B = ∂f/∂u (2n × n) of ẋ = f(x, u) = (q̇, q̈(q, q̇, τ)):
    A = [[0, I], [∂q̈/∂q, ∂q̈/∂q̇]], B = [[0], [∂q̈/∂τ]] (compiled if it can); ``params``
    are the runtime parameters and ``out=(A, B)``. A floating base's package gets
    :func:`sim.rk4_manifold.linearize_manifold` (q's perturbation in its tangent)."""
    if _floating(package):
        return linearize_manifold(package, q, qd, tau, **params)
    fn = _compiled(package, "linearize")
    if fn is not None:
        return fn(q, qd, tau, **params)
    return linearize_numpy(package, q, qd, tau, **params)


def linearize_numpy(package: ModuleType, q, qd, tau, out=None, **params):
    """A, B as :func:`linearize`, composed in numpy of forward_dynamics_derivatives."""
    _vector_space(package)
    dq, dqd, dtau = package.forward_dynamics_derivatives(q, qd, tau, **params)
    n = dq.shape[-1]
    batch = dq.shape[:-2]
    top, zero = _blocks(n)   # [0 I] and 0 copied: fewer numpy calls than zeros + eye
    a, b = out if out is not None else (np.empty((*batch, 2 * n, 2 * n)),
                                        np.empty((*batch, 2 * n, n)))
    a[..., :n, :] = top
    a[..., n:, :n], a[..., n:, n:] = dq, dqd
    b[..., :n, :] = zero
    b[..., n:, :] = dtau
    return a, b


@functools.lru_cache(maxsize=16)
def _blocks(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Read-only [0 I] (n × 2n) and 0 (n × n), the top rows of A and B."""
    top = np.concatenate((np.zeros((n, n)), np.eye(n)), axis=1)
    zero = np.zeros((n, n))
    top.flags.writeable = zero.flags.writeable = False
    return top, zero


@functools.lru_cache(maxsize=64)
def _dt(dt: float) -> np.ndarray:
    """``dt`` as the read-only (1,) array the compiled step takes (cached: a new array
    costs a third of a compiled rk4_step's call overhead)."""
    a = np.array((dt,), dtype=float)
    a.flags.writeable = False
    return a


def _floating(package: ModuleType) -> bool:
    """Whether ``package`` is a floating base's (its manifest says so)."""
    manifest = getattr(getattr(package, "PACKAGE", None), "manifest", None)
    return manifest is not None and bool(manifest.floating)


def _vector_space(package: ModuleType) -> None:
    """Raise ValueError for a floating robot's package: x = (q, q̇) + dt ẋ is the vector
    space's step; the configuration manifold's are :func:`rk4_step_manifold` and
    :mod:`sim.rk4_manifold`."""
    if _floating(package):
        robot = package.PACKAGE.manifest.robot
        raise ValueError(f"{robot} has a floating base: linearize_numpy and rk4_step add in "
                         "q's vector space; use sim.rk4.rk4_step_manifold and "
                         "sim.rk4_manifold.rk4_step_manifold_jacobian / linearize_manifold")


def _compiled(package: ModuleType, name: str):
    """The compiled ``name`` of ``package``'s extension, or None (numpy backend, no RK4)."""
    return getattr(getattr(getattr(package, "PACKAGE", None), "c", None), name, None)


def rk4_step(package: ModuleType, x, u, dt: float, **params) -> np.ndarray:
    """x⁺ (batch + (2n,)) of one RK4 step of ``package``'s dynamics (compiled if it can)."""
    _vector_space(package)
    fn = _compiled(package, "rk4_step")
    if fn is not None:
        return fn(x, u, _dt(float(dt)), **params)
    return rk4_step_numpy(package, x, u, dt, **params)


def rk4_step_jacobian(package: ModuleType, x, u, dt: float, **params):
    """(x⁺, ∂x⁺/∂x (2n × 2n), ∂x⁺/∂u (2n × n)) of one RK4 step (compiled if it can)."""
    _vector_space(package)
    fn = _compiled(package, "rk4_step_jacobian")
    if fn is not None:
        return fn(x, u, _dt(float(dt)), **params)
    return rk4_step_jacobian_numpy(package, x, u, dt, **params)


def rk4_step_numpy(package: ModuleType, x, u, dt: float, **params) -> np.ndarray:
    """x⁺ (batch + (2n,)) of one RK4 step of ``package``'s dynamics, composed in numpy."""
    _vector_space(package)
    n = package.DOF
    x, u = np.asarray(x, float), np.asarray(u, float)
    total, z = np.zeros_like(x), x
    for i in range(4):
        k = _f(package, z, u, n, **params)
        total = total + _W[i] * k
        if i < 3:
            z = x + _C[i] * dt * k
    return x + dt / 6 * total


def rk4_step_manifold(package: ModuleType, q, v, u, dt: float, **params
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(q⁺, v⁺) of one fourth-order step on the configuration manifold (any package with
    ``integrate`` and ``integrate_jacobians``: a floating base's).

    Runge-Kutta-Munthe-Kaas: q(t) = q₀ ⊕ θ(t), and classical RK4 on (θ, v) from (0, v₀)
    with θ̇ = J(θ)⁻¹ v (J = ∂(q₀ ⊕ θ)/∂θ, the right Jacobian of exp6 on the base, 1 on
    the joints: ``integrate_jacobians``' second output) and v̇ = q̈(q₀ ⊕ θ, v, u): fourth
    order on the group, where adding the stages' velocities in q₀'s tangent is second.
    """
    u = np.asarray(u, float)
    return rkmk4_step(package, q, v,
                      lambda at, vel: package.forward_dynamics(at, vel, u, **params), dt)


def rkmk4_step(package: ModuleType, q, v, acceleration, dt: float, first=None
               ) -> tuple[np.ndarray, np.ndarray]:
    """(q⁺, v⁺) of one RKMK4 step (as :func:`rk4_step_manifold`) of v̇ = ``acceleration(q,
    v)``, any batch shape: the unconstrained q̈ of :func:`rk4_step_manifold`, or the
    contact-constrained one of :mod:`sim.contact_simulation`. ``first``, when given, is
    the acceleration at (q, v) itself (the first stage's; its call is saved)."""
    q, v = np.asarray(q, float), np.asarray(v, float)

    def rates(theta, vel, known=None):
        if known is not None:      # the first stage: θ = 0, at q itself, J = 1
            return vel, known
        at = package.integrate(q, theta)
        jac = package.integrate_jacobians(q, theta)[1]
        return np.linalg.solve(jac, vel[..., None])[..., 0], acceleration(at, vel)

    theta, vel = np.zeros_like(v), v
    total_t, total_v = np.zeros_like(v), np.zeros_like(v)
    for i in range(4):
        kt, kv = rates(theta, vel, first if i == 0 else None)
        total_t, total_v = total_t + _W[i] * kt, total_v + _W[i] * kv
        if i < 3:
            theta, vel = _C[i] * dt * kt, v + _C[i] * dt * kv
    return package.integrate(q, dt / 6 * total_t), v + dt / 6 * total_v


def rk4_step_jacobian_numpy(package: ModuleType, x, u, dt: float, **params):
    """(x⁺, ∂x⁺/∂x (2n × 2n), ∂x⁺/∂u (2n × n)) of one RK4 step, from four
    :func:`linearize_numpy`."""
    _vector_space(package)
    n = package.DOF
    x, u = np.asarray(x, float), np.asarray(u, float)
    eye = np.zeros((3 * n, 3 * n))[: 2 * n]
    eye[:, : 2 * n] = np.eye(2 * n)
    z, jz = x, np.broadcast_to(eye, (*x.shape[:-1], 2 * n, 3 * n))
    total, dtotal = np.zeros_like(x), np.zeros_like(jz)
    for i in range(4):
        q, qd = np.ascontiguousarray(z[..., :n]), np.ascontiguousarray(z[..., n:])
        k = np.concatenate([qd, package.forward_dynamics(q, qd, u, **params)], axis=-1)
        a, b = linearize_numpy(package, q, qd, u, **params)
        dk = a @ jz
        dk[..., 2 * n:] += b
        total, dtotal = total + _W[i] * k, dtotal + _W[i] * dk
        if i < 3:
            z, jz = x + _C[i] * dt * k, eye + _C[i] * dt * dk
    jac = eye + dt / 6 * dtotal
    return x + dt / 6 * total, jac[..., : 2 * n], jac[..., 2 * n:]


def with_generated_jacobian(functions: dict):
    """The package's ``forward_dynamics`` casadi.Function (of :meth:`casadi_functions`) as an
    MX Function whose Jacobian is ``forward_dynamics_derivatives``' (the option
    ``custom_jacobian``): CasADi's ``jacobian``, and so IPOPT through ``nlpsol``, evaluate
    the generated derivatives. The runtime parameters ``p`` (no generated block) get
    CasADi's AD of forward_dynamics."""
    import casadi

    primal, derivative = functions["forward_dynamics"], functions["forward_dynamics_derivatives"]
    blocks = {"q": 0, "qd": 1, "tau": 2}
    names = primal.name_in()
    inputs = [casadi.MX.sym(name, primal.size1_in(k)) for k, name in enumerate(names)]
    out_name = primal.name_out(0)
    nominal = casadi.MX.sym(f"out_{out_name}", primal.size1_out(0))
    given = derivative(*inputs)
    given = given if isinstance(given, (list, tuple)) else [given]
    jacobians = []
    for k, name in enumerate(names):
        if name in blocks:  # the m × width block, a matrix as the Functions return them
            jacobians.append(given[blocks[name]])
        else:
            jacobians.append(casadi.jacobian(primal(*inputs), inputs[k]))
    jac = casadi.Function(f"jac_{primal.name()}", [*inputs, nominal], jacobians,
                          [*names, f"out_{out_name}"], [f"jac_{out_name}_{n}" for n in names])
    return casadi.Function(primal.name(), inputs, [primal(*inputs)], names, [out_name],
                           {"custom_jacobian": jac, "jac_penalty": 0})


def casadi_linearize(functions: dict):
    """``casadi.Function`` (q, qd, tau[, p]) -> (A, B) of :func:`linearize`: an MX graph of
    one call of the package's ``forward_dynamics_derivatives`` casadi.Function (of
    :meth:`casadi_functions`), its n × n blocks beside [0 I] and 0."""
    import casadi

    derivative = functions["forward_dynamics_derivatives"]
    names = derivative.name_in()
    inputs = [casadi.MX.sym(name, derivative.size1_in(k)) for k, name in enumerate(names)]
    n = derivative.size1_in(0)
    dq, dqd, dtau = derivative(*inputs)
    zero = casadi.MX.zeros(n, n)
    a = casadi.vertcat(casadi.horzcat(zero, casadi.MX.eye(n)), casadi.horzcat(dq, dqd))
    return casadi.Function("linearize", inputs, [a, casadi.vertcat(zero, dtau)], names,
                           ["A", "B"])


def casadi_rk4_step(forward_dynamics, n: int, p=None):
    """``casadi.Function`` (x, u, dt) -> x⁺ of one RK4 step, an MX graph of four calls of
    ``forward_dynamics`` (give :func:`with_generated_jacobian`'s, and CasADi's AD of this
    step evaluates the generated derivatives; the plain one, and it differentiates the
    forward dynamics itself)."""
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
