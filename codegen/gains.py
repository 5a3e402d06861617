"""Numeric gains of the control laws: the contract between generator and runtime.

Stdlib and numpy only (no SymPy): the symbolic laws (:mod:`codegen.control`) and the
generated function set read the layout and program names from here, and so does the
runtime (:mod:`sim.simulate`), which builds the ``gains`` input of the generated
``ntsm_torque``/``fntsm_torque`` with :meth:`Gains.vector` and of the baselines
``computed_torque``/``pd_gravity`` with :meth:`PDGains.vector`. The laws and their
conventions are documented in :mod:`codegen.control`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: Law name → generated function name: the paper's sliding-mode laws (gains: :class:`Gains`).
PROGRAMS = {"ntsm": "ntsm_torque", "fntsm": "fntsm_torque"}
#: The baselines (gains: :class:`PDGains`): computed torque, PD + gravity compensation.
BASELINES = {"computed_torque": "computed_torque", "pd_gravity": "pd_gravity"}
#: Every law the simulation kernel runs, law name → generated function name.
LAW_FUNCTIONS = {**PROGRAMS, **BASELINES}
#: The generated functions the kernel's adaptive FNTSM calls (``sim/adaptive_fntsm.py``):
#: a package with all of them (and ``forward_dynamics``) gets ``<robot>_simulate_adaptive_fntsm``.
ADAPTIVE_FUNCTIONS = ("fntsm_torque", "base_passivity_regressor", "mass_matrix")
PD_GAINS_LAYOUT = "[kp (n), kd (n)]"
SWITCHING = ("sign", "sat", "mass-scaled")
UNITS = {"rad": 1.0, "deg": 180.0 / math.pi}
GAINS_LAYOUT = "[c (n), beta (n), k (n), phi (n), p, q, r, mass_scaled, error_scale]"


def gains_size(dof: int) -> int:
    """Length of the ``gains`` input: 4n + 5."""
    return 4 * dof + 5


# ---------------------------------------------------------------------------
# Numeric gains
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Gains:
    """Gains of the NTSM/FNTSM laws (numeric, validated, flattened by :meth:`vector`).

    Attributes
    ----------
    c, beta, k, phi
        Diagonals of c, β, K and the boundary-layer widths φ: n floats, or one
        scalar broadcast to every joint. β is ignored by NTSM.
    p, q
        Positive odd integers with q < p < 2q (exponent p/q of E2).
    r
        Exponent of the fast term β sig(E1)^r, r > 1 (ignored by NTSM).
    switching
        ``"sign"``: K sgn(s) (φ ignored); ``"sat"``: K sat(s/φ), needs φ > 0;
        ``"mass-scaled"``: M K sw(s), with sw = sat(s/φ) where φ > 0, else sgn(s).
    units
        ``"rad"`` (κ = 1) or ``"deg"`` (κ = 180/π): the unit of the errors the gains
        were tuned for. The inputs and τ stay in radians and SI units.
    """

    c: float | Sequence[float]
    beta: float | Sequence[float]
    k: float | Sequence[float]
    phi: float | Sequence[float] = 0.0
    p: int = 5
    q: int = 3
    r: float = 3.0
    switching: str = "sign"
    units: str = "rad"

    def _diagonal(self, name: str, dof: int) -> np.ndarray:
        value = getattr(self, name)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"Gains.{name}: expected a number or a sequence of {dof} numbers, "
                             f"got {value!r}") from None
        if array.ndim == 0:
            array = np.full(dof, float(array))
        if array.shape != (dof,):
            raise ValueError(f"Gains.{name}: expected {dof} values (one per joint) or a scalar, "
                             f"got shape {array.shape}; give one value per joint of the robot")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"Gains.{name}: values must be finite, got {array.tolist()}")
        return array

    def validate(self, dof: int) -> None:
        """Raise ``ValueError`` naming the first bad field and how to fix it."""
        for name in ("p", "q"):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
                    or value <= 0 or value % 2 == 0):
                raise ValueError(f"Gains.{name}: must be a positive odd integer, got {value!r} "
                                 f"(e.g. p=5, q=3)")
        if not self.q < self.p < 2 * self.q:
            raise ValueError(f"Gains.p: need q < p < 2q so that 1 < p/q < 2, got p={self.p}, "
                             f"q={self.q}; choose e.g. p=5, q=3")
        if (isinstance(self.r, bool) or not isinstance(self.r, numbers.Real)
                or not math.isfinite(self.r) or self.r <= 1):
            raise ValueError(f"Gains.r: must be a finite number > 1, got {self.r!r}")
        for name in ("c", "beta", "k"):
            array = self._diagonal(name, dof)
            if np.any(array <= 0):
                raise ValueError(f"Gains.{name}: every value must be > 0, got {array.tolist()}")
        phi = self._diagonal("phi", dof)
        if not isinstance(self.switching, str) or self.switching not in SWITCHING:
            raise ValueError(f"Gains.switching: must be one of {', '.join(SWITCHING)}, "
                             f"got {self.switching!r}")
        if self.switching == "sat" and np.any(phi <= 0):
            raise ValueError(f"Gains.phi: switching 'sat' needs every phi > 0 (boundary-layer "
                             f"width), got {phi.tolist()}; set phi or use switching='sign'")
        if not isinstance(self.units, str) or self.units not in UNITS:
            raise ValueError(f"Gains.units: must be one of {', '.join(UNITS)}, "
                             f"got {self.units!r}")

    def vector(self, dof: int) -> np.ndarray:
        """The ``gains`` input, shape (4n + 5,): ``[c, beta, k, phi, p, q, r, mass_scaled,
        error_scale]``; φ is written as 0 (sgn) when ``switching == "sign"``."""
        self.validate(dof)
        phi = self._diagonal("phi", dof)
        if self.switching == "sign":
            phi = np.zeros(dof)
        mass_scaled = 1.0 if self.switching == "mass-scaled" else 0.0
        return np.concatenate([
            self._diagonal("c", dof), self._diagonal("beta", dof), self._diagonal("k", dof), phi,
            [float(self.p), float(self.q), float(self.r), mass_scaled, UNITS[self.units]],
        ])


#: Section 4 of the paper (Qianjiang-1 joints 2 and 3); errors taken in degrees, the
#: unit of the paper's experiment (with radians the β sig(E1)^r term is negligible).
PAPER_GAINS = Gains(c=(55.0, 58.0), beta=(22.0, 15.0), k=(10.0, 10.0), p=5, q=3, r=3.0,
                    switching="sign", units="deg")


@dataclass(frozen=True)
class PDGains:
    """Gains of the baselines ``computed_torque`` and ``pd_gravity`` (validated, flattened
    by :meth:`vector`): with e1 = q_ref − q, e2 = q̇_ref − q̇,

    - computed torque τ = M (q̈_ref + K_d e2 + K_p e1) + C q̇ + G (+ τ_f), so that
      ë1 + K_d ė1 + K_p e1 = 0 with the exact model;
    - PD + gravity τ = K_p e1 + K_d e2 + G (no velocity feed-forward of the model).

    Attributes
    ----------
    kp, kd
        Diagonals of K_p [1/s² for computed torque, N m/rad for PD + G] and K_d [1/s,
        N m s/rad]: n floats, or one scalar broadcast to every joint; every value > 0.
    """

    kp: float | Sequence[float]
    kd: float | Sequence[float]

    def _diagonal(self, name: str, dof: int) -> np.ndarray:
        value = getattr(self, name)
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"PDGains.{name}: expected a number or a sequence of {dof} "
                             f"numbers, got {value!r}") from None
        if array.ndim == 0:
            array = np.full(dof, float(array))
        if array.shape != (dof,):
            raise ValueError(f"PDGains.{name}: expected {dof} values (one per joint) or a "
                             f"scalar, got shape {array.shape}; give one value per joint")
        if not np.all(np.isfinite(array)) or np.any(array <= 0):
            raise ValueError(f"PDGains.{name}: every value must be finite and > 0, got "
                             f"{array.tolist()}")
        return array

    def validate(self, dof: int) -> None:
        """Raise ``ValueError`` naming the first bad field and how to fix it."""
        self._diagonal("kp", dof)
        self._diagonal("kd", dof)

    def vector(self, dof: int) -> np.ndarray:
        """The ``gains`` input of the baselines, shape (2n,): ``[kp (n), kd (n)]``."""
        return np.concatenate([self._diagonal("kp", dof), self._diagonal("kd", dof)])


def gains_class(law: str) -> type:
    """The gains a law takes: :class:`Gains` (NTSM, FNTSM) or :class:`PDGains` (baselines)."""
    if law not in LAW_FUNCTIONS:
        raise ValueError(f"law must be one of {', '.join(LAW_FUNCTIONS)}, got {law!r}")
    return Gains if law in PROGRAMS else PDGains


def law_gains_size(law: str, dof: int) -> int:
    """Length of the ``gains`` input of ``law``: 4n + 5 (NTSM, FNTSM) or 2n (baselines)."""
    return gains_size(dof) if gains_class(law) is Gains else 2 * dof


def check_gains(law: str, gains) -> None:
    """Raise ``ValueError`` (one line naming the fix) unless ``gains`` is ``law``'s kind."""
    kind = gains_class(law)
    if not isinstance(gains, kind):
        example = ("PDGains(kp=..., kd=...)" if kind is PDGains
                   else "Gains(c=..., beta=..., k=...)")
        raise ValueError(f"law {law!r} takes {kind.__name__} gains, got "
                         f"{type(gains).__name__}; pass {example}")
