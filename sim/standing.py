"""A standing controller for a floating robot on its contacts: joint PD around a nominal
posture, gravity and contact-force compensation, and a friction-aware split of the
contact forces.

**Feedforward.** At (q, v) the controller chooses contact forces λ_d that hold the base:
the six unactuated rows of the dynamics at q̈ = 0,

    J_bᵀ λ_d = h_b(q, v)        (J_b = J[:, :6], h_b = h[:6], h = C v + G),

and takes the joint rows at q̈ = 0 plus a PD:

    τ₀ = h_j(q, v) − J_jᵀ λ_d + K_p (q̄_j − q_j) − K_d v_j.

At a static posture (v = 0, q_j = q̄_j) this is an equilibrium: q̈ = 0, and the contact
forces are exactly λ_d (the KKT system has one solution), so the forces' normal
components sum to m g.

**Choosing λ_d.** J_bᵀ λ = w leaves m − 6 internal forces free. The least-norm λ (pass 1)
minimises Σ|f_i|². On flat ground with the contacts in one plane it splits: the normal
forces are the least-norm solution of the three equations of the vertical force and the
two tilting moments, the tangential ones the least-norm solution of the other three,
so any constant tangential weight gives the same λ. With ``balance_friction`` (pass 2)
the tangential part is solved again, weighted by 1/s_i², s_i = f_n,i / mean f_n from
pass 1: the tangential forces scale with the normal ones, which lowers the largest
|f_t| / f_n.

**Redistribution.** During motion the actual λ differs from λ_d (q̈ ≠ 0). Shifting τ by
−J_jᵀ δ with J_bᵀ δ = 0 changes λ by δ and leaves q̈ unchanged. With ``redistribute``,
the controller predicts λ₀ from ``contact_dynamics(q, v, [0; τ₀])`` (one more call per
control step) and applies τ = τ₀ − J_jᵀ (λ* − λ₀), λ* the same two passes solved for the
wrench J_bᵀ λ₀. The motion is that of τ₀; only the split of the forces between the
contacts changes.

The friction cone is not enforced: the simulation reports |f_t| / f_n
(:meth:`sim.contact_simulation.ContactTrajectory.friction_ratio`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import ModuleType

import numpy as np

from sim.contact_set import ContactSet

__all__ = ["StandingController", "standing_configuration"]


@dataclass
class StandingController:
    """``controller(t, q, v) -> τ_joints`` (*batch, n) of the module's law; batched like
    the package (``kp``, ``kd`` may be (*batch, 1) per loop).

    Parameters
    ----------
    package : module
        The generated floating package (contact_jacobian, nonlinear_effects,
        contact_dynamics).
    contacts : ContactSet
        Its contacts (``ContactSimulator(...).contacts``).
    q_nominal : (nq,) or (*batch, nq)
        The nominal posture; its joint angles q̄_j are the PD's set point.
    kp, kd : float or (n,)
        PD gains [N m/rad], [N m s/rad].
    balance_friction : bool
        Pass 2 of λ_d (tangential forces scaled with the normal ones).
    redistribute : bool
        Re-split the predicted contact forces at each call (see the module).
    normal : (3,)
        The ground's unit normal in the world.
    params : dict
        The package's runtime parameters (solo12: ``g``), as the plant's.
    """

    package: ModuleType
    contacts: ContactSet
    q_nominal: np.ndarray
    kp: float | np.ndarray = 4.0
    kd: float | np.ndarray = 0.2
    balance_friction: bool = True
    redistribute: bool = True
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    params: dict = field(default_factory=dict)

    def contact_forces(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """λ_d (*batch, m) at (q, v), in each contact's frame (the feedforward's)."""
        return self._forces(q, np.asarray(self.package.contact_jacobian(q)),
                            np.asarray(self.package.nonlinear_effects(q, v, **self.params)))

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        jac = np.asarray(self.package.contact_jacobian(q))
        h = np.asarray(self.package.nonlinear_effects(q, v, **self.params))
        lam = self._forces(q, jac, h)
        q_bar = np.asarray(self.q_nominal)[..., 7:]
        feedforward = h[..., 6:] - np.einsum("...ij,...i->...j", jac[..., 6:], lam)
        tau = feedforward + self.kp * (q_bar - q[..., 7:]) - self.kd * v[..., 6:]
        if not self.redistribute:
            return tau
        full = np.zeros((*tau.shape[:-1], tau.shape[-1] + 6))
        full[..., 6:] = tau
        predicted = np.asarray(self.package.contact_dynamics(q, v, full, **self.params)[1])
        wrench = np.einsum("...ij,...i->...j", jac[..., :6], predicted)      # J_bᵀ λ₀
        better = self._forces(q, jac, wrench)
        return tau - np.einsum("...ij,...i->...j", jac[..., 6:], better - predicted)

    def _forces(self, q: np.ndarray, jac: np.ndarray, wrench: np.ndarray) -> np.ndarray:
        """The least-norm λ with J_bᵀ λ = ``wrench[..., :6]``; with ``balance_friction``,
        re-weighted so that the tangential forces scale with the normal ones."""
        a = np.swapaxes(jac[..., :6], -1, -2)                        # J_bᵀ, (6, m)
        lam = _weighted_least_norm(a, wrench[..., :6], None)
        if not self.balance_friction:
            return lam
        return _weighted_least_norm(a, wrench[..., :6], self._weight_inverse(q, lam))

    def _weight_inverse(self, q: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """W⁻¹ (*batch, m, m), block diagonal: Rᵀ (nnᵀ + s² (1 − nnᵀ)) R per force, s the
        contact's normal force in ``lam`` over the mean normal force (floored at 1e-3)."""
        n = np.asarray(self.normal, dtype=float)
        normal = self.contacts.world_forces(q, lam) @ n                 # (*batch, k)
        mean = np.abs(normal).mean(axis=-1, keepdims=True)
        scale = np.maximum(normal, 1e-3 * mean) / np.where(mean > 0, mean, 1.0)
        along = np.outer(n, n)
        world = along + scale[..., None, None] ** 2 * (np.eye(3) - along)
        rotations = self.contacts.poses(q)[..., :3, :3]
        local = np.swapaxes(rotations, -1, -2) @ world @ rotations    # (*batch, k, 3, 3)
        m = self.contacts.rows
        out = np.zeros((*local.shape[:-3], m, m))
        r = 0
        for i, kind in enumerate(self.contacts.kinds):
            if kind == "6d":
                out[..., r:r + 3, r:r + 3] = np.eye(3)
                r += 3
            out[..., r:r + 3, r:r + 3] = local[..., i, :, :]
            r += 3
        return out


def _weighted_least_norm(a: np.ndarray, b: np.ndarray, w_inv: np.ndarray | None
                         ) -> np.ndarray:
    """argmin λᵀ W λ subject to a λ = b: W⁻¹ aᵀ (a W⁻¹ aᵀ)⁻¹ b (W = 1 when None)."""
    a_w = a if w_inv is None else a @ w_inv
    y = np.linalg.solve(a_w @ np.swapaxes(a, -1, -2), b[..., None])
    return (np.swapaxes(a_w, -1, -2) @ y)[..., 0]


def standing_configuration(package: ModuleType, contacts: ContactSet,
                           joint_angles: np.ndarray, ground: float = 0.0) -> np.ndarray:
    """q (nq,) with ``joint_angles``, the base level (quaternion (0, 0, 0, 1)) above the
    world origin, at the height where the contact frames' mean height is ``ground``."""
    q = np.asarray(package.neutral(), dtype=float).copy()
    q[7:] = joint_angles
    q[2] = ground - contacts.positions(q)[..., 2].mean()
    return q
