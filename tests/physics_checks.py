"""Physical identities every model must satisfy, checked at one state."""

from __future__ import annotations

import numpy as np
from tolerances import assert_close

from sim import numeric


def check_physics(evaluate_at, numeric_robot, q, qd, qdd, eps: float = 1e-4) -> None:
    """M SPD; Ṁ − 2C skew (central differences of M along q̇); C(q, 0) = 0;
    h = C q̇ + G + τ_f = RNEA(q, q̇, 0) + τ_f; τ = M q̈ + h = RNEA(q, q̇, q̈) + a q̈ + τ_f
    (joint friction τ_f and armature a of the numeric path; 0 for a rigid arm).

    ``evaluate_at(q, qd, qdd)`` returns a dict with M, C, G, h, tau.
    """
    at = evaluate_at(q, qd, qdd)
    mass = at["M"]
    assert_close(mass, mass.T, 1e-12, "M symmetric")
    assert np.linalg.eigvalsh(mass).min() > 0, "M not positive definite"
    # Ṁ along q̇ by the five-point stencil: truncation O(eps⁴), and M's own rounding
    # (up to ~1e-12 on ill-scaled random chains) enters as ~1.5e-12 / eps, not / 2 eps².
    m_at = {k: evaluate_at(q + k * eps * qd, qd, qdd)["M"] for k in (-2, -1, 1, 2)}
    m_dot = (m_at[-2] - 8 * m_at[-1] + 8 * m_at[1] - m_at[2]) / (12 * eps)
    skew = m_dot - 2 * at["C"]
    assert_close(skew + skew.T, np.zeros_like(skew), 1e-6, "Ṁ − 2C skew")
    assert_close(evaluate_at(q, np.zeros_like(qd), qdd)["C"], np.zeros_like(mass), 1e-14, "C(q,0)")
    friction = numeric.friction_torque(numeric_robot, qd)
    armature = numeric_robot.armature if numeric_robot.armature is not None else 0.0
    assert_close(at["h"], at["C"] @ qd + at["G"] + friction, 1e-10, "h = C q̇ + G + τ_f")
    rnea_h = numeric.rnea(numeric_robot, q, qd, np.zeros_like(qdd))
    assert_close(at["C"] @ qd + at["G"], rnea_h, 1e-10, "C q̇ + G = RNEA(q̈ = 0)")
    assert_close(at["tau"], mass @ qdd + at["h"], 1e-10, "τ = M q̈ + h")
    assert_close(at["tau"], numeric.rnea(numeric_robot, q, qd, qdd) + armature * qdd + friction,
                 1e-10, "τ = RNEA + a q̈ + τ_f")
