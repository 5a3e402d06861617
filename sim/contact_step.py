"""One semi-implicit Euler step of a floating robot on its rigid contacts, for multiple
shooting: in numpy (the generated C) and as a ``casadi.Function`` in two builds.

The configuration is a tangent offset δ from a fixed nominal q̄: q = q̄ ⊕ δ
(``integrate(q̄, δ)``, nv entries, no quaternion constraint). With x = (δ, v) (2 nv),
u = τ_joints (n; τ = [0₆; u], the base unactuated) and (q̈, λ) = ``contact_dynamics``:

    q  = q̄ ⊕ δ,        v⁺ = v + dt q̈(q, v, τ),
    q⁺ = q ⊕ dt v⁺,     δ⁺ = q⁺ ⊖ q̄ = ``difference(q̄, q⁺)``,

the step returns x⁺ = (δ⁺, v⁺) and λ (m), the contact forces on the robot in each
contact's frame at (q, v, τ). The contacts hold at the acceleration level (J q̈ = −J̇v):
the feet drift by the step's integration error (no Baumgarte term).

The two CasADi builds evaluate the same expressions and differ in their Jacobian:

- :func:`casadi_step_generated`: an MX Function of the package's serialized Functions
  whose ``custom_jacobian`` is composed of the generated ``contact_dynamics_derivatives``
  (∂/∂q along q's tangent) and ``integrate_jacobians`` (Q_q, Q_v = ∂(q ⊕ w)/∂(q, w)):

      ∂q/∂δ = A = Q_v(q̄, δ),       ∂δ⁺/∂q⁺ = B = Q_v(q̄, δ⁺)⁻¹,
      ∂v⁺/∂(δ, v, u) = dt [D_q A,  D_v,  D_τ[:, 6:]] + [0, 1, 0],
      ∂δ⁺/∂(δ, v, u) = B (Q_q(q, dt v⁺) [A, 0, 0] + dt Q_v(q, dt v⁺) ∂v⁺/∂(δ, v, u)),
      ∂λ/∂(δ, v, u)  = [L_q A,  L_v,  L_τ[:, 6:]];

  (B: q⁺ = q̄ ⊕ δ⁺ moved along its tangent moves δ⁺ by Q_v⁻¹; CasADi's AD never
  differentiates the dynamics);
- :func:`casadi_step_ad`: the same step in SX on the SX of ``contact_dynamics``,
  ``integrate`` and ``difference``, differentiated by CasADi's AD.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

__all__ = ["casadi_step_ad", "casadi_step_generated", "step_numpy"]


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
    import casadi

    nq, nv, _ = _sizes(functions)
    integrate, difference = functions["integrate"], functions["difference"]
    q = integrate(q_nominal, x[:nv])
    tau = casadi.vertcat(casadi.DM.zeros(6), u)
    qdd, lam = functions["contact_dynamics"](q, x[nv:], tau, p)
    v_next = x[nv:] + dt * qdd
    delta_next = difference(q_nominal, integrate(q, dt * v_next))
    return q, casadi.vertcat(delta_next, v_next), lam


def _checked(functions: dict, q_nominal, dt: float, p):
    """q̄ and p as DM, after checking their sizes and dt."""
    import casadi

    nq, nv, _ = _sizes(functions)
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


def casadi_step_ad(functions: dict, q_nominal, dt: float, p) -> "casadi.Function":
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
    import casadi

    q_nominal, p = _checked(functions, q_nominal, dt, p)
    _, nv, _ = _sizes(functions)
    x, u = casadi.SX.sym("x", 2 * nv), casadi.SX.sym("u", nv - 6)
    _, x_next, lam = _forward(functions, q_nominal, dt, p, x, u)
    return casadi.Function("contact_step_ad", [x, u], [x_next, lam], ["x", "u"],
                           ["x_next", "lam"])


def casadi_step_generated(functions: dict, q_nominal, dt: float, p) -> "casadi.Function":
    """``step(x, u) -> (x_next, lam)``, an MX Function whose Jacobian is composed of the
    generated derivatives (see the module); arguments as :func:`casadi_step_ad`."""
    import casadi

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
    import casadi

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
