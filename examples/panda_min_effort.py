"""Minimum-effort point-to-point motion of panda with IPOPT and the generated RK4 step.

    min  Σₖ dt ‖uₖ‖²   s.t.  x₀ = (q_start, 0),  x_N = (q_goal, 0),
                              xₖ₊₁ = rk4_step(xₖ, uₖ, dt)   (multiple shooting)

over T = 1 s in N = 50 intervals, x = (q, q̇), u = τ. Two builds of the same NLP:

- ``generated``: an RK4 step composed of four calls of the package's serialized
  ``forward_dynamics`` casadi.Function given the generated ``forward_dynamics_derivatives``
  as its Jacobian (:func:`sim.rk4.with_generated_jacobian`, :func:`sim.rk4.casadi_rk4_step`;
  IPOPT's constraint Jacobian chains the generated derivatives);
- ``casadi-ad``: RK4 written here in CasADi SX on the SX of ``forward_dynamics``,
  differentiated by CasADi's AD (no generated derivatives).

Both use IPOPT (the casadi wheel's) with a limited-memory Hessian, so they differ only
in how the dynamics' Jacobian is formed. Run ``python examples/panda_min_effort.py``
(prints both solve times); :func:`solve` is what the test calls.
"""

from __future__ import annotations

import argparse
import importlib
import time
from dataclasses import dataclass

import casadi
import numpy as np

from sim import rk4


@dataclass
class Result:
    """One solve: status, seconds, iterations, the trajectory and its dynamics defect."""

    build: str
    status: str
    seconds: float
    iterations: int
    x: np.ndarray            # (N + 1, 2n)
    u: np.ndarray            # (N, n)
    defect: float            # max |x_{k+1} − rk4_step(x_k, u_k, dt)|, by the generated C
    effort: float


def _rk4_sx(fd: casadi.Function, n: int, p) -> casadi.Function:
    """x⁺ of one RK4 step built in SX on ``fd`` (expanded to SX), differentiated by AD."""
    x, u, dt = casadi.SX.sym("x", 2 * n), casadi.SX.sym("u", n), casadi.SX.sym("dt")
    fd = fd.expand() if fd.is_a("MXFunction") else fd

    def f(z):
        return casadi.vertcat(z[n:], fd(z[:n], z[n:], u, p))

    k1 = f(x)
    k2 = f(x + dt / 2 * k1)
    k3 = f(x + dt / 2 * k2)
    k4 = f(x + dt * k3)
    return casadi.Function("rk4_sx", [x, u, dt], [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def solve(build: str = "generated", robot: str = "panda", intervals: int = 50,
          horizon: float = 1.0, verbose: bool = False) -> Result:
    """Solve the minimum-effort problem for ``robot`` with the dynamics of ``build``."""
    package = importlib.import_module(f"generated.{robot}")
    man = package.PACKAGE.manifest
    n = man.dof
    p = list(man.param_defaults)
    functions = package.PACKAGE.casadi_functions
    dt = horizon / intervals
    if build == "generated":
        step = rk4.casadi_rk4_step(rk4.with_generated_jacobian(functions), n, p)

        def dynamics(x, u):
            return step(x, u, dt)
    elif build == "casadi-ad":
        step = _rk4_sx(functions["forward_dynamics"], n, p)

        def dynamics(x, u):
            return step(x, u, dt)
    else:
        raise ValueError(f"unknown build {build!r}; known: generated, casadi-ad")

    q_start = np.zeros(n)
    q_goal = np.linspace(0.4, -0.4, n)
    opti = casadi.Opti()
    X = opti.variable(2 * n, intervals + 1)
    U = opti.variable(n, intervals)
    opti.minimize(dt * casadi.sumsqr(U))
    opti.subject_to(X[:, 0] == np.concatenate([q_start, np.zeros(n)]))
    opti.subject_to(X[:, -1] == np.concatenate([q_goal, np.zeros(n)]))
    for k in range(intervals):
        opti.subject_to(X[:, k + 1] == dynamics(X[:, k], U[:, k]))
    s = np.linspace(0.0, 1.0, intervals + 1)
    opti.set_initial(X[:n, :], np.outer(q_start, 1 - s) + np.outer(q_goal, s))
    gravity = package.gravity(q_start)
    opti.set_initial(U, np.tile(gravity[:, None], (1, intervals)))
    opti.solver("ipopt", {"print_time": False, "ipopt.print_level": 5 if verbose else 0,
                          "ipopt.sb": "yes", "ipopt.hessian_approximation": "limited-memory",
                          "ipopt.tol": 1e-6, "ipopt.constr_viol_tol": 1e-10,
                          "ipopt.max_iter": 500})
    start = time.perf_counter()
    sol = opti.solve()
    seconds = time.perf_counter() - start
    stats = sol.stats()
    x, u = np.asarray(sol.value(X)).T, np.asarray(sol.value(U)).T.reshape(intervals, n)
    x_next = rk4.rk4_step(package, x[:-1], u, dt)  # the generated C, batched
    defect = float(np.abs(x[1:] - x_next).max())
    return Result(build, stats["return_status"], seconds, int(stats["iter_count"]), x, u,
                  defect, float(dt * np.sum(u ** 2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--intervals", type=int, default=50)
    parser.add_argument("--verbose", action="store_true")
    args = parser.parse_args()
    for build in ("generated", "casadi-ad"):
        r = solve(build, args.robot, args.intervals, verbose=args.verbose)
        print(f"{build:10s} {r.status:18s} {r.seconds * 1e3:8.1f} ms  {r.iterations:3d} "
              f"iterations  effort {r.effort:.6g}  dynamics defect {r.defect:.1e}")


if __name__ == "__main__":
    main()
