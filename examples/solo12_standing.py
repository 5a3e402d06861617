"""solo12 stands on its four feet, is pushed sideways, and returns.

The plant is the generated ``contact_dynamics`` of ``generated/solo12`` (four rigid point
feet), stepped by RKMK4 on the free-flyer manifold at dt = 1 ms
(:class:`sim.contact_simulation.ContactSimulator`); the controller is the joint PD with
gravity and contact-force compensation of :class:`sim.standing.StandingController`
(K_p = 4 N m/rad, K_d = 0.2 N m s/rad, 12 joints), with friction-balanced contact
forces.

- Posture: example-robot-data's SRDF reference configuration ``standing``
  (``solo_description/srdf/solo.srdf``: HAA ±0.1, HFE ±0.8, KFE ∓1.6 rad), the base level
  and lowered so that the four foot frames' origins are on the ground z = 0 (the SRDF's
  base height 0.235 m puts them at z = 0.0191 m, the feet's radius).
- Push: at t = 0.2 s the base's velocity jumps by 0.3 m/s along its y axis (a plastic
  impact: the velocity is projected onto the contacts' constraint, so the feet stay put
  and the legs share the jump; :func:`sim.contact_simulation.project_velocity`).
- Reported: the base's position error |p(T) − p̄| and orientation error |log(R̄ᵀR(T))| at
  the end T = 2 s, against the bounds 1 cm and 1 deg; the largest excursion; per foot the
  largest friction ratio |f_t| / f_n (world axes, ground normal z) against μ = 0.6
  (reported, not enforced by the rigid contacts) and the smallest normal force; the feet's
  drift and the constraint residual |J v|.

Run ``python examples/solo12_standing.py [--out out/solo12_standing.png]``; :func:`run` is
what the test calls.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.contact_simulation import ContactSimulator, ContactTrajectory, Push
from sim.standing import StandingController, standing_configuration

#: example-robot-data's solo.srdf, group_state "standing" (joint angles, rad).
SRDF_STANDING = {"FL_HAA": 0.1, "FL_HFE": 0.8, "FL_KFE": -1.6,
                 "FR_HAA": -0.1, "FR_HFE": 0.8, "FR_KFE": -1.6,
                 "HL_HAA": 0.1, "HL_HFE": -0.8, "HL_KFE": 1.6,
                 "HR_HAA": -0.1, "HR_HFE": -0.8, "HR_KFE": 1.6}
MU = 0.6                      # the friction coefficient the ratios are compared with
POSITION_BOUND = 0.01         # m, |p(T) − p̄|
ORIENTATION_BOUND = 1.0       # deg, |log(R̄ᵀ R(T))|


@dataclass
class Result:
    """One run: the trajectory, its nominal posture and the figures the example reports."""

    trajectory: ContactTrajectory
    q_nominal: np.ndarray
    push_time: float                 # s
    seconds: float                   # wall time of the simulation
    position_error: float            # m, at the end
    orientation_error: float         # deg, at the end
    excursion: float                 # m, max |p(t) − p̄|
    friction_ratio: np.ndarray       # (4,) max |f_t| / f_n per foot
    min_normal_force: np.ndarray     # (4,) N
    max_drift: float                 # m, max over feet and samples of |p_foot − p_foot(0)|
    max_constraint_velocity: float   # m/s, max |J v|

    @property
    def returned(self) -> bool:
        """The base is back within the bounds at the end."""
        return (self.position_error < POSITION_BOUND
                and self.orientation_error < ORIENTATION_BOUND)


def nominal_posture(package) -> tuple[ContactSimulator, np.ndarray]:
    """The simulator and the SRDF standing posture with the feet on z = 0."""
    simulator = ContactSimulator(package)
    joints = [SRDF_STANDING[name] for name in package.PACKAGE.manifest.joints]
    return simulator, standing_configuration(package, simulator.contacts, np.array(joints))


def run(duration: float = 2.0, dt: float = 1e-3, push_time: float = 0.2,
        push_speed: float = 0.3, kp: float = 4.0, kd: float = 0.2) -> Result:
    """Simulate the push and measure the figures of :class:`Result`."""
    import generated.solo12 as solo

    simulator, q_bar = nominal_posture(solo)
    controller = StandingController(solo, simulator.contacts, q_bar, kp=kp, kd=kd)
    kick = np.zeros(solo.DOF + 6)
    kick[1] = push_speed
    start = time.perf_counter()
    trajectory = simulator.run(controller, q_bar, np.zeros(solo.DOF + 6), duration=duration,
                               dt=dt, pushes=[Push(push_time, kick)])
    seconds = time.perf_counter() - start
    error = np.asarray(solo.difference(q_bar, trajectory.q[-1]))
    normal = trajectory.normal_forces()
    return Result(
        trajectory=trajectory, q_nominal=q_bar, push_time=push_time, seconds=seconds,
        position_error=float(np.linalg.norm(trajectory.q[-1, :3] - q_bar[:3])),
        orientation_error=float(np.degrees(np.linalg.norm(error[3:6]))),
        excursion=float(np.linalg.norm(trajectory.q[:, :3] - q_bar[:3], axis=-1).max()),
        friction_ratio=trajectory.friction_ratio().max(axis=0),
        min_normal_force=normal.min(axis=0),
        max_drift=float(np.linalg.norm(trajectory.contact_drift, axis=-1).max()),
        max_constraint_velocity=float(np.abs(trajectory.constraint_velocity).max()))


def table(result: Result) -> str:
    """The short report the example prints."""
    traj = result.trajectory
    frames = traj.contacts.frames
    after = traj.v[round(result.push_time / traj.dt), 1]
    lines = [f"solo12 standing, pushed at {result.push_time} s to v_y = {after:.3f} m/s (base "
             f"frame, after the impact), {traj.t[-1]:.1f} s at dt = {traj.dt * 1e3:g} ms, "
             f"simulated in {result.seconds:.2f} s",
             f"base at the end: |dp| = {result.position_error:.2e} m (bound {POSITION_BOUND} m),"
             f" |dR| = {result.orientation_error:.2e} deg (bound {ORIENTATION_BOUND} deg): "
             + ("returned" if result.returned else "NOT returned"),
             f"largest excursion {result.excursion * 1e3:.1f} mm; feet drift "
             f"{result.max_drift:.1e} m; max |J v| {result.max_constraint_velocity:.1e} m/s",
             f"{'foot':8} {'max |f_t|/f_n':>14} {'min f_n [N]':>12}   (mu = {MU})"]
    for i, frame in enumerate(frames):
        inside = "inside" if result.friction_ratio[i] <= MU else "OUTSIDE"
        lines.append(f"{frame:8} {result.friction_ratio[i]:14.3f} "
                     f"{result.min_normal_force[i]:12.2f}   {inside}")
    return "\n".join(lines)


def plot(result: Result, path: Path) -> None:
    """Base position, contact forces and foot drift against time, to ``path`` (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traj, t = result.trajectory, result.trajectory.t
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for i, axis in enumerate("xyz"):
        axes[0].plot(t, (traj.q[:, i] - result.q_nominal[i]) * 1e3, label=f"p_{axis}")
    axes[0].set_ylabel("base position − nominal [mm]")
    forces = traj.world_forces()
    for i, frame in enumerate(traj.contacts.frames):
        line, = axes[1].plot(t, forces[:, i, 2], label=f"{frame} f_n")
        axes[1].plot(t, np.linalg.norm(forces[:, i, :2], axis=-1), "--",
                     color=line.get_color(), label=f"{frame} |f_t|")
    axes[1].set_ylabel("contact force [N]")
    drift = np.linalg.norm(traj.contact_drift, axis=-1)
    for i, frame in enumerate(traj.contacts.frames):
        axes[2].semilogy(t[1:], np.maximum(drift[1:, i], 1e-18), label=frame)
    axes[2].set_ylabel("foot drift |p − p(0)| [m]")
    axes[2].set_xlabel("t [s]")
    for axis in axes:
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7, ncol=4)
    fig.suptitle("solo12 standing: 0.3 m/s lateral push at 0.2 s")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/solo12_standing.png"),
                        help="where the plot goes (default out/solo12_standing.png)")
    parser.add_argument("--duration", type=float, default=2.0, help="seconds (default 2)")
    args = parser.parse_args(argv)
    result = run(duration=args.duration)
    print(table(result))
    plot(result, args.out)
    print(f"plot: {args.out}")
    return 0 if result.returned else 1


if __name__ == "__main__":
    raise SystemExit(main())
