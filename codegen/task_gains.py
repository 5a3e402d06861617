"""Numeric gains of the task-space FNTSM law: the contract between generator and runtime.

Stdlib and numpy only (no SymPy), like :mod:`codegen.gains`: the symbolic law
(:mod:`codegen.task_control`) and its program read the layout from here, and so does the
runtime (:mod:`sim.task_space`), which builds the ``gains`` input of the generated
``task_fntsm_torque`` with :meth:`TaskGains.vector`. The law and its conventions are
documented in :mod:`codegen.task_control`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: The generated function's name.
TASK_FUNCTION = "task_fntsm_torque"
#: Task-space law name → generated function (the C kernel's ``<robot>_simulate_<law>``).
TASK_LAWS = {"task_fntsm": TASK_FUNCTION}
#: Rows of the task: the tool origin's position in the world (base) frame.
TASK_ROWS = 3
#: The smallest arm the law is generated for (3 rows need 3 joints).
MIN_DOF = 3
TASK_GAINS_LAYOUT = ("[c (3), beta (3), k (3), phi (3), p, q, r, damping, null_damping]")
TASK_SWITCHING = ("sign", "sat")


def task_gains_size() -> int:
    """Length of the ``gains`` input of ``task_fntsm_torque``: 4·3 + 5 = 17."""
    return 4 * TASK_ROWS + 5


@dataclass(frozen=True)
class TaskGains:
    """Gains of the task-space FNTSM law (numeric, validated, flattened by :meth:`vector`).

    Errors are the tool origin's, in metres and m/s, per world axis x, y, z.

    Attributes
    ----------
    c, beta, k, phi
        Per-axis c [m^(1 − p/q) s^(p/q)], β [m^(1 − r)], K [m/s²] and boundary-layer widths
        φ [m]: 3 floats, or one scalar broadcast to the three axes; c, β, K > 0.
    p, q
        Positive odd integers with q < p < 2q (exponent p/q of E2).
    r
        Exponent of the fast term β sig(E1)^r, r > 1.
    switching
        ``"sign"``: K sgn(s) (φ ignored); ``"sat"``: K sat(s/φ), needs every φ > 0.
    damping
        λ ≥ 0 [m] of the damped pseudo-inverse J⁺ = Jᵀ(J Jᵀ + λ² I)⁻¹; with λ > 0,
        ‖J⁺‖ ≤ 1/(2λ) everywhere, singularities included; λ = 0 is the exact right
        pseudo-inverse, unbounded at a singularity.
    null_damping
        k_n ≥ 0 [1/s], the damping of the joint motion the task does not see,
        −(I − J⁺J) k_n q̇ (redundant arms, n > 3).
    """

    c: float | Sequence[float]
    beta: float | Sequence[float]
    k: float | Sequence[float]
    phi: float | Sequence[float] = 0.0
    p: int = 5
    q: int = 3
    r: float = 3.0
    switching: str = "sign"
    damping: float = 0.02
    null_damping: float = 10.0

    def _axes(self, name: str) -> np.ndarray:
        value = getattr(self, name)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"TaskGains.{name}: expected a number or a sequence of "
                             f"{TASK_ROWS} numbers, got {value!r}") from None
        if array.ndim == 0:
            array = np.full(TASK_ROWS, float(array))
        if array.shape != (TASK_ROWS,):
            raise ValueError(f"TaskGains.{name}: expected {TASK_ROWS} values (x, y, z) or a "
                             f"scalar, got shape {array.shape}; give one value per axis")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"TaskGains.{name}: values must be finite, got {array.tolist()}")
        return array

    @staticmethod
    def _nonnegative(name: str, value: object) -> float:
        if (isinstance(value, bool) or not isinstance(value, numbers.Real)
                or not math.isfinite(value) or value < 0):
            raise ValueError(f"TaskGains.{name}: must be a finite number >= 0, got {value!r}")
        return float(value)

    def validate(self) -> None:
        """Raise ``ValueError`` naming the first bad field and how to fix it."""
        for name in ("p", "q"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
                    or value <= 0 or value % 2 == 0):
                raise ValueError(f"TaskGains.{name}: must be a positive odd integer, got "
                                 f"{value!r} (e.g. p=5, q=3)")
        if not self.q < self.p < 2 * self.q:
            raise ValueError(f"TaskGains.p: need q < p < 2q so that 1 < p/q < 2, got "
                             f"p={self.p}, q={self.q}; choose e.g. p=5, q=3")
        if (isinstance(self.r, bool) or not isinstance(self.r, numbers.Real)
                or not math.isfinite(self.r) or self.r <= 1):
            raise ValueError(f"TaskGains.r: must be a finite number > 1, got {self.r!r}")
        for name in ("c", "beta", "k"):
            array = self._axes(name)
            if np.any(array <= 0):
                raise ValueError(f"TaskGains.{name}: every value must be > 0, got "
                                 f"{array.tolist()}")
        phi = self._axes("phi")
        if not isinstance(self.switching, str) or self.switching not in TASK_SWITCHING:
            raise ValueError(f"TaskGains.switching: must be one of {', '.join(TASK_SWITCHING)}, "
                             f"got {self.switching!r}")
        if self.switching == "sat" and np.any(phi <= 0):
            raise ValueError(f"TaskGains.phi: switching 'sat' needs every phi > 0 (boundary-"
                             f"layer width, m), got {phi.tolist()}; set phi or use "
                             f"switching='sign'")
        self._nonnegative("damping", self.damping)
        self._nonnegative("null_damping", self.null_damping)

    def vector(self) -> np.ndarray:
        """The ``gains`` input, shape (17,): ``[c (3), beta (3), k (3), phi (3), p, q, r,
        damping, null_damping]``; φ is written as 0 (sgn) when ``switching == "sign"``."""
        self.validate()
        phi = np.zeros(TASK_ROWS) if self.switching == "sign" else self._axes("phi")
        return np.concatenate([
            self._axes("c"), self._axes("beta"), self._axes("k"), phi,
            [float(self.p), float(self.q), float(self.r), float(self.damping),
             float(self.null_damping)],
        ])
