"""Pinocchio at one state, on the model :mod:`sim.pinocchio_model` builds through
Pinocchio's own API (independent of kanegen's kinematics)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from sim.pinocchio_model import pinocchio_model

__all__ = ["dynamics", "pinocchio_model"]


def dynamics(model: pin.Model, q, qd, qdd) -> dict[str, np.ndarray]:
    """M, C, G, h, τ and q̈ = aba(q, q̇, τ) from Pinocchio at one state."""
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    tau = pin.rnea(model, data, q, qd, qdd).copy()
    return {
        "M": mass,
        "C": pin.computeCoriolisMatrix(model, data, q, qd).copy(),
        "G": pin.computeGeneralizedGravity(model, data, q).copy(),
        "h": pin.nonLinearEffects(model, data, q, qd).copy(),
        "tau": tau,
        "qdd": pin.aba(model, data, q, qd, tau).copy(),
    }
