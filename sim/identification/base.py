"""The base (identifiable) parameters as the identification tools use them: numbers.

One implementation: :func:`codegen.base_parameters.base_parameters` (Gautier's numerical
rank, the regrouping K exact where it can be; the generated ``base_regressor`` and
``base_parameters`` come from it). Here its K is evaluated at the description's runtime
parameter values, and each joint's structurally nonzero base columns are recorded (the
rows of Y are upper block triangular: joint j's torque involves only the links from j
on), so that the least squares skip the zeros.

    W π = W₁ (π₁ + K π₂) = W₁ π_b,     W₁ = Y[:, independent].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp

from codegen.base_parameters import base_parameters as derive_base
from codegen.regressor import derive_regressor
from codegen.robot import Robot


@dataclass(frozen=True)
class BaseParameters:
    """π_b = π[independent] + K π[dependent].

    Attributes
    ----------
    independent, dependent
        Indices into π of the b base columns and of the P − b regrouped ones.
    K
        (b, P − b) regrouping matrix (at the runtime parameters' default values).
    tol
        The rank tolerance on |R_kk| of the scaled random-state stack.
    names
        The base parameters' names: the standard parameter, ``+ ...`` when regrouped.
    live
        (n, b) whether base column k of joint j's row is not structurally zero.
    exact
        Whether K is exact (rational in the geometry) rather than least squares.
    """

    independent: np.ndarray
    dependent: np.ndarray
    K: np.ndarray
    tol: float
    names: tuple[str, ...]
    live: np.ndarray
    exact: bool = True

    @property
    def size(self) -> int:
        return len(self.independent)

    def of(self, pi: np.ndarray) -> np.ndarray:
        """π_b of standard parameters π (P,) or (..., P)."""
        pi = np.asarray(pi, dtype=float)
        return pi[..., self.independent] + pi[..., self.dependent] @ self.K.T

    def regressor(self, Y: np.ndarray) -> np.ndarray:
        """The base regressor Y_b: the independent columns of Y (..., P) → (..., b)."""
        return Y[..., self.independent]

    def expression(self, k: int, names: tuple[str, ...], digits: int = 4) -> str:
        """π_b[k] as text: ``link2.Izz + 0.3 link3.m - ...``."""
        terms = [names[self.independent[k]]]
        for j, coefficient in zip(self.dependent, self.K[k], strict=True):
            if abs(coefficient) > 1e-12:
                terms.append(f"{'-' if coefficient < 0 else '+'} "
                             f"{abs(coefficient):.{digits}g} {names[j]}")
        return " ".join(terms)


def of_robot(robot: Robot) -> BaseParameters:
    """The base parameters of ``robot`` (:func:`codegen.base_parameters.base_parameters`)."""
    reg = derive_regressor(robot)
    base = derive_base(reg.robot, reg)
    values = {p.symbol: p.value for p in reg.robot.runtime_parameters}
    K = np.array(sp.Matrix(base.K).xreplace(values).evalf(17).tolist(), dtype=float) \
        if base.K.shape[0] and base.K.shape[1] else np.zeros(base.K.shape)
    independent = np.array(base.independent, dtype=int)
    dependent = np.array(base.dependent, dtype=int)
    live = np.array([[reg.Y[i, k] != 0 for k in base.independent]
                     for i in range(reg.Y.shape[0])], dtype=bool)
    names = tuple(base.names[j] + (" + ..." if np.any(K[r]) else "")
                  for r, j in enumerate(independent))
    return BaseParameters(independent, dependent, K, base.tolerance, names, live, base.exact)


def base_parameters(model) -> BaseParameters:
    """The base parameters of an :class:`~sim.identification.model.IdentificationModel`
    (computed once per model, from its description)."""
    return model.base
