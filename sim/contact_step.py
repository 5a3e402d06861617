"""One semi-implicit Euler step of a floating robot on its rigid contacts, for multiple
shooting: in numpy (the generated C) and for CasADi in three builds.

The configuration is a tangent offset δ from a fixed nominal q̄: q = q̄ ⊕ δ
(``integrate(q̄, δ)``, nv entries, no quaternion constraint). With x = (δ, v) (2 nv),
u = τ_joints (n; τ = [0₆; u], the base unactuated) and (q̈, λ) = ``contact_dynamics``:

    q  = q̄ ⊕ δ,        v⁺ = v + dt q̈(q, v, τ),
    q⁺ = q ⊕ dt v⁺,     δ⁺ = q⁺ ⊖ q̄ = ``difference(q̄, q⁺)``,

the step returns x⁺ = (δ⁺, v⁺) and λ (m), the contact forces on the robot in each
contact's frame at (q, v, τ). The contacts hold at the acceleration level (J q̈ = −J̇v):
the feet drift by the step's integration error (no Baumgarte term).

The CasADi builds evaluate the same step and differ in its Jacobian. Two compose it of
the generated ``contact_dynamics_derivatives`` (D = ∂q̈, L = ∂λ; ∂/∂q along q's tangent)
and ``integrate_jacobians`` (Q_q, Q_v = ∂(q ⊕ w)/∂(q, w)) by the chain rule

      ∂q/∂δ = A = Q_v(q̄, δ),       ∂δ⁺/∂q⁺ = B = Q_v(q̄, δ⁺)⁻¹,
      ∂v⁺/∂(δ, v, u) = dt [D_q A,  D_v,  D_τ[:, 6:]] + [0, 1, 0],
      ∂δ⁺/∂(δ, v, u) = B (Q_q(q, dt v⁺) [A, 0, 0] + dt Q_v(q, dt v⁺) ∂v⁺/∂(δ, v, u)),
      ∂λ/∂(δ, v, u)  = [L_q A,  L_v,  L_τ[:, 6:]]

(B: q⁺ = q̄ ⊕ δ⁺ moved along its tangent moves δ⁺ by Q_v⁻¹), and CasADi's AD never
differentiates the dynamics:

- :func:`casadi_steps_compiled`: K steps at once on the package's compiled C (batched
  calls in two casadi.Callbacks, values and Jacobian blocks, the chain rule in numpy:
  :func:`step_jacobian_numpy`), for an NLP whose constraint Jacobian is assembled from
  the blocks;
- :func:`casadi_step_generated`: one step, an MX Function of the package's serialized
  CasADi Functions whose ``custom_jacobian`` is the chain rule on the serialized
  derivative Functions (evaluated by CasADi's virtual machine).

The third, :func:`casadi_step_ad`, is the same step in SX on the SX of
``contact_dynamics``, ``integrate`` and ``difference``, differentiated by CasADi's AD (no
generated derivatives). :func:`step_jacobians` evaluates all three and central
differences at one point.
"""

from __future__ import annotations

from types import ModuleType

import casadi
import numpy as np

__all__ = ["casadi_step_ad", "casadi_step_generated", "casadi_steps_compiled",
           "step_jacobian_numpy", "step_jacobians", "step_numpy", "steps_numpy"]


def step_numpy(package: ModuleType, q: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float,
               **params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q⁺, v⁺, λ) of one step from the configuration q itself (any batch shape), by the
    package's compiled functions; q⁺ = q ⊕ dt v⁺ (the module's step before δ⁺)."""
    q, v, u = (np.asarray(a, dtype=float) for a in (q, v, u))
    tau = np.concatenate([np.zeros((*u.shape[:-1], 6)), u], axis=-1)
    qdd, lam = package.contact_dynamics(q, v, tau, **params)
    v_next = v + dt * np.asarray(qdd)
    return np.asarray(package.integrate(q, dt * v_next)), v_next, np.asarray(lam)


def _sizes(functions: dict) -> tuple[int, int, int]:
    """(nq, nv, m) of the package's contact_dynamics Function."""
    dynamics = functions["contact_dynamics"]
    return dynamics.size1_in(0), dynamics.size1_in(1), dynamics.size1_out(1)


def _forward(functions: dict, q_nominal, dt: float, p, x, u):
    """(q, x⁺, λ) of the module's step on symbols x, u (SX or MX), the package's Functions
    called on them."""
    _, nv, _ = _sizes(functions)
    integrate, difference = functions["integrate"], functions["difference"]
    q = integrate(q_nominal, x[:nv])
    tau = casadi.vertcat(casadi.DM.zeros(6), u)
    qdd, lam = functions["contact_dynamics"](q, x[nv:], tau, p)
    v_next = x[nv:] + dt * qdd
    delta_next = difference(q_nominal, integrate(q, dt * v_next))
    return q, casadi.vertcat(delta_next, v_next), lam


def _checked(functions: dict, q_nominal, dt: float, p):
    """q̄ and p as DM, after checking their sizes and dt."""
    nq = _sizes(functions)[0]
    q_nominal = np.asarray(q_nominal, dtype=float).reshape(-1)
    if q_nominal.shape != (nq,):
        raise ValueError(f"q_nominal must have {nq} entries, got {q_nominal.shape[0]}")
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be positive and finite, got {dt}")
    n_params = functions["contact_dynamics"].size1_in(3)
    p = np.asarray(p, dtype=float).reshape(-1)
    if p.shape != (n_params,):
        raise ValueError(f"p must have {n_params} entries (the package's runtime "
                         f"parameters), got {p.shape[0]}")
    return casadi.DM(q_nominal), casadi.DM(p)


def casadi_step_ad(functions: dict, q_nominal, dt: float, p) -> casadi.Function:
    """``step(x, u) -> (x_next, lam)`` in SX (CasADi's AD gives its Jacobian).

    Parameters
    ----------
    functions : dict
        The package's ``casadi_functions`` (contact_dynamics, integrate, difference).
    q_nominal : (nq,)
        q̄, the configuration δ is measured from.
    dt : float
        The step [s].
    p : (n_params,)
        The package's runtime parameters (solo12: [g]).
    """
    q_nominal, p = _checked(functions, q_nominal, dt, p)
    _, nv, _ = _sizes(functions)
    x, u = casadi.SX.sym("x", 2 * nv), casadi.SX.sym("u", nv - 6)
    _, x_next, lam = _forward(functions, q_nominal, dt, p, x, u)
    return casadi.Function("contact_step_ad", [x, u], [x_next, lam], ["x", "u"],
                           ["x_next", "lam"])


def casadi_step_generated(functions: dict, q_nominal, dt: float, p) -> casadi.Function:
    """``step(x, u) -> (x_next, lam)``, an MX Function whose Jacobian is composed of the
    generated derivatives (see the module); arguments as :func:`casadi_step_ad`."""
    q_nominal, p = _checked(functions, q_nominal, dt, p)
    _, nv, m = _sizes(functions)
    x, u = casadi.MX.sym("x", 2 * nv), casadi.MX.sym("u", nv - 6)
    _, x_next, lam = _forward(functions, q_nominal, dt, p, x, u)
    out_x, out_lam = casadi.MX.sym("out_x_next", 2 * nv), casadi.MX.sym("out_lam", m)
    jacobian = _step_jacobian(functions, q_nominal, dt, p, x, u, out_x)
    jac = casadi.Function("jac_contact_step", [x, u, out_x, out_lam], jacobian,
                          ["x", "u", "out_x_next", "out_lam"],
                          ["jac_x_next_x", "jac_x_next_u", "jac_lam_x", "jac_lam_u"])
    return casadi.Function("contact_step", [x, u], [x_next, lam], ["x", "u"],
                           ["x_next", "lam"], {"custom_jacobian": jac, "jac_penalty": 0})


def _step_jacobian(functions: dict, q_nominal, dt: float, p, x, u, out_x) -> list:
    """[∂x⁺/∂x, ∂x⁺/∂u, ∂λ/∂x, ∂λ/∂u] (MX) of the module's chain rule, at the nominal
    output ``out_x`` = (δ⁺, v⁺) (not recomputed)."""
    _, nv, _ = _sizes(functions)
    jacobians = functions["integrate_jacobians"]
    delta, v = x[:nv], x[nv:]
    delta_next, v_next = out_x[:nv], out_x[nv:]
    q = functions["integrate"](q_nominal, delta)
    tau = casadi.vertcat(casadi.DM.zeros(6), u)
    d_q, d_v, d_tau, l_q, l_v, l_tau = functions["contact_dynamics_derivatives"](q, v, tau, p)
    a = jacobians(q_nominal, delta)[1]                           # ∂q/∂δ
    q_q, q_w = jacobians(q, dt * v_next)                         # ∂(q ⊕ w)/∂q, /∂w
    b_inverse = jacobians(q_nominal, delta_next)[1]              # ∂q⁺/∂δ⁺
    eye = casadi.DM.eye(nv)
    dv_dx = casadi.horzcat(dt * casadi.mtimes(d_q, a), eye + dt * d_v)
    dv_du = dt * d_tau[:, 6:]
    dq_dx = casadi.horzcat(casadi.mtimes(q_q, a), casadi.MX.zeros(nv, nv)) + dt * casadi.mtimes(
        q_w, dv_dx)
    dq_du = dt * casadi.mtimes(q_w, dv_du)
    dd = casadi.solve(b_inverse, casadi.horzcat(dq_dx, dq_du))   # B [·]
    return [casadi.vertcat(dd[:, :2 * nv], dv_dx), casadi.vertcat(dd[:, 2 * nv:], dv_du),
            casadi.horzcat(casadi.mtimes(l_q, a), l_v), l_tau[:, 6:]]


def step_jacobian_numpy(package: ModuleType, q_nominal: np.ndarray, x: np.ndarray,
                        u: np.ndarray, x_next: np.ndarray, dt: float, **params
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(∂x⁺/∂x, ∂x⁺/∂u, ∂λ/∂x, ∂λ/∂u) of the module's step at (x, u) with its output
    x⁺ = ``x_next``, by the module's chain rule on the package's compiled
    ``contact_dynamics_derivatives`` and ``integrate_jacobians``; x, u, x_next may carry
    one leading batch axis (K, ·), and so do the results."""
    nv = q_nominal.shape[0] - 1
    delta, v = np.ascontiguousarray(x[..., :nv]), np.ascontiguousarray(x[..., nv:])
    nominal = np.broadcast_to(q_nominal, (*x.shape[:-1], nv + 1))
    q = np.asarray(package.integrate(nominal, delta))
    tau = np.concatenate([np.zeros((*u.shape[:-1], 6)), u], axis=-1)
    d_q, d_v, d_tau, l_q, l_v, l_tau = package.contact_dynamics_derivatives(q, v, tau,
                                                                              **params)
    a = package.integrate_jacobians(nominal, delta)[1]
    q_q, q_w = package.integrate_jacobians(q, np.ascontiguousarray(dt * x_next[..., nv:]))
    b_inverse = package.integrate_jacobians(nominal, np.ascontiguousarray(x_next[..., :nv]))[1]
    dv_dx = np.concatenate([dt * (d_q @ a), np.eye(nv) + dt * d_v], axis=-1)
    dv_du = dt * d_tau[..., 6:]
    dq_dx = dt * (q_w @ dv_dx)
    dq_dx[..., :nv] += q_q @ a
    dd = np.linalg.solve(b_inverse, np.concatenate([dq_dx, dt * (q_w @ dv_du)], axis=-1))
    return (np.concatenate([dd[..., :2 * nv], dv_dx], axis=-2),
            np.concatenate([dd[..., 2 * nv:], dv_du], axis=-2),
            np.concatenate([l_q @ a, l_v], axis=-1), l_tau[..., 6:])


def steps_numpy(package: ModuleType, q_nominal: np.ndarray, x: np.ndarray, u: np.ndarray,
                dt: float, **params) -> tuple[np.ndarray, np.ndarray]:
    """(x⁺, λ) of the module's step on the tangent offset, (K, 2 nv) and (K, m) for
    x (K, 2 nv), u (K, n), by the package's compiled functions (one batched call each)."""
    nv = q_nominal.shape[0] - 1
    nominal = np.broadcast_to(q_nominal, (*x.shape[:-1], nv + 1))
    q = np.asarray(package.integrate(nominal, np.ascontiguousarray(x[..., :nv])))
    q_next, v_next, lam = step_numpy(package, q, np.ascontiguousarray(x[..., nv:]), u, dt,
                                     **params)
    delta_next = np.asarray(package.difference(nominal, q_next))
    return np.concatenate([delta_next, v_next], axis=-1), lam


class _BatchCallback(casadi.Callback):
    """A casadi.Callback of K steps at once on the package's compiled C: inputs X (2nv × K)
    and U (n × K), column k one interval's; no derivatives of its own."""

    def __init__(self, name: str, package: ModuleType, q_nominal: np.ndarray, dt: float,
                 params: dict, intervals: int, outputs: tuple[tuple[int, int], ...],
                 jacobians: _BatchCallback | None = None):
        casadi.Callback.__init__(self)
        self.jacobians = jacobians        # before construct: CasADi asks has_jacobian there
        self.package, self.q_nominal, self.dt, self.params = package, q_nominal, dt, params
        self.nv, self.intervals, self.outputs = q_nominal.shape[0] - 1, intervals, outputs
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return len(self.outputs)

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense((2 * self.nv, self.nv - 6)[i], self.intervals)

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(*self.outputs[i])

    def states(self, arg) -> tuple[np.ndarray, np.ndarray]:
        """x (K, 2nv) and u (K, n) of the inputs."""
        return np.ascontiguousarray(arg[0].full().T), np.ascontiguousarray(arg[1].full().T)


class _CompiledSteps(_BatchCallback):
    """(X, U) -> X⁺ (2nv × K) of :func:`steps_numpy`; its Jacobian (block diagonal) from
    ``jacobians``, a :class:`_CompiledStepJacobians`."""

    jacobian_function: casadi.Function | None = None

    def eval(self, arg):
        x, u = self.states(arg)
        return [steps_numpy(self.package, self.q_nominal, x, u, self.dt, **self.params)[0].T]

    def has_jacobian(self):
        return self.jacobians is not None

    def get_jacobian(self, name, inames, onames, opts):
        rows, n, k = 2 * self.nv, self.nv - 6, self.intervals
        x, u = casadi.MX.sym(inames[0], rows, k), casadi.MX.sym(inames[1], n, k)
        nominal = casadi.MX.sym(inames[2], rows, k)
        d_x, d_u = self.jacobians(x, u)
        blocks_x = [d_x[:, rows * i:rows * (i + 1)] for i in range(k)]
        blocks_u = [d_u[:, n * i:n * (i + 1)] for i in range(k)]
        self.jacobian_function = casadi.Function(
            name, [x, u, nominal], [casadi.diagcat(*blocks_x), casadi.diagcat(*blocks_u)],
            inames, onames, opts)
        return self.jacobian_function


class _CompiledStepJacobians(_BatchCallback):
    """(X, U) -> [∂x⁺/∂x_k]_k (2nv × 2nv K), [∂x⁺/∂u_k]_k (2nv × n K), the blocks side by
    side, of :func:`step_jacobian_numpy`."""

    def eval(self, arg):
        x, u = self.states(arg)
        x_next = steps_numpy(self.package, self.q_nominal, x, u, self.dt, **self.params)[0]
        d_x, d_u = step_jacobian_numpy(self.package, self.q_nominal, x, u, x_next, self.dt,
                                       **self.params)[:2]
        rows = 2 * self.nv
        return [np.moveaxis(d_x, 0, 1).reshape(rows, -1),
                np.moveaxis(d_u, 0, 1).reshape(rows, -1)]


def casadi_steps_compiled(package: ModuleType, q_nominal, dt: float, intervals: int,
                          **params) -> tuple[casadi.Function, casadi.Function]:
    """(steps, jacobians): two casadi.Callbacks evaluating K = ``intervals`` steps at once
    on the package's compiled C (batched calls), for an NLP whose constraint Jacobian is
    assembled from the blocks (``nlpsol``'s ``jac_g`` option):

    - ``steps(X, U) -> X_next``, X (2nv × K), U (n × K), X_next (2nv × K);
    - ``jacobians(X, U) -> (DX, DU)``, DX (2nv × 2nv K) and DU (2nv × n K), block k the
      step's ∂x⁺/∂x and ∂x⁺/∂u at column k (the module's chain rule); ``steps``' own
      Jacobian (CasADi's ``jacobian``, AD through it) is these blocks on the diagonal.

    ``params`` are the package's runtime parameters by name (solo12: ``g``). Keep both
    objects alive while CasADi uses them.
    """
    functions = package.PACKAGE.casadi_functions
    nq, nv, _ = _sizes(functions)
    q_nominal = np.asarray(q_nominal, dtype=float).reshape(-1)
    if q_nominal.shape != (nq,):
        raise ValueError(f"q_nominal must have {nq} entries, got {q_nominal.shape[0]}")
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be positive and finite, got {dt}")
    if not (isinstance(intervals, int) and intervals >= 1):
        raise ValueError(f"intervals must be a positive integer, got {intervals!r}")
    rows, n = 2 * nv, nv - 6
    jacobians = _CompiledStepJacobians("contact_step_jacobians_c", package, q_nominal,
                                       float(dt), params, intervals,
                                       ((rows, rows * intervals), (rows, n * intervals)))
    steps = _CompiledSteps("contact_steps_c", package, q_nominal, float(dt), params,
                           intervals, ((rows, intervals),), jacobians)
    return steps, jacobians


def step_jacobians(package: ModuleType, q_nominal, dt: float, x: np.ndarray, u: np.ndarray
                   ) -> dict[str, np.ndarray]:
    """The step's Jacobian [∂x⁺/∂x  ∂x⁺/∂u] (2nv × (2nv + n)) at (x, u) by each build, to
    compare them: ``"generated-c"`` (:func:`casadi_steps_compiled`' blocks),
    ``"generated-casadi"`` (:func:`casadi_step_generated`), ``"casadi-ad"``
    (:func:`casadi_step_ad`, CasADi's AD) and ``"central-differences"`` (of the compiled
    :func:`steps_numpy`, step 1e-6)."""
    functions = package.PACKAGE.casadi_functions
    params = list(package.PACKAGE.manifest.param_defaults)
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    nv2 = x.shape[0]
    out = {}
    _, jacobians = casadi_steps_compiled(package, q_nominal, dt, 1)
    out["generated-c"] = np.hstack([j.full() for j in jacobians(x, u)])
    for name, make in (("generated-casadi", casadi_step_generated), ("casadi-ad", casadi_step_ad)):
        step = make(functions, q_nominal, dt, params)
        xs, us = casadi.MX.sym("x", nv2), casadi.MX.sym("u", u.shape[0])
        jac = casadi.jacobian(step(xs, us)[0], casadi.vertcat(xs, us))
        out[name] = casadi.Function("step_jacobian", [xs, us], [jac])(x, u).full()
    z, h = np.concatenate([x, u]), 1e-6
    nominal = np.asarray(q_nominal, dtype=float)
    columns = []
    for i in range(z.shape[0]):
        plus, minus = z.copy(), z.copy()
        plus[i] += h
        minus[i] -= h
        pair = steps_numpy(package, nominal, np.stack([plus[:nv2], minus[:nv2]]),
                           np.stack([plus[nv2:], minus[nv2:]]), dt)[0]
        columns.append((pair[0] - pair[1]) / (2 * h))
    out["central-differences"] = np.stack(columns, axis=1)
    return out
