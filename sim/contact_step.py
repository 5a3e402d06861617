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

from sim.contact_set import ContactSet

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


def _forward(functions: dict, frames: tuple[str, ...], q_nominal, dt: float, p, x, u):
    """(q, x⁺, f) of the module's step on symbols x, u (SX or MX), the package's Functions
    called on them; f the contact forces in world axes."""
    _, nv, _ = _sizes(functions)
    integrate, difference = functions["integrate"], functions["difference"]
    q = integrate(q_nominal, x[:nv])
    tau = casadi.vertcat(casadi.DM.zeros(6), u)
    qdd, lam = functions["contact_dynamics"](q, x[nv:], tau, p)
    v_next = x[nv:] + dt * qdd
    delta_next = difference(q_nominal, integrate(q, dt * v_next))
    forces = casadi.vertcat(*(casadi.mtimes(functions[f"forward_kinematics_{frame}"](q)[:3, :3],
                                            lam[3 * i:3 * i + 3])
                              for i, frame in enumerate(frames)))
    return q, casadi.vertcat(delta_next, v_next), forces


def _frames(functions: dict, frames) -> tuple[str, ...]:
    """The point contacts' frames, checked against contact_dynamics' λ rows."""
    frames = tuple(frames)
    m = _sizes(functions)[2]
    if 3 * len(frames) != m:
        raise ValueError(f"the step takes point contacts only: {len(frames)} frames give "
                         f"{3 * len(frames)} force rows, contact_dynamics has {m}")
    missing = [f for f in frames if f"forward_kinematics_{f}" not in functions]
    if missing:
        raise ValueError(f"no forward_kinematics_<frame> for {', '.join(missing)}")
    return frames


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


def casadi_step_ad(functions: dict, frames, q_nominal, dt: float, p) -> casadi.Function:
    """``step(x, u) -> (x_next, forces)`` in SX (CasADi's AD gives its Jacobian); forces
    (3k) are the point contacts' forces on the robot in world axes, R_i λ_i (R_i the
    frame's rotation, λ_i its rows of λ).

    Parameters
    ----------
    functions : dict
        The package's ``casadi_functions`` (contact_dynamics, integrate, difference,
        forward_kinematics_<frame>).
    frames : sequence of str
        The contact frames in λ's order (``ContactSet.frames``), all point contacts.
    q_nominal : (nq,)
        q̄, the configuration δ is measured from.
    dt : float
        The step [s].
    p : (n_params,)
        The package's runtime parameters (solo12: [g]).
    """
    q_nominal, p = _checked(functions, q_nominal, dt, p)
    frames = _frames(functions, frames)
    _, nv, _ = _sizes(functions)
    x, u = casadi.SX.sym("x", 2 * nv), casadi.SX.sym("u", nv - 6)
    _, x_next, forces = _forward(functions, frames, q_nominal, dt, p, x, u)
    return casadi.Function("contact_step_ad", [x, u], [x_next, forces], ["x", "u"],
                           ["x_next", "forces"])


def casadi_step_generated(functions: dict, frames, q_nominal, dt: float, p
                          ) -> casadi.Function:
    """``step(x, u) -> (x_next, forces)``, an MX Function whose Jacobian is composed of the
    generated derivatives (see the module); arguments as :func:`casadi_step_ad`."""
    q_nominal, p = _checked(functions, q_nominal, dt, p)
    frames = _frames(functions, frames)
    _, nv, m = _sizes(functions)
    x, u = casadi.MX.sym("x", 2 * nv), casadi.MX.sym("u", nv - 6)
    _, x_next, forces = _forward(functions, frames, q_nominal, dt, p, x, u)
    out_x, out_f = casadi.MX.sym("out_x_next", 2 * nv), casadi.MX.sym("out_forces", m)
    jacobian = _step_jacobian(functions, frames, q_nominal, dt, p, x, u, out_x, out_f)
    jac = casadi.Function("jac_contact_step", [x, u, out_x, out_f], jacobian,
                          ["x", "u", "out_x_next", "out_forces"],
                          ["jac_x_next_x", "jac_x_next_u", "jac_forces_x", "jac_forces_u"])
    return casadi.Function("contact_step", [x, u], [x_next, forces], ["x", "u"],
                           ["x_next", "forces"], {"custom_jacobian": jac, "jac_penalty": 0})


def _step_jacobian(functions: dict, frames: tuple[str, ...], q_nominal, dt: float, p, x, u,
                   out_x, out_f) -> list:
    """[∂x⁺/∂x, ∂x⁺/∂u, ∂f/∂x, ∂f/∂u] (MX) of the module's chain rule, at the nominal
    outputs ``out_x`` = (δ⁺, v⁺) and ``out_f`` (not recomputed)."""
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
    lam_x, lam_u = casadi.horzcat(casadi.mtimes(l_q, a), l_v), l_tau[:, 6:]
    f_x, f_u = [], []
    for i, frame in enumerate(frames):                           # f = R λ: R dλ − [f]× ω
        rows = slice(3 * i, 3 * i + 3)
        rotation = functions[f"forward_kinematics_{frame}"](q)[:3, :3]
        spin = casadi.mtimes(functions[f"jacobian_world_{frame}"](q)[:3, :], a)
        turn = casadi.horzcat(-casadi.mtimes(casadi.skew(out_f[rows]), spin),
                              casadi.MX.zeros(3, nv))
        f_x.append(casadi.mtimes(rotation, lam_x[rows, :]) + turn)
        f_u.append(casadi.mtimes(rotation, lam_u[rows, :]))
    return [casadi.vertcat(dd[:, :2 * nv], dv_dx), casadi.vertcat(dd[:, 2 * nv:], dv_du),
            casadi.vertcat(*f_x), casadi.vertcat(*f_u)]


def step_jacobian_numpy(package: ModuleType, frames: tuple[str, ...], q_nominal: np.ndarray,
                        x: np.ndarray, u: np.ndarray, x_next: np.ndarray, forces: np.ndarray,
                        dt: float, **params
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(∂x⁺/∂x, ∂x⁺/∂u, ∂f/∂x, ∂f/∂u) of the module's step at (x, u) with its outputs
    x⁺ = ``x_next`` and f = ``forces`` (world axes), by the module's chain rule on the
    package's compiled ``contact_dynamics_derivatives``, ``integrate_jacobians``,
    ``forward_kinematics_<frame>`` and ``jacobian_world_<frame>``; x, u, x_next, forces
    may carry one leading batch axis (K, ·), and so do the results."""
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
    lam_x, lam_u = np.concatenate([l_q @ a, l_v], axis=-1), l_tau[..., 6:]
    f_x, f_u = np.empty_like(lam_x), np.empty_like(lam_u)
    for i, frame in enumerate(frames):                           # f = R λ: R dλ − [f]× ω
        rows = slice(3 * i, 3 * i + 3)
        rotation = np.asarray(getattr(package, f"forward_kinematics_{frame}")(q))[..., :3, :3]
        spin = np.asarray(getattr(package, f"jacobian_world_{frame}")(q))[..., :3, :] @ a
        f_x[..., rows, :] = rotation @ lam_x[..., rows, :]
        f_x[..., rows, :nv] -= _skew(forces[..., rows]) @ spin
        f_u[..., rows, :] = rotation @ lam_u[..., rows, :]
    return (np.concatenate([dd[..., :2 * nv], dv_dx], axis=-2),
            np.concatenate([dd[..., 2 * nv:], dv_du], axis=-2), f_x, f_u)


def _skew(f: np.ndarray) -> np.ndarray:
    """[f]× (…, 3, 3) of f (…, 3)."""
    out = np.zeros((*f.shape, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -f[..., 2], f[..., 1], -f[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = f[..., 2], -f[..., 1], f[..., 0]
    return out


def steps_numpy(package: ModuleType, frames: tuple[str, ...], q_nominal: np.ndarray,
                x: np.ndarray, u: np.ndarray, dt: float, **params
                ) -> tuple[np.ndarray, np.ndarray]:
    """(x⁺, f) of the module's step on the tangent offset, (K, 2 nv) and (K, 3k) for
    x (K, 2 nv), u (K, n), f the point contacts' forces in world axes (R_i λ_i), by the
    package's compiled functions (one batched call each)."""
    nv = q_nominal.shape[0] - 1
    nominal = np.broadcast_to(q_nominal, (*x.shape[:-1], nv + 1))
    q = np.asarray(package.integrate(nominal, np.ascontiguousarray(x[..., :nv])))
    q_next, v_next, lam = step_numpy(package, q, np.ascontiguousarray(x[..., nv:]), u, dt,
                                     **params)
    delta_next = np.asarray(package.difference(nominal, q_next))
    feet = ContactSet(package, tuple(frames), ("point",) * len(frames))
    forces = feet.world_forces(q, lam).reshape(np.shape(lam))
    return np.concatenate([delta_next, v_next], axis=-1), forces


class _BatchCallback(casadi.Callback):
    """A casadi.Callback of K steps at once on the package's compiled C: inputs X (2nv × K)
    and U (n × K), column k one interval's."""

    def __init__(self, name: str, package: ModuleType, frames: tuple[str, ...],
                 q_nominal: np.ndarray, dt: float, params: dict, intervals: int,
                 outputs: tuple[tuple[int, int], ...], jacobians: _BatchCallback | None = None):
        casadi.Callback.__init__(self)
        self.jacobians = jacobians        # before construct: CasADi asks has_jacobian there
        self.package, self.frames, self.q_nominal = package, frames, q_nominal
        self.dt, self.params = dt, params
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

    def steps(self, arg) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """x (K, 2nv), u (K, n) of the inputs and the steps' x⁺ (K, 2nv), f (K, m)."""
        x, u = np.ascontiguousarray(arg[0].full().T), np.ascontiguousarray(arg[1].full().T)
        return (x, u, *steps_numpy(self.package, self.frames, self.q_nominal, x, u, self.dt,
                                   **self.params))


class _CompiledSteps(_BatchCallback):
    """(X, U) -> (X⁺ (2nv × K), F (m × K)) of :func:`steps_numpy`; its Jacobian (block
    diagonal) from ``jacobians``, a :class:`_CompiledStepJacobians`."""

    jacobian_function: casadi.Function | None = None

    def eval(self, arg):
        return [a.T for a in self.steps(arg)[2:]]

    def has_jacobian(self):
        return self.jacobians is not None

    def get_jacobian(self, name, inames, onames, opts):
        rows, n, k = 2 * self.nv, self.nv - 6, self.intervals
        m = self.outputs[1][0]
        x, u = casadi.MX.sym(inames[0], rows, k), casadi.MX.sym(inames[1], n, k)
        nominal = [casadi.MX.sym(inames[2], rows, k), casadi.MX.sym(inames[3], m, k)]
        blocks = self.jacobians(x, u)
        widths = (rows, n, rows, n)
        jacobian = [casadi.diagcat(*(b[:, w * i:w * (i + 1)] for i in range(k)))
                    for b, w in zip(blocks, widths, strict=True)]
        self.jacobian_function = casadi.Function(name, [x, u, *nominal], jacobian, inames,
                                                 onames, opts)
        return self.jacobian_function


class _CompiledStepJacobians(_BatchCallback):
    """(X, U) -> [∂x⁺/∂x_k]_k (2nv × 2nv K), [∂x⁺/∂u_k]_k (2nv × n K), [∂f/∂x_k]_k
    (m × 2nv K), [∂f/∂u_k]_k (m × n K), the blocks side by side, of
    :func:`step_jacobian_numpy`."""

    def eval(self, arg):
        x, u, x_next, forces = self.steps(arg)
        blocks = step_jacobian_numpy(self.package, self.frames, self.q_nominal, x, u, x_next,
                                     forces, self.dt, **self.params)
        return [np.moveaxis(b, 0, 1).reshape(b.shape[1], -1) for b in blocks]


def casadi_steps_compiled(package: ModuleType, frames, q_nominal, dt: float, intervals: int,
                          **params) -> tuple[casadi.Function, casadi.Function]:
    """(steps, jacobians): two casadi.Callbacks evaluating K = ``intervals`` steps at once
    on the package's compiled C (batched calls), for an NLP whose constraint Jacobian is
    assembled from the blocks (``nlpsol``'s ``jac_g`` option):

    - ``steps(X, U) -> (X_next, F)``, X (2nv × K), U (n × K), X_next (2nv × K), F (m × K)
      the contact forces in world axes (as :func:`casadi_step_ad`'s);
    - ``jacobians(X, U) -> (DX, DU, FX, FU)``, DX (2nv × 2nv K), DU (2nv × n K),
      FX (m × 2nv K), FU (m × n K), block k the step's ∂x⁺/∂x, ∂x⁺/∂u, ∂f/∂x, ∂f/∂u at
      column k (the module's chain rule); ``steps``' own Jacobian (CasADi's ``jacobian``,
      AD through it) is these blocks on the diagonal.

    ``frames`` are the point contacts in λ's order, ``params`` the package's runtime
    parameters by name (solo12: ``g``). Keep both objects alive while CasADi uses them.
    """
    functions = package.PACKAGE.casadi_functions
    nq, nv, m = _sizes(functions)
    frames = _frames(functions, frames)
    q_nominal = np.asarray(q_nominal, dtype=float).reshape(-1)
    if q_nominal.shape != (nq,):
        raise ValueError(f"q_nominal must have {nq} entries, got {q_nominal.shape[0]}")
    if not (dt > 0 and np.isfinite(dt)):
        raise ValueError(f"dt must be positive and finite, got {dt}")
    if not (isinstance(intervals, int) and intervals >= 1):
        raise ValueError(f"intervals must be a positive integer, got {intervals!r}")
    rows, n, k = 2 * nv, nv - 6, intervals
    common = (package, frames, q_nominal, float(dt), params, k)
    jacobians = _CompiledStepJacobians("contact_step_jacobians_c", *common,
                                       ((rows, rows * k), (rows, n * k), (m, rows * k),
                                        (m, n * k)))
    steps = _CompiledSteps("contact_steps_c", *common, ((rows, k), (m, k)), jacobians)
    return steps, jacobians


def step_jacobians(package: ModuleType, frames, q_nominal, dt: float, x: np.ndarray,
                   u: np.ndarray) -> dict[str, np.ndarray]:
    """The step's Jacobian ∂(x⁺, f)/∂(x, u) ((2nv + m) × (2nv + n)) at (x, u) by each build,
    to compare them: ``"generated-c"`` (:func:`casadi_steps_compiled`' blocks),
    ``"generated-casadi"`` (:func:`casadi_step_generated`), ``"casadi-ad"``
    (:func:`casadi_step_ad`, CasADi's AD) and ``"central-differences"`` (of the compiled
    :func:`steps_numpy`, step 1e-6)."""
    functions = package.PACKAGE.casadi_functions
    params = list(package.PACKAGE.manifest.param_defaults)
    x, u = np.asarray(x, dtype=float), np.asarray(u, dtype=float)
    nv2 = x.shape[0]
    out = {}
    _, jacobians = casadi_steps_compiled(package, frames, q_nominal, dt, 1)
    d_x, d_u, f_x, f_u = (j.full() for j in jacobians(x, u))
    out["generated-c"] = np.block([[d_x, d_u], [f_x, f_u]])
    for name, make in (("generated-casadi", casadi_step_generated), ("casadi-ad", casadi_step_ad)):
        step = make(functions, frames, q_nominal, dt, params)
        xs, us = casadi.MX.sym("x", nv2), casadi.MX.sym("u", u.shape[0])
        jac = casadi.jacobian(casadi.vertcat(*step(xs, us)), casadi.vertcat(xs, us))
        out[name] = casadi.Function("step_jacobian", [xs, us], [jac])(x, u).full()
    z, h = np.concatenate([x, u]), 1e-6
    nominal = np.asarray(q_nominal, dtype=float)
    columns = []
    for i in range(z.shape[0]):
        plus, minus = z.copy(), z.copy()
        plus[i] += h
        minus[i] -= h
        pair = np.concatenate(steps_numpy(package, tuple(frames), nominal,
                                          np.stack([plus[:nv2], minus[:nv2]]),
                                          np.stack([plus[nv2:], minus[nv2:]]), dt), axis=-1)
        columns.append((pair[0] - pair[1]) / (2 * h))
    out["central-differences"] = np.stack(columns, axis=1)
    return out
