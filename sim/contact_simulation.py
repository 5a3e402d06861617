"""Closed-loop simulation of a floating robot on a fixed set of rigid contacts.

The plant is the generated ``contact_dynamics(q, v, τ) -> (q̈, λ)``:

    M q̈ + h = τ + Jᵀ λ,    J q̈ + J̇v = 0,    τ = [0₆; τ_joints],

λ the contact forces on the robot in each contact's frame (Pinocchio's ``lambda_c``;
see docs/guide/floating-base.md#contacts). The base is unactuated: the controller
``controller(t, q, v) -> τ_joints`` gives the n joint torques, and τ's first six entries
(the wrench on the base) are 0.

Integration. Fixed-step RKMK4 on the configuration manifold (:func:`sim.rk4.rkmk4_step`,
the package's ``integrate``), the controller sampled and held (zero-order hold) over the
four stages, as in :class:`sim.simulate.Simulator`: the step is the control period.
Constraint drift is not corrected: the contacts hold at the acceleration level
(J q̈ = −J̇v), so J v and the feet's positions drift only by the integration error;
both are recorded (:attr:`ContactTrajectory.constraint_velocity`,
:attr:`ContactTrajectory.contact_drift`). No Baumgarte term is added.

Pushes. A :class:`Push` at time t_p adds Δv to v at the sample k = round(t_p / dt), then
projects the result onto the contacts' constraint J v = 0 (:func:`project_velocity`: a
plastic impact, Pinocchio's ``impulseDynamics`` with restitution 0), so the feet stay
put and v jumps to the nearest admissible velocity in M's metric.

Batches. Every input may carry leading batch axes (q0 (*batch, nq), ...); the generated
functions evaluate the whole batch per call, and the controller is called with the
batch too. Everything is in SI units and radians.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from sim.contact_set import UP, ContactSet
from sim.rk4 import rkmk4_step
from sim.trajectory import SimulationDiverged

__all__ = ["ContactSimulator", "ContactTrajectory", "Controller", "Push", "project_velocity"]

#: ``controller(t, q, v) -> tau_joints``: q (*batch, nq), v (*batch, nv) -> (*batch, n).
Controller = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Push:
    """A velocity jump at ``time`` [s]: v ← project(v + ``delta_v``) (see the module).

    ``delta_v`` is (nv,) or (*batch, nv), in v's layout: [v_b; ω_b] of the base in the
    base frame, then the joints. A lateral push of the base: ``delta_v[1] = 0.3`` (m/s,
    along the base's y axis).
    """

    time: float
    delta_v: np.ndarray


def project_velocity(package: ModuleType, q: np.ndarray, v: np.ndarray, **params
                     ) -> np.ndarray:
    """v⁺ = v − M⁻¹Jᵀ (J M⁻¹Jᵀ)⁻¹ J v: the velocity after a plastic impact of the
    package's contacts (J v⁺ = 0, and v⁺ − v ∈ M⁻¹ range(Jᵀ)); any batch shape. The
    generated ``impulse_dynamics`` (Pinocchio's ``impulseDynamics``, restitution 0)."""
    return np.asarray(package.impulse_dynamics(q, v, **params)[0])


@dataclass(frozen=True)
class ContactTrajectory:
    """A simulated run on the grid t_k = k dt, k = 0..N; per-sample arrays have the batch
    axes first, then the sample axis (``q[..., k, :]`` is q(t_k)).

    Attributes
    ----------
    t : (N + 1,)
    q : (*batch, N + 1, nq)
        Configurations [p; quaternion xyzw; joints].
    v : (*batch, N + 1, nv)
        Velocities [v_b; ω_b (base frame); joints]; at a push's sample, after the push.
    tau : (*batch, N + 1, nv)
        The generalized force applied, [0₆; τ_joints]; ``tau[..., k, :]`` is held over
        [t_k, t_k+1), the last one is what the controller commands at t_N.
    lam : (*batch, N + 1, m)
        The contact forces at the samples (``contact_dynamics`` at (q_k, v_k, τ_k)), in
        each contact's frame.
    qdd : (*batch, N + 1, nv)
        The accelerations there.
    constraint_velocity : (*batch, N + 1, m)
        J(q_k) v_k: 0 for contacts that hold.
    contact_drift : (*batch, N + 1, k, 3)
        Each contact frame's world position minus its position at t_0 [m].
    contacts : ContactSet
    dt : float
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    lam: np.ndarray
    qdd: np.ndarray
    constraint_velocity: np.ndarray
    contact_drift: np.ndarray
    contacts: ContactSet
    dt: float

    def world_forces(self) -> np.ndarray:
        """The contact forces on the robot in world axes, (*batch, N + 1, k, 3) [N]."""
        return self.contacts.world_forces(self.q, self.lam)

    def normal_forces(self, normal: Sequence[float] = UP) -> np.ndarray:
        """Each contact's force along the ground ``normal``, (*batch, N + 1, k) [N]."""
        return self.world_forces() @ np.asarray(normal, dtype=float)

    def friction_ratio(self, normal: Sequence[float] = UP) -> np.ndarray:
        """|f_t| / f_n per contact and sample, (*batch, N + 1, k); inf where f_n ≤ 0."""
        return self.contacts.friction_ratio(self.q, self.lam, normal)


class ContactSimulator:
    """Closed-loop RKMK4 simulator of a floating package on its fixed contact set.

    Parameters
    ----------
    robot : str or module
        A generated floating package with contacts (``generated.solo12``, its numpy
        module, a package imported from elsewhere) or a shipped robot's name
        (``"solo12"``: ``generated.solo12``).
    contacts : list or dict, optional
        The contact frames in declaration order (:meth:`ContactSet.named`); default:
        found from the package's Jacobians (:meth:`ContactSet.of`).
    """

    def __init__(self, robot: str | ModuleType, contacts: list[str] | dict[str, str] | None
                 = None):
        self.package = _package(robot)
        manifest = getattr(getattr(self.package, "PACKAGE", None), "manifest", None)
        if manifest is not None and not manifest.floating:
            raise ValueError(f"{manifest.robot} has a fixed base: use sim.simulate.Simulator"
                             f"('{manifest.robot}') for its closed loop")
        self.contacts = (ContactSet.of(self.package) if contacts is None
                         else ContactSet.named(self.package, contacts))
        q = np.asarray(self.package.neutral())
        self.nq, self.nv = q.shape[-1], q.shape[-1] - 1
        self.n = self.nv - 6

    def run(self, controller: Controller, q0, v0, *, duration: float, dt: float = 1e-3,
            pushes: Sequence[Push] = (), project_initial: bool = False,
            **params) -> ContactTrajectory:
        """Simulate ``duration`` seconds of the closed loop.

        Parameters
        ----------
        controller : callable
            ``controller(t, q, v) -> τ_joints`` (*batch, n) [N m], sampled at t_k = k dt
            and held over the step.
        q0 : (*batch, nq)
            Initial configuration (its quaternion is normalised by the dynamics).
        v0 : (*batch, nv)
            Initial velocity; it should satisfy J v0 = 0 (``project_initial=True``
            projects it, as a push does).
        duration, dt : float
            Run length and step = control period [s]; N = round(duration / dt).
        pushes : sequence of Push
            Velocity jumps (see the module).
        **params
            The package's runtime parameters (solo12: ``g``).

        Raises
        ------
        SimulationDiverged
            At the first sample whose state or q̈ is not finite; its ``trajectory`` is the
            :class:`ContactTrajectory` of the samples before.
        """
        if not (dt > 0 and np.isfinite(dt)) or not (duration > 0 and np.isfinite(duration)):
            raise ValueError(f"need dt > 0 and duration > 0, got dt={dt}, duration={duration}")
        steps = round(duration / dt)
        if steps < 1:
            raise ValueError(f"duration {duration} s is shorter than one step dt = {dt} s")
        q = np.array(q0, dtype=float)
        v = np.array(v0, dtype=float)
        if q.shape[-1:] != (self.nq,) or v.shape[-1:] != (self.nv,):
            raise ValueError(f"q0 must be (..., {self.nq}) and v0 (..., {self.nv}), got "
                             f"{q.shape} and {v.shape}")
        kicks: dict[int, np.ndarray] = {}
        for push in pushes:
            k = round(push.time / dt)
            if not 0 <= k <= steps:
                raise ValueError(f"push at t = {push.time} s is outside [0, {duration}] s")
            delta = np.asarray(push.delta_v, dtype=float)
            if delta.shape[-1:] != (self.nv,):
                raise ValueError(f"Push.delta_v must be (..., {self.nv}), got {delta.shape}")
            kicks[k] = kicks.get(k, 0.0) + delta
        batch = np.broadcast_shapes(q.shape[:-1], v.shape[:-1],
                                    *(d.shape[:-1] for d in kicks.values()))
        q, v = np.broadcast_to(q, (*batch, self.nq)).copy(), np.broadcast_to(
            v, (*batch, self.nv)).copy()
        if project_initial:
            v = project_velocity(self.package, q, v, **params)
        t = np.arange(steps + 1) * dt
        record = _Recorder(steps + 1, batch, self.nq, self.nv, self.contacts.rows,
                           len(self.contacts.frames))
        start = self.contacts.positions(q)
        for k in range(steps + 1):
            if k in kicks:
                v = project_velocity(self.package, q, v + kicks[k], **params)
            tau = np.zeros((*batch, self.nv))
            joints = np.asarray(controller(float(t[k]), q, v), dtype=float)
            if joints.shape[-1:] != (self.n,):
                raise ValueError(f"the controller must return the {self.n} joint torques "
                                 f"(..., {self.n}), got shape {joints.shape}")
            tau[..., 6:] = joints
            qdd, lam = self.package.contact_dynamics(q, v, tau, **params)
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))
                    and np.all(np.isfinite(qdd))):
                partial = ContactTrajectory(t=t[:k], contacts=self.contacts, dt=dt,
                                            **record.arrays(k))
                raise SimulationDiverged("contact", k, float(t[k]), partial)
            record.put(k, q=q, v=v, tau=tau, lam=lam, qdd=qdd,
                       constraint_velocity=np.einsum(
                           "...ij,...j->...i", self.package.contact_jacobian(q), v),
                       contact_drift=self.contacts.positions(q) - start)
            if k < steps:
                q, v = rkmk4_step(self.package, q, v, _held(self.package, tau, params), dt,
                                  first=qdd)
        return ContactTrajectory(t=t, contacts=self.contacts, dt=dt,
                                 **record.arrays(steps + 1))


def _held(package: ModuleType, tau: np.ndarray, params: dict):
    """q̈(q, v) of ``contact_dynamics`` under the held τ."""
    def acceleration(q, v):
        return package.contact_dynamics(q, v, tau, **params)[0]

    return acceleration


class _Recorder:
    """Time-major buffers of the recorded arrays, returned batch-first."""

    def __init__(self, samples: int, batch: tuple[int, ...], nq: int, nv: int, m: int,
                 k: int):
        shapes = {"q": (nq,), "v": (nv,), "tau": (nv,), "lam": (m,), "qdd": (nv,),
                  "constraint_velocity": (m,), "contact_drift": (k, 3)}
        self.batch = len(batch)
        self.buffers = {name: np.full((samples, *batch, *shape), np.nan)
                        for name, shape in shapes.items()}

    def put(self, k: int, **values: np.ndarray) -> None:
        for name, value in values.items():
            self.buffers[name][k] = value

    def arrays(self, samples: int) -> dict[str, np.ndarray]:
        """The first ``samples`` samples of every buffer, batch axes first."""
        return {name: np.moveaxis(a[:samples], 0, self.batch)
                for name, a in self.buffers.items()}


def _package(robot: str | ModuleType) -> ModuleType:
    if isinstance(robot, ModuleType):
        return robot
    name = str(robot)
    if Path(name).name != name or not name.isidentifier():
        raise ValueError(f"robot {name!r}: pass a shipped robot's name or the imported "
                         "package (import it from its folder's parent first)")
    return importlib.import_module(f"generated.{name}")
