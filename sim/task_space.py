"""Closed-loop task-space simulation: the generated ``task_fntsm_torque`` on the generated
forward dynamics, tracking a tool-space reference such as :class:`ToolCircle`.

The law is :mod:`codegen.task_control`'s (the tool origin's world position, the damped
pseudo-inverse); its gains are :class:`~codegen.task_gains.TaskGains`.

Integration, as :class:`sim.simulate.Simulator`: fixed-step RK4 with the controller
sampled and held (zero-order hold): τ is computed once at the start of each step from the
sampled state and reference, clipped to the torque limits when given, and held over the
four RK4 stages; the step is the control period. Two kernels:

- ``"c"``: the generated stepping kernel ``<robot>_simulate_task_fntsm`` of
  ``<robot>_simulate.c`` (``templates/c/simulate.c.j2``, the joint-space laws' kernel with
  the tool position's references), compiled into the kanegen cache
  (:func:`sim.simulate.build_kernel`) and called once per run through ctypes; one loop;
- ``"python"``: a loop over steps in Python, each step calling the package's compiled
  functions once for τ and once for the RK4 step (:func:`sim.rk4.rk4_step`); a leading
  batch axis of ``q0`` runs many loops in the same calls (the generated functions take
  batches).

``"auto"`` (the default) takes the C kernel for one loop and the Python loop for a batch.
The batched SIMD kernel and ``kanegen sweep`` run the joint-space laws only.

Everything is in SI units, positions in the world (base) frame.
"""

from __future__ import annotations

import ctypes
import importlib
import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from codegen.task_gains import TASK_FUNCTION, TASK_LAWS, TaskGains, task_gains_size
from sim.rk4 import rk4_step
from sim.simulate import build_kernel

__all__ = ["KERNELS", "PLANES", "TaskDiverged", "TaskTrajectory", "ToolCircle",
           "simulate_task"]

#: The stepping kernels :func:`simulate_task` can use.
KERNELS = ("auto", "c", "python")
(_LAW,) = TASK_LAWS

#: Plane name → the two world axes (indices) spanning it, in the circle's order.
PLANES = {"xy": (0, 1), "yz": (1, 2), "xz": (0, 2)}
#: ``reference(t) -> (x_ref, xd_ref, xdd_ref)``, each (len(t), 3), metres.
TaskReference = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


class TaskDiverged(RuntimeError):
    """The task-space loop's state became non-finite at sample ``step`` (time ``time``)."""

    def __init__(self, step: int, time: float) -> None:
        super().__init__(f"task-space simulation diverged: the state is not finite at step "
                         f"{step} (t = {time:.6g} s); reduce dt, the gains or raise damping")
        self.step = step
        self.time = time


@dataclass(frozen=True)
class ToolCircle:
    """A circle for the tool origin, in the world frame:

    ``x(t) = centre + radius (cos(ωt + φ) u + sin(ωt + φ) v)``, ω = 2π·frequency, u and v
    the world axes of ``plane`` (``"xy"``: u = x, v = y).

    Attributes
    ----------
    centre
        Its centre [m] (3).
    radius
        [m], > 0.
    frequency
        Revolutions per second [Hz], ≥ 0.
    plane
        ``"xy"``, ``"yz"`` or ``"xz"``.
    phase
        φ [rad] at t = 0.
    """

    centre: Sequence[float]
    radius: float
    frequency: float
    plane: str = "xy"
    phase: float = 0.0

    def __post_init__(self) -> None:
        centre = np.asarray(self.centre, dtype=float)
        if centre.shape != (3,) or not np.all(np.isfinite(centre)):
            raise ValueError(f"ToolCircle.centre: expected 3 finite numbers [m], got "
                             f"{self.centre!r}")
        for name, low in (("radius", 0.0), ("frequency", 0.0)):
            value = getattr(self, name)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value) or value < low
                    or (name == "radius" and value == 0)):
                need = "> 0 [m]" if name == "radius" else ">= 0 [Hz]"
                raise ValueError(f"ToolCircle.{name}: must be a finite number {need}, "
                                 f"got {value!r}")
        if self.plane not in PLANES:
            raise ValueError(f"ToolCircle.plane: must be one of {', '.join(PLANES)}, got "
                             f"{self.plane!r}")

    @classmethod
    def starting_at(cls, point: Sequence[float], radius: float, frequency: float,
                    plane: str = "xy") -> ToolCircle:
        """The circle through ``point`` at t = 0 (φ = 0: the centre is ``point − radius u``)."""
        if plane not in PLANES:
            raise ValueError(f"ToolCircle.plane: must be one of {', '.join(PLANES)}, got "
                             f"{plane!r}")
        centre = np.array(point, dtype=float)
        centre[PLANES[plane][0]] -= radius
        return cls(tuple(centre), radius, frequency, plane)

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, ẋ, ẍ) at times ``t``, each (len(t), 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2 * math.pi * self.frequency
        angle = w * t + self.phase
        cos, sin = np.cos(angle), np.sin(angle)
        iu, iv = PLANES[self.plane]
        x = np.tile(np.asarray(self.centre, dtype=float), (len(t), 1))
        xd, xdd = np.zeros_like(x), np.zeros_like(x)
        r = self.radius
        x[:, iu] += r * cos
        x[:, iv] += r * sin
        xd[:, iu], xd[:, iv] = -r * w * sin, r * w * cos
        xdd[:, iu], xdd[:, iv] = -r * w * w * cos, -r * w * w * sin
        return x, xd, xdd


@dataclass(frozen=True)
class TaskTrajectory:
    """A task-space closed loop's samples (batch axes after time, as ``q0``'s).

    Attributes
    ----------
    t
        (N + 1,) times [s].
    q, qd
        (N + 1, ..., n) joint positions and velocities.
    tau
        (N, ..., n) the torque held over each step.
    x, x_ref
        (N + 1, ..., 3) the tool origin and its reference, world frame [m].
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray

    def error(self) -> np.ndarray:
        """‖x − x_ref‖ per sample, (N + 1, ...) [m]."""
        return np.linalg.norm(self.x - self.x_ref, axis=-1)

    def max_error(self, after: float = 0.0) -> float:
        """The largest ‖x − x_ref‖ at t ≥ ``after`` (over the batch too) [m]."""
        return float(np.max(self.error()[self.t >= after - 1e-12]))


def _package(robot: str | ModuleType) -> ModuleType:
    package = importlib.import_module(f"generated.{robot}") if isinstance(robot, str) else robot
    if not hasattr(package, TASK_FUNCTION):
        name = getattr(package, "__name__", repr(package))
        raise ValueError(f"{name} has no {TASK_FUNCTION}: it is generated for fixed-base "
                         "serial arms of 3 joints or more with a tool frame; regenerate the "
                         "package with `kanegen generate ROBOT`")
    return package


def simulate_task(robot: str | ModuleType, q0, qd0, reference: TaskReference,
                  gains: TaskGains, dt: float, duration: float,
                  tau_limit: float | Sequence[float] | None = None,
                  plant_params: dict[str, float] | None = None, kernel: str = "auto",
                  **params: float) -> TaskTrajectory:
    """Run ``task_fntsm_torque`` in closed loop on the package's forward dynamics.

    Parameters
    ----------
    robot
        A shipped robot's name (``generated.<robot>``) or a generated package module.
    q0, qd0
        Initial state, (..., n): a leading batch shape runs many loops at once.
    reference
        ``reference(t) -> (x_ref, xd_ref, xdd_ref)``, e.g. a :class:`ToolCircle`.
    gains
        :class:`~codegen.task_gains.TaskGains`.
    dt, duration
        The step (= control period) and the simulated time [s]; N = round(duration/dt).
    tau_limit
        |τ| clip per joint (a scalar or n values), or None.
    plant_params
        The plant's runtime parameters where they differ from the controller's (model
        error, e.g. ``{"g": 10.3}``); None: the plant is the model.
    kernel
        ``"c"`` (one loop), ``"python"`` or ``"auto"`` (C for one loop, Python for a
        batch): see the module docstring.
    params
        The controller's runtime parameters, by name (and the plant's, unless
        ``plant_params``).

    Raises
    ------
    TaskDiverged
        At the first step whose state is not finite.
    """
    package = _package(robot)
    if not isinstance(gains, TaskGains):
        raise ValueError(f"simulate_task: gains must be TaskGains, got {type(gains).__name__}; "
                         "pass TaskGains(c=..., beta=..., k=...)")
    if not (dt > 0 and duration > 0 and math.isfinite(dt) and math.isfinite(duration)):
        raise ValueError(f"simulate_task: dt and duration must be finite and > 0, got "
                         f"dt={dt!r}, duration={duration!r}")
    n = package.DOF
    q = np.array(q0, dtype=float)
    qd = np.array(np.broadcast_to(np.asarray(qd0, dtype=float), q.shape))
    if q.shape[-1:] != (n,):
        raise ValueError(f"simulate_task: q0 must have {n} values per state, got shape "
                         f"{q.shape}")
    batch = q.shape[:-1]
    steps = max(1, round(duration / dt))
    t = dt * np.arange(steps + 1)
    x_ref, xd_ref, xdd_ref = (np.asarray(a, dtype=float) for a in reference(t))
    gain_vector = np.ascontiguousarray(np.broadcast_to(gains.vector(), (*batch, task_gains_size())))
    plant = {**params, **(plant_params or {})}
    limit = None if tau_limit is None else np.broadcast_to(np.asarray(tau_limit, float), (n,))

    if kernel not in KERNELS:
        raise ValueError(f"simulate_task: kernel must be one of {', '.join(KERNELS)}, got "
                         f"{kernel!r}")
    if kernel == "c" and batch:
        raise ValueError("simulate_task: the C kernel runs one loop; give q0 of shape (n,) or "
                         "kernel='python' for a batch")
    if kernel == "c" or (kernel == "auto" and not batch):
        qs, qds, taus = _run_c(package, q, qd, (x_ref, xd_ref, xdd_ref), gain_vector, steps,
                               dt, limit, params, plant)
    else:
        qs, qds, taus = _run_python(package, q, qd, (x_ref, xd_ref, xdd_ref), gain_vector,
                                    steps, dt, limit, params, plant)
    pose = package.forward_kinematics(np.ascontiguousarray(qs), **_kinematic(package, plant))
    x = pose[..., :3, 3]
    refs = np.broadcast_to(x_ref.reshape((steps + 1,) + (1,) * len(batch) + (3,)), x.shape)
    return TaskTrajectory(t, qs, qds, taus, x, np.array(refs))


def _run_python(package: ModuleType, q: np.ndarray, qd: np.ndarray, refs, gain_vector,
                steps: int, dt: float, limit, params: dict, plant: dict):
    """The Python loop over steps (batched over q's leading axes): (q, q̇, τ) samples."""
    n, batch = q.shape[-1], q.shape[:-1]
    x_ref, xd_ref, xdd_ref = refs

    def at(array: np.ndarray, k: int) -> np.ndarray:
        return np.ascontiguousarray(np.broadcast_to(array[k], (*batch, array.shape[-1])))

    qs = np.empty((steps + 1, *batch, n))
    qds = np.empty_like(qs)
    taus = np.empty((steps, *batch, n))
    qs[0], qds[0] = q, qd
    state = np.concatenate([q, qd], axis=-1)
    for k in range(steps):
        tau = package.task_fntsm_torque(np.ascontiguousarray(state[..., :n]),
                                        np.ascontiguousarray(state[..., n:]),
                                        at(x_ref, k), at(xd_ref, k), at(xdd_ref, k),
                                        gain_vector, **params)
        if limit is not None:
            tau = np.clip(tau, -limit, limit)
        state = rk4_step(package, state, np.ascontiguousarray(tau), dt, **plant)
        if not np.all(np.isfinite(state)):
            raise TaskDiverged(k + 1, (k + 1) * dt)
        taus[k] = tau
        qs[k + 1], qds[k + 1] = state[..., :n], state[..., n:]
    return qs, qds, taus


_entries: dict[Path, Callable[..., int]] = {}
_lock = threading.Lock()
_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


def _entry(package: ModuleType):
    """``<robot>_simulate_task_fntsm`` of the package's compiled kernel (built once)."""
    folder, manifest = Path(package.PACKAGE.folder), package.PACKAGE.manifest
    with _lock:
        fn = _entries.get(folder)
        if fn is None:
            library = ctypes.CDLL(str(build_kernel(folder, manifest)))
            fn = getattr(library, f"{manifest.robot}_simulate_{_LAW}")
            fn.argtypes = [ctypes.c_long, ctypes.c_double, *[_DOUBLE_P] * 14,
                           ctypes.POINTER(ctypes.c_long)]
            fn.restype = ctypes.c_int
            _entries[folder] = fn
        return fn


def _parameters(package: ModuleType, values: dict[str, float]) -> np.ndarray:
    """The runtime parameter vector: the defaults, updated by name."""
    manifest = package.PACKAGE.manifest
    names = list(manifest.param_names)
    p = np.array(manifest.param_defaults, dtype=float)
    for name, value in values.items():
        if name not in names:
            raise ValueError(f"simulate_task: {manifest.robot} has no runtime parameter "
                             f"{name!r}; its parameters are {', '.join(names) or 'none'}")
        p[names.index(name)] = float(value)
    return p if p.size else np.zeros(1)


def _run_c(package: ModuleType, q: np.ndarray, qd: np.ndarray, refs, gain_vector,
           steps: int, dt: float, limit, params: dict, plant: dict):
    """One loop in the generated C kernel: (q, q̇, τ) samples."""
    fn = _entry(package)
    n = q.shape[-1]

    def ptr(array):
        return None if array is None else array.ctypes.data_as(_DOUBLE_P)

    inputs = [np.ascontiguousarray(a, dtype=float) for a in (q, qd, *refs, gain_vector)]
    p_ctrl, p_plant = _parameters(package, params), _parameters(package, plant)
    limit = None if limit is None else np.ascontiguousarray(limit, dtype=float)
    t = np.empty(steps + 1)
    qs, qds, taus = (np.empty((steps + 1, n)) for _ in range(3))
    bad = ctypes.c_long(-1)
    status = fn(steps, dt, *map(ptr, inputs[:5]), None, ptr(inputs[5]), ptr(p_ctrl),
                ptr(p_plant), ptr(limit), ptr(t), ptr(qs), ptr(qds), ptr(taus),
                ctypes.byref(bad))
    if status != 0:
        raise TaskDiverged(int(bad.value), bad.value * dt)
    return qs, qds, taus[:steps]


def _kinematic(package: ModuleType, params: dict[str, float]) -> dict[str, float]:
    """The runtime parameters ``forward_kinematics`` takes (only those it reads)."""
    try:
        manifest = package.PACKAGE.manifest
        function = next(f for f in manifest.functions if f.name == "forward_kinematics")
    except (AttributeError, StopIteration):
        return params
    return params if any(arg.name == "p" for arg in function.inputs) else {}
