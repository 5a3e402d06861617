"""solo12 squats on its four feet: the base down by 10 cm and back up in 1 s, by multiple
shooting with IPOPT (``casadi.nlpsol``) on the generated contact dynamics.

The NLP is :mod:`sim.squat_ocp`'s: N = 30 intervals over T = 1 s, states x_k = (δ_k, v_k)
with q_k = q̄ ⊕ δ_k (a tangent offset from the SRDF standing posture q̄, feet on z = 0),
the 12 joint torques held over each interval (|u| ≤ 2.7 N m), a semi-implicit Euler step
of ``contact_dynamics`` on the free-flyer manifold as the 36 defects per interval, and
the cost w_z Σ (z_k − z_ref(t_k))² + small terms on the base's other coordinates, the
velocities and the torques, z_ref(t) = z̄ − 0.05 (1 − cos 2πt/T), and each foot's force
in world axes inside the friction cone's inner pyramid (μ = 0.6). IPOPT: tol and
constr_viol_tol 1e-8, limited-memory Hessian (L-BFGS) in every build. Three builds of
the step's Jacobian (:data:`sim.squat_ocp.BUILDS`):

- ``generated-c``: the generated C, all N steps in one batched call, the constraint
  Jacobian assembled from the generated ``contact_dynamics_derivatives`` and
  ``integrate_jacobians`` (``nlpsol``'s ``jac_g``);
- ``generated-casadi``: the same chain rule on the package's serialized CasADi Functions
  (``custom_jacobian``, CasADi's virtual machine);
- ``casadi-ad``: the step in SX on the SX of ``contact_dynamics``, differentiated by
  CasADi's AD (no generated derivatives).

Before solving, the three step Jacobians and central differences are compared at a
random state. Each solve reports its status, iterations, the cost, the dynamics defect
(recomputed by the compiled C), the base height's error, the feet's drift, the wall time
and the time in function evaluations. It exits non-zero when a build ends neither
``Solve_Succeeded`` nor ``Solved_To_Acceptable_Level`` (L-BFGS can stall between IPOPT's
acceptable level 1e-6 and its tol 1e-8) or its defect exceeds 1e-8.

Run ``python examples/solo12_squat.py [--out out/solo12_squat.png] [--intervals 30]
[--builds generated-c,casadi-ad]``; :func:`run` is what the test calls.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sim.contact_set import ContactSet
from sim.contact_step import step_jacobians
from sim.squat_ocp import BUILDS, SquatProblem, SquatSolution, solve_squat
from sim.standing import standing_configuration

#: example-robot-data's solo.srdf, group_state "standing" (joint angles, rad), in the
#: package's joint order (FL, FR, HL, HR; HAA, HFE, KFE).
SRDF_STANDING = (0.1, 0.8, -1.6, -0.1, 0.8, -1.6, 0.1, -0.8, 1.6, -0.1, -0.8, 1.6)
DEFECT_BOUND = 1e-8
MU = 0.6                      # SquatProblem's friction coefficient (its default)


def jacobian_check(package, dt: float, seed: int = 0) -> dict[str, float]:
    """max |J_build − J_casadi-ad| of the step's Jacobian at a random state (δ, v ~ 0.1,
    u ~ 0.5), per build and for central differences."""
    rng = np.random.default_rng(seed)
    contacts = ContactSet.of(package)
    q_nominal = standing_configuration(package, contacts, np.asarray(SRDF_STANDING))
    x, u = rng.normal(0, 0.1, 36), rng.normal(0, 0.5, 12)
    jacobians = step_jacobians(package, contacts.frames, q_nominal, dt, x, u)
    reference = jacobians.pop("casadi-ad")
    return {name: float(np.abs(j - reference).max()) for name, j in jacobians.items()}


def run(intervals: int = 30, horizon: float = 1.0, builds=BUILDS) -> list[SquatSolution]:
    """Solve the squat with each build."""
    import generated.solo12 as package

    problem = SquatProblem(SRDF_STANDING, horizon=horizon, intervals=intervals)
    return [solve_squat(package, problem, build) for build in builds]


def plot(solution: SquatSolution, path: Path) -> None:
    """Base height against its reference, joint torques, the feet's normal forces and
    friction ratios."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(7, 10), sharex=True)
    t = solution.t
    axes[0].plot(t, solution.q[:, 2] * 100, "o-", label="base height")
    axes[0].plot(t, solution.z_ref * 100, "k--", label="reference")
    axes[0].set_ylabel("z [cm]")
    axes[0].legend()
    for j, name in enumerate(("HAA", "HFE", "KFE")):
        axes[1].step(t[:-1], solution.u[:, 3 + j], where="post", label=f"FR_{name}")
        axes[1].step(t[:-1], solution.u[:, 9 + j], where="post", ls=":", label=f"HR_{name}")
    axes[1].set_ylabel("torque [N m]")
    axes[1].legend(ncol=2, fontsize="small")
    for i, foot in enumerate(("FL", "FR", "HL", "HR")):
        axes[2].step(t[:-1], solution.normal_forces[:, i], where="post", label=foot)
        axes[3].step(t[:-1], solution.friction_ratio[:, i], where="post", label=foot)
    axes[2].set_ylabel("normal force [N]")
    axes[2].legend(ncol=4)
    axes[3].axhline(MU, color="k", ls="--", label="μ")
    axes[3].set_ylabel("|f_t| / f_n")
    axes[3].set_xlabel("t [s]")
    axes[3].legend(ncol=5)
    fig.suptitle(f"solo12 squat, {solution.build}: {solution.status}, "
                 f"{solution.iterations} iterations")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--intervals", type=int, default=30)
    parser.add_argument("--builds", default=",".join(BUILDS),
                        help=f"comma-separated, of {', '.join(BUILDS)}")
    parser.add_argument("--out", type=Path, default=Path("out/solo12_squat.png"))
    args = parser.parse_args()
    builds = [b for b in args.builds.split(",") if b]
    unknown = [b for b in builds if b not in BUILDS]
    if unknown or args.intervals < 2:
        parser.error(f"--builds must name some of {', '.join(BUILDS)} and --intervals be ≥ 2")
    import generated.solo12 as package

    check = jacobian_check(package, 1.0 / args.intervals)
    print("step Jacobian vs CasADi AD: " + ", ".join(f"{k} {v:.1e}" for k, v in check.items()))
    results = run(args.intervals, builds=builds)
    print(f"{'build':17s} {'status':26s} {'iter':>4s} {'solve':>8s} {'in f, g, ∂':>10s} "
          f"{'cost':>10s} {'defect':>8s} {'|z − z_ref|':>11s} {'foot drift':>10s}")
    for r in results:
        print(f"{r.build:17s} {r.status:26s} {r.iterations:4d} {r.seconds:7.2f}s "
              f"{r.evaluation_seconds:9.2f}s {r.objective:10.6f} {r.defect:8.1e} "
              f"{r.height_error * 1e3:8.2f} mm {r.foot_drift * 1e3:7.2f} mm")
    best = results[0]
    print(f"normal forces {best.normal_forces.min():.2f}..{best.normal_forces.max():.2f} N, "
          f"mean total {best.normal_forces.sum(axis=1).mean():.3f} N; max |f_t|/f_n "
          f"{best.friction_ratio.max():.3f}; "
          f"max |u| {np.abs(best.u).max():.2f} N m")
    plot(best, args.out)
    print(f"plot: {args.out}")
    failed = [r.build for r in results if not r.acceptable or r.defect > DEFECT_BOUND]
    if failed:
        raise SystemExit(f"not solved to a defect ≤ {DEFECT_BOUND:g}: {', '.join(failed)}")


if __name__ == "__main__":
    main()
