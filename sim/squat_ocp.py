"""A squat of a floating robot on its contacts as a multiple-shooting NLP for IPOPT
(``casadi.nlpsol``).

Over T seconds in N intervals (dt = T / N), knots t_k = k dt, the decision variables are
the states x_k = (δ_k, v_k), k = 1..N (q_k = q̄ ⊕ δ_k: a tangent offset from the nominal
standing configuration q̄, so no quaternion constraint) and the joint torques u_k,
k = 0..N−1, held over each interval (τ = [0₆; u_k], the base unactuated). The problem:

    min  Σ_{k=1..N} [ w_z (z_k − z_ref(t_k))² + w_b |(δ_k,0, δ_k,1, δ_k,3..5)|² + w_v |v_k|² ]
         + Σ_{k=0..N−1} w_u |u_k|²
    s.t. x_{k+1} = step(x_k, u_k)    (36 defects per interval, :mod:`sim.contact_step`),
         x_0 = 0 (standing at rest; a constant),   |u_k| ≤ u_max,
         |f_k,i,x|, |f_k,i,y| ≤ (μ/√2) f_k,i,z   (each contact's force in world axes),

z_k the base height (``integrate(q̄, δ_k)[2]``) and z_ref(t) = z̄ − (d/2)(1 − cos(2π t/T)):
down by the depth d at T/2, back up at T. The base's other five coordinates of δ (x, y
and the rotation) are held near 0 by w_b. The contacts are the package's (solo12: its
four point feet), rigid and bilateral; their forces f_k,i = R_i λ_i at (q_k, v_k, u_k)
(the step's second output) are held inside the friction cones' inner pyramids (μ =
``friction``; none when it is None). The feet are held at the acceleration level: they
drift by the step's integration error (:attr:`SquatSolution.foot_drift`).

IPOPT runs with a limited-memory Hessian approximation (L-BFGS) in every build, so the
builds differ only in how the dynamics' Jacobian is formed (:data:`BUILDS`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import ModuleType

import casadi
import numpy as np

from sim.contact_set import ContactSet
from sim.contact_step import (
    casadi_step_ad,
    casadi_step_generated,
    casadi_steps_compiled,
    step_numpy,
)
from sim.standing import standing_configuration

__all__ = ["BUILDS", "SquatNLP", "SquatProblem", "SquatSolution", "build_squat_nlp", "solve_squat"]

#: The builds of the step and its Jacobian (:mod:`sim.contact_step`): the generated
#: derivatives through the package's compiled C (a casadi.Callback), the same through its
#: serialized CasADi Functions (CasADi's virtual machine), or CasADi's AD of the SX of
#: ``contact_dynamics`` (no generated derivatives).
BUILDS = ("generated-c", "generated-casadi", "casadi-ad")

#: The phases whose wall times (IPOPT's ``t_wall_nlp_*`` statistics) are the function
#: evaluations: cost, constraints, the cost's gradient and the constraints' Jacobian.
_EVALUATIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_grad")


@dataclass(frozen=True)
class SquatProblem:
    """The squat's data (SI units, radians).

    Attributes
    ----------
    joint_angles : (n,)
        The standing posture's joint angles; q̄ puts the contact frames' mean height at 0.
    horizon : float
        T [s].
    intervals : int
        N.
    depth : float
        d [m], how far the base goes down at T/2.
    torque_limit : float
        u_max [N m] per joint (solo12's actuators: 0.025 N m/A × 9 × 12 A ≈ 2.7 N m).
    weight_height, weight_base, weight_velocity, weight_torque : float
        w_z [1/m²], w_b, w_v, w_u of the cost.
    friction : float or None
        μ of the friction cones, or None for none. The constraint is the cone's inner
        pyramid in world axes, |f_x|, |f_y| ≤ (μ/√2) f_z per contact at every interval
        (so |f_t| ≤ μ f_n and f_n ≥ 0).
    """

    joint_angles: tuple[float, ...]
    horizon: float = 1.0
    intervals: int = 30
    depth: float = 0.10
    torque_limit: float = 2.7
    weight_height: float = 1e4
    weight_base: float = 1e2
    weight_velocity: float = 1e-2
    weight_torque: float = 1e-2
    friction: float | None = 0.6

    def __post_init__(self):
        if not (self.horizon > 0 and np.isfinite(self.horizon)):
            raise ValueError(f"horizon must be positive, got {self.horizon}")
        if not (isinstance(self.intervals, int) and self.intervals >= 2):
            raise ValueError(f"intervals must be an integer ≥ 2, got {self.intervals!r}")
        if not self.torque_limit > 0:
            raise ValueError(f"torque_limit must be positive, got {self.torque_limit}")
        if self.friction is not None and not self.friction > 0:
            raise ValueError(f"friction must be positive or None, got {self.friction}")

    def cone_rows(self, contacts: int) -> np.ndarray:
        """P (4 contacts × 3 contacts) with P f ≥ 0 the pyramids for the world forces f
        (3 per contact): rows c f_z ∓ f_x, c f_z ∓ f_y, c = μ/√2; (0, 3 contacts) when
        ``friction`` is None."""
        if self.friction is None:
            return np.zeros((0, 3 * contacts))
        c = self.friction / np.sqrt(2.0)
        pyramid = np.array([[-1.0, 0, c], [1.0, 0, c], [0, -1.0, c], [0, 1.0, c]])
        return np.kron(np.eye(contacts), pyramid)

    @property
    def dt(self) -> float:
        """The interval T / N [s]."""
        return self.horizon / self.intervals

    def times(self) -> np.ndarray:
        """The knots t_k = k dt, (N + 1,) [s]."""
        return np.linspace(0.0, self.horizon, self.intervals + 1)

    def reference(self, z_start: float) -> np.ndarray:
        """z_ref(t_k) (N + 1,) [m] from the standing height ``z_start``."""
        phase = 2 * np.pi * self.times() / self.horizon
        return z_start - 0.5 * self.depth * (1 - np.cos(phase))


@dataclass(frozen=True)
class SquatSolution:
    """One IPOPT solve of the squat; per-knot arrays have the knot axis first.

    Attributes
    ----------
    build : str
        One of :data:`BUILDS`.
    status : str
        IPOPT's return status (``Solve_Succeeded`` when it converged).
    iterations : int
    objective : float
        The cost at the solution.
    seconds : float
        Wall time of the solver's call [s].
    evaluation_seconds : float
        Of which in function evaluations (cost, constraints, their derivatives) [s].
    setup_seconds : float
        Wall time of building the NLP and the solver (before the solve) [s].
    t : (N + 1,)
    q : (N + 1, nq)
        q_k = q̄ ⊕ δ_k.
    v : (N + 1, nv)
    u : (N, n)
        The joint torques [N m].
    lam : (N, m)
        The contact forces at (q_k, v_k, u_k), each in its contact's frame [N].
    normal_forces : (N, k)
        Each contact's force along the world z axis [N].
    friction_ratio : (N, k)
        Each contact's |f_t| / f_n (world z normal; not constrained).
    z_ref : (N + 1,)
        The base height's reference [m].
    defect : float
        max over k of |v_{k+1} − v⁺| and |q_{k+1} ⊖ q⁺| (q⁺, v⁺ the step from (q_k, v_k,
        u_k), recomputed by the package's compiled functions).
    foot_drift : float
        max over feet and knots of |p_foot(q_k) − p_foot(q_0)| [m].
    """

    build: str
    status: str
    iterations: int
    objective: float
    seconds: float
    evaluation_seconds: float
    setup_seconds: float
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    u: np.ndarray
    lam: np.ndarray
    normal_forces: np.ndarray
    friction_ratio: np.ndarray
    z_ref: np.ndarray
    defect: float
    foot_drift: float

    @property
    def converged(self) -> bool:
        """IPOPT stopped at its tolerances (``Solve_Succeeded``)."""
        return self.status == "Solve_Succeeded"

    @property
    def acceptable(self) -> bool:
        """Converged, or stopped where progress stalled at IPOPT's acceptable level (its
        ``acceptable_tol``, 1e-6, and the same ``constr_viol_tol``)."""
        return self.converged or self.status == "Solved_To_Acceptable_Level"

    @property
    def height_error(self) -> float:
        """max over the knots of |z_k − z_ref(t_k)| [m]."""
        return float(np.abs(self.q[:, 2] - self.z_ref).max())


@dataclass
class SquatNLP:
    """The squat's NLP for ``nlpsol``, before the solve.

    Attributes
    ----------
    build : str
    variables : casadi.MX
        w = (x_1, …, x_N, u_0, …, u_{N−1}), states then torques, each a column.
    cost, constraints : casadi.MX
        f(w) and g(w): first the 36 N defects (interval k's x⁺(x_k, u_k) − x_{k+1} at rows
        36k..), then the friction pyramids P f_k (16 per interval for four feet).
    lower_g, upper_g : ndarray
        g's bounds: 0 and 0 for the defects, 0 and ∞ for the pyramids.
    jac_g : casadi.Function or None
        ``(x, p) -> (g, ∂g/∂w)`` assembled from the compiled step Jacobians (the
        ``generated-c`` build), None where CasADi forms ∂g/∂w by AD of the graph.
    callbacks : tuple
        The compiled build's casadi.Callbacks (kept alive with the NLP).
    q_nominal : (nq,)
    contacts : ContactSet
    z_ref : (N + 1,)
    """

    build: str
    variables: casadi.MX
    cost: casadi.MX
    constraints: casadi.MX
    lower_g: np.ndarray
    upper_g: np.ndarray
    jac_g: casadi.Function | None
    callbacks: tuple
    q_nominal: np.ndarray
    contacts: ContactSet
    z_ref: np.ndarray

    def constraint_jacobian(self) -> casadi.Function:
        """``(w) -> ∂g/∂w`` as IPOPT gets it from this build (dense when evaluated)."""
        if self.jac_g is not None:
            return casadi.Function("squat_jac_g", [self.variables],
                                   [self.jac_g(self.variables, casadi.MX(0, 1))[1]])
        return casadi.Function("squat_jac_g", [self.variables],
                               [casadi.jacobian(self.constraints, self.variables)])


def build_squat_nlp(package: ModuleType, problem: SquatProblem, build: str = "generated-c"
                    ) -> SquatNLP:
    """The squat NLP (see the module) with the step Jacobian of ``build`` (:data:`BUILDS`)
    for ``package`` (``generated.solo12``: contacts and their derivatives)."""
    if build not in BUILDS:
        raise ValueError(f"unknown build {build!r}; known: {', '.join(BUILDS)}")
    functions = package.PACKAGE.casadi_functions
    params = list(package.PACKAGE.manifest.param_defaults)
    contacts = ContactSet.of(package)
    joints = np.asarray(problem.joint_angles, dtype=float)
    n = np.asarray(package.neutral()).shape[-1] - 7
    if joints.shape != (n,):
        raise ValueError(f"joint_angles must have {n} entries (the package's joints), got "
                         f"{joints.size}")
    q_nominal = standing_configuration(package, contacts, joints)
    nv, steps = q_nominal.shape[0] - 1, problem.intervals
    x = casadi.MX.sym("x", 2 * nv, steps)             # x_1 .. x_N; x_0 = 0 is a constant
    u = casadi.MX.sym("u", n, steps)
    variables = casadi.veccat(x, u)
    z_ref = problem.reference(float(q_nominal[2]))
    height = base_height_function(functions, q_nominal)
    cost = problem.weight_torque * casadi.sumsqr(u)
    for k in range(steps):
        cost += _knot_cost(height, problem, x[:, k], z_ref[k + 1], nv)
    cones = casadi.DM(problem.cone_rows(len(contacts.frames)))
    jac_g, callbacks = None, ()
    if build == "generated-c":
        g, jac_g, callbacks = _compiled_constraints(package, contacts.frames, q_nominal,
                                                    problem.dt, cones, x, u, variables)
    else:
        make_step = casadi_step_generated if build == "generated-casadi" else casadi_step_ad
        step = make_step(functions, contacts.frames, q_nominal, problem.dt, params)
        g = _constraints(step, cones, x, u)
    n_defects, n_cones = 2 * nv * steps, cones.shape[0] * steps
    lower = np.zeros(n_defects + n_cones)
    upper = np.concatenate([np.zeros(n_defects), np.full(n_cones, np.inf)])
    return SquatNLP(build, variables, cost, g, lower, upper, jac_g, callbacks, q_nominal,
                    contacts, z_ref)


def solve_squat(package: ModuleType, problem: SquatProblem, build: str = "generated-c", *,
                tol: float = 1e-8, max_iter: int = 3000, verbose: bool = False
                ) -> SquatSolution:
    """Build the squat NLP with the step Jacobian of ``build`` and solve it with IPOPT.

    Parameters
    ----------
    package : module
        The generated floating package with contacts and derivatives (``generated.solo12``).
    problem : SquatProblem
    build : str
        One of :data:`BUILDS`.
    tol : float
        IPOPT's ``tol``; ``constr_viol_tol`` is the same.
    max_iter : int
    verbose : bool
        IPOPT's print level 5 instead of 0.
    """
    start = time.perf_counter()
    nlp = build_squat_nlp(package, problem, build)
    options = _ipopt_options(tol, max_iter, verbose)
    if nlp.jac_g is not None:
        options["jac_g"] = nlp.jac_g
    solver = casadi.nlpsol("squat", "ipopt", {"x": nlp.variables, "f": nlp.cost,
                                              "g": nlp.constraints}, options)
    nv, n = nlp.q_nominal.shape[0] - 1, nlp.q_nominal.shape[0] - 7
    steps = problem.intervals
    lower, upper, guess = _bounds(package, nlp.q_nominal, problem, nv, n)
    setup = time.perf_counter() - start
    solve_start = time.perf_counter()
    result = solver(x0=guess, lbx=lower, ubx=upper, lbg=nlp.lower_g, ubg=nlp.upper_g)
    seconds = time.perf_counter() - solve_start
    stats = solver.stats()
    w = np.asarray(result["x"]).ravel()
    states = np.vstack([np.zeros(2 * nv), w[: 2 * nv * steps].reshape(steps, 2 * nv)])
    torques = w[2 * nv * steps:].reshape(steps, n)
    evaluation = sum(stats.get(f"t_wall_{name}", 0.0) for name in _EVALUATIONS)
    return _solution(package, nlp.contacts, problem, build, stats, float(result["f"]),
                     seconds, float(evaluation), setup, nlp.q_nominal, states, torques,
                     nlp.z_ref)


def _constraints(step: casadi.Function, cones: casadi.DM, x: casadi.MX, u: casadi.MX
                 ) -> casadi.MX:
    """g = ([step(x_k, u_k)[0] − x_{k+1}]_k, [P step(x_k, u_k)[1]]_k), one call of ``step``
    per interval (CasADi differentiates the graph: the build's Jacobian of each call).
    The first interval's step from x_0 = 0: an SX step gets x_0 folded in (its
    integrate(q̄, 0) becomes constants), as CasADi's AD of ``integrate`` is NaN at a zero
    rotation and an SX Jacobian's NaN columns of x would spill into u's."""
    nv2, n = x.shape[0], u.shape[0]
    x_start = casadi.DM.zeros(nv2)
    if step.is_a("SXFunction"):
        symbol = casadi.SX.sym("u", n)
        first = casadi.Function("first_step", [symbol], step(x_start, symbol))
        outputs = [first(u[:, 0])]
    else:
        outputs = [step(x_start, u[:, 0])]
    outputs += [step(x[:, k - 1], u[:, k]) for k in range(1, x.shape[1])]
    defects = [out[0] - x[:, k] for k, out in enumerate(outputs)]
    pyramids = [casadi.mtimes(cones, out[1]) for out in outputs]
    return casadi.vertcat(*defects, *pyramids)


def _compiled_constraints(package: ModuleType, frames: tuple[str, ...],
                          q_nominal: np.ndarray, dt: float, cones: casadi.DM, x: casadi.MX,
                          u: casadi.MX, variables: casadi.MX
                          ) -> tuple[casadi.MX, casadi.Function, tuple]:
    """g (as :func:`_constraints`) from one batched call of the compiled steps, the
    constraint Jacobian ``jac_g(w, p) -> (g, ∂g/∂w)`` assembled from the compiled step
    Jacobians' blocks (interval k's defect rows: ∂x⁺/∂x_k at x_k's columns, −1 at
    x_{k+1}'s, ∂x⁺/∂u_k at u_k's; its pyramid rows P ∂f/∂x_k and P ∂f/∂u_k; x_0 is a
    constant), and the Callbacks (to keep alive)."""
    nv2, steps = x.shape
    n, rows_p = u.shape[0], cones.shape[0]
    callbacks = casadi_steps_compiled(package, frames, q_nominal, dt, steps)
    x_prev = casadi.horzcat(casadi.DM.zeros(nv2), x[:, :-1])
    x_next, forces = callbacks[0](x_prev, u)
    g = casadi.vertcat(casadi.vec(x_next - x), casadi.vec(casadi.mtimes(cones, forces)))
    d_x, d_u, f_x, f_u = callbacks[1](x_prev, u)
    p_x, p_u = casadi.mtimes(cones, f_x), casadi.mtimes(cones, f_u)
    defect_rows = [_row(k, steps, nv2, n, d_x, d_u, -casadi.DM.eye(nv2))
                   for k in range(steps)]
    cone_rows = [_row(k, steps, nv2, n, p_x, p_u, casadi.DM(rows_p, nv2))
                 for k in range(steps)]
    parameters = casadi.MX.sym("p", 0)
    jac_g = casadi.Function("nlp_jac_g", [variables, parameters],
                            [g, casadi.vertcat(*defect_rows, *cone_rows)], ["x", "p"],
                            ["g", "jac_g_x"])
    return g, jac_g, callbacks


def _row(k: int, steps: int, nv2: int, n: int, d_x: casadi.MX, d_u: casadi.MX,
         next_block: casadi.DM) -> casadi.MX:
    """Interval k's rows of ∂g/∂w: block k of ``d_x`` at x_k's columns (none for k = 0,
    x_0 being a constant), ``next_block`` at x_{k+1}'s, block k of ``d_u`` at u_k's."""
    rows = d_x.shape[0]
    blocks = [casadi.MX(rows, nv2 * (k - 1))] if k > 1 else []
    if k > 0:
        blocks.append(d_x[:, nv2 * k:nv2 * (k + 1)])
    blocks += [next_block, casadi.MX(rows, nv2 * (steps - k - 1)), casadi.MX(rows, n * k),
               d_u[:, n * k:n * (k + 1)], casadi.MX(rows, n * (steps - k - 1))]
    return casadi.horzcat(*blocks)


def base_height_function(functions: dict, q_nominal: np.ndarray) -> casadi.Function:
    """``height(delta) -> z``, the base height of q̄ ⊕ δ, an MX Function whose Jacobian is
    the generated ``integrate_jacobians``': dz/dδ = e_zᵀ R(q) Q_v(q̄, δ)[0:3, :] (a tangent
    step at q moves the base by R(q) times its linear part). CasADi's AD of the SX of
    ``integrate`` is NaN at a zero rotation, where this is not."""
    nv = q_nominal.shape[0] - 1
    delta, out = casadi.MX.sym("delta", nv), casadi.MX.sym("out_z")
    q_bar = casadi.DM(q_nominal)
    q = functions["integrate"](q_bar, delta)
    x, y, z, w = q[3], q[4], q[5], q[6]
    row = casadi.horzcat(2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))
    slope = casadi.mtimes(row, functions["integrate_jacobians"](q_bar, delta)[1][0:3, :])
    jac = casadi.Function("jac_base_height", [delta, out], [slope], ["delta", "out_z"],
                          ["jac_z_delta"])
    return casadi.Function("base_height", [delta], [q[2]], ["delta"], ["z"],
                           {"custom_jacobian": jac, "jac_penalty": 0})


def _knot_cost(height: casadi.Function, problem: SquatProblem, x, z_ref: float, nv: int):
    """The cost's terms at one knot after the first (see the module)."""
    delta = x[:nv]
    base = casadi.vertcat(delta[0:2], delta[3:6])
    return (problem.weight_height * (height(delta) - z_ref) ** 2
            + problem.weight_base * casadi.sumsqr(base)
            + problem.weight_velocity * casadi.sumsqr(x[nv:]))


def _ipopt_options(tol: float, max_iter: int, verbose: bool) -> dict:
    return {"print_time": False, "calc_lam_p": False, "ipopt.sb": "yes",
            "ipopt.print_level": 5 if verbose else 0,
            "ipopt.tol": tol, "ipopt.constr_viol_tol": tol,
            "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
            "ipopt.acceptable_iter": 0}


def _bounds(package: ModuleType, q_nominal: np.ndarray, problem: SquatProblem, nv: int,
            n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lbx, ubx, x0) in the variables' order (x_1..x_N, u_0..u_{N−1}): the torques
    bounded; the guess: the base on its reference, nothing else moving, the standing
    torques, and 1e-6 on the base's rotation and angular velocity (CasADi's AD of the SX
    of ``integrate`` is NaN at a zero rotation; the same guess for every build)."""
    steps = problem.intervals
    limit = np.full((steps, n), problem.torque_limit)
    states = np.zeros((steps, 2 * nv))
    states[:, 2] = problem.reference(0.0)[1:]
    states[:, 3:6] = states[:, nv + 3:nv + 6] = 1e-6
    standing = _standing_torques(package, q_nominal)
    guess = np.concatenate([states.ravel(), np.tile(standing, steps)])
    free = np.full(states.size, np.inf)
    return (np.concatenate([-free, -limit.ravel()]), np.concatenate([free, limit.ravel()]),
            guess)


def _standing_torques(package: ModuleType, q: np.ndarray) -> np.ndarray:
    """The joint torques that hold q at rest with the least-norm contact forces:
    J_bᵀ λ = h_b, u = h_j − J_jᵀ λ (h = G at v = 0)."""
    jac = np.asarray(package.contact_jacobian(q))
    h = np.asarray(package.nonlinear_effects(q, np.zeros(q.shape[0] - 1)))
    lam = np.linalg.lstsq(jac[:, :6].T, h[:6], rcond=None)[0]
    return h[6:] - jac[:, 6:].T @ lam


def _solution(package: ModuleType, contacts: ContactSet, problem: SquatProblem, build: str,
              stats: dict, objective: float, seconds: float, evaluation: float, setup: float,
              q_nominal: np.ndarray,
              states: np.ndarray, torques: np.ndarray, z_ref: np.ndarray) -> SquatSolution:
    """The solution with its defect recomputed by the compiled functions."""
    nv = q_nominal.shape[0] - 1
    q = np.asarray(package.integrate(np.broadcast_to(q_nominal, (states.shape[0], nv + 1)),
                                     np.ascontiguousarray(states[:, :nv])))
    v = np.ascontiguousarray(states[:, nv:])
    q_next, v_next, lam = step_numpy(package, q[:-1], v[:-1], torques, problem.dt)
    defect = max(np.abs(v[1:] - v_next).max(),
                 np.abs(np.asarray(package.difference(q_next, q[1:]))).max())
    feet = contacts.positions(q)
    drift = float(np.linalg.norm(feet - feet[0], axis=-1).max())
    normal = contacts.world_forces(q[:-1], lam)[..., 2]
    ratio = contacts.friction_ratio(q[:-1], lam)
    return SquatSolution(build, stats["return_status"], int(stats["iter_count"]), objective,
                         seconds, evaluation, setup,
                         problem.times(), q, v, torques, lam, normal, ratio, z_ref, float(defect),
                         drift)
