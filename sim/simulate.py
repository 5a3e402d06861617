"""Closed-loop simulation of ``M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + F(t)`` under NTSM/FNTSM
or the baselines (computed torque, PD + gravity).

The plant is the generated ``<robot>_forward_dynamics``, the controller the generated
law function (``<robot>_ntsm_torque``, ``<robot>_fntsm_torque``, ``<robot>_computed_torque``,
``<robot>_pd_gravity``: :data:`codegen.gains.LAW_FUNCTIONS`, :mod:`codegen.control`), both
compiled C. The sliding-mode laws take :class:`~codegen.gains.Gains`, the baselines
:class:`~codegen.gains.PDGains`.

Integration. Fixed-step RK4 with the controller sampled and held (zero-order hold):
τ is computed once at the start of each step from the sampled state and reference,
clipped to the torque limits, and held over the four RK4 stages. The RK4 step *is*
the control period, as on a digital controller. An adaptive solver is the wrong
tool here: the sgn(s) switching makes the right-hand side discontinuous on s = 0,
so an error-controlled solver shrinks its step towards zero at every crossing and
stalls; with the hold, the right-hand side within a step is smooth and RK4 is
accurate to O(dt⁴) for the held torque.

The inner loop runs in C: the generated package's ``<robot>_simulate.c`` (rendered at
generation time from ``templates/c/simulate.c.j2``) is a stepping kernel
(``<robot>_simulate_<law>``) that includes the generated ``<robot>.h``, runs the N
steps and writes the trajectory into arrays passed by the caller; it stops with a
status code at the first non-finite state, raised here as :class:`SimulationDiverged`.
It is compiled with the generated ``<robot>.c`` into the kanegen cache
(:func:`sim.toolchain.cached_build`, verified before it is loaded) and called through ctypes
once per simulation, so ctypes' per-call overhead (microseconds) is irrelevant.

Batches. :meth:`Simulator.run_batch` runs K independent loops in one call: W loops
per block in the SIMD lanes of the generated ``<robot>_simulate_batch_<law>``, blocks
across threads, one flag per loop for divergence (:mod:`sim.batch`).

Everything here is in radians and SI units; :meth:`Trajectory.degrees` converts.
"""

from __future__ import annotations

import ctypes
import math
import threading
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from codegen.gains import LAW_FUNCTIONS, PROGRAMS, Gains, PDGains, check_gains
from codegen.manifest import Manifest
from codegen.paths import GENERATED
from sim import batch, toolchain
from sim.batch import BatchResult
from sim.loader import GeneratedPackage, check_fresh, read_manifest
from sim.trajectory import SimulationDiverged, Trajectory

__all__ = [
    "LAWS",
    "PAPER_LAWS",
    "BatchResult",
    "SimulationDiverged",
    "Simulator",
    "Trajectory",
    "simulate",
    "simulator_of",
]

#: The control laws the kernel exposes: the paper's, then the baselines.
LAWS = tuple(LAW_FUNCTIONS)
#: The paper's sliding-mode laws (gains :class:`~codegen.gains.Gains`).
PAPER_LAWS = tuple(PROGRAMS)
FLAGS = (*toolchain.OPT_FLAGS, *toolchain.STRICT_FLAGS)

#: ``reference(t) -> (q_ref, qd_ref, qdd_ref)``, each (len(t), n), radians.
Reference = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
#: ``disturbance(t) -> F``, (len(t), n), N·m or N.
Disturbance = Callable[[np.ndarray], np.ndarray]


# ---------------------------------------------------------------------------
# The compiled kernel
# ---------------------------------------------------------------------------


def _package_folder(robot: str | Path | GeneratedPackage) -> tuple[Path, Manifest]:
    if isinstance(robot, GeneratedPackage):
        return Path(robot.folder), robot.manifest
    folder = Path(robot)
    if not (folder / "manifest.json").is_file():
        folder = GENERATED / str(robot)
    if not (folder / "manifest.json").is_file():
        raise FileNotFoundError(f"no generated folder for {robot!r} (looked for {folder}/"
                                f"manifest.json); run `kanegen generate {robot}`")
    manifest = read_manifest(folder)
    check_fresh(folder, manifest)
    return folder, manifest


def kernel_sources(folder: Path, manifest: Manifest) -> list[Path]:
    """The package's files of the stepping kernel (rendered at generation time)."""
    names = set(manifest.function_names)
    missing = [f for f in ("forward_dynamics", *(LAW_FUNCTIONS[law] for law in LAWS))
               if f not in names]
    sources = [Path(folder) / name for name in manifest.simulation_sources]
    if missing or not sources[0].is_file():
        lacks = ", ".join(missing) or sources[0].name
        raise ValueError(f"{manifest.robot}: the generated folder lacks {lacks}; "
                         f"regenerate it with `kanegen generate {manifest.robot}`")
    return sources


_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_ARGTYPES = [ctypes.c_long, ctypes.c_double, *[_DOUBLE_P] * 14, ctypes.POINTER(ctypes.c_long)]
_libraries: dict[Path, ctypes.CDLL] = {}
_lock = threading.Lock()


def build_kernel(folder: Path, manifest: Manifest, cache_dir: Path | None = None) -> Path:
    """Compile (or find verified in the cache) the kernel of a generated folder; its path.

    Built by :func:`sim.toolchain.cached_build` (one key recipe for every artefact: sources,
    compiler, flags, CPU model and flags, Python ABI).

    Raises
    ------
    sim.toolchain.CompilerUnavailable
        Without a C compiler.
    sim.toolchain.CompilationFailed
        If the kernel or the generated C does not compile (the compiler's message).
    """
    sources = kernel_sources(folder, manifest)
    artefact = toolchain.cached_build(f"{manifest.robot}_simulate", sources,
                                  kind=toolchain.Kind.SHARED, flags=FLAGS, include_dirs=[folder],
                                  libs=["-lm"], cache_dir=cache_dir)
    return artefact.path


def load_library(library: Path) -> ctypes.CDLL:
    """The kernel library at ``library``, loaded once per process."""
    with _lock:
        lib = _libraries.get(library)
        if lib is None:
            lib = ctypes.CDLL(str(library))
            _libraries[library] = lib
        return lib


def pointer(array: np.ndarray | None):
    """A C-contiguous float64 array as ``double *`` (None: NULL)."""
    return None if array is None else array.ctypes.data_as(_DOUBLE_P)


# ---------------------------------------------------------------------------
# Simulator
# ---------------------------------------------------------------------------


class Simulator:
    """Closed-loop simulator of one generated fixed-base robot (compiled on construction).

    A floating robot is refused with a ValueError naming
    :class:`sim.contact_simulation.ContactSimulator`, its simulator on a fixed contact set.

    Parameters
    ----------
    robot : str, path or GeneratedPackage
        A shipped robot name (``generated/<robot>/``), a generated folder, or a
        loaded package.
    cache_dir : path, optional
        Where the compiled kernel goes; default the kanegen cache
        (``$KANEGEN_CACHE`` or ``~/.cache/kanegen``).
    """

    def __init__(self, robot: str | Path | GeneratedPackage = "planar2",
                 cache_dir: Path | None = None):
        self.folder, self.manifest = _package_folder(robot)
        if self.manifest.floating:
            raise ValueError(f"{self.manifest.robot} has a floating base: Simulator runs the "
                             "fixed-base NTSM/FNTSM kernel; use sim.contact_simulation."
                             f"ContactSimulator('{self.manifest.robot}') with a controller")
        self.robot = self.manifest.robot
        self.dof = self.manifest.dof
        self.param_names = list(self.manifest.param_names)
        self.default_params = np.array(self.manifest.param_defaults, dtype=float)
        self.library = build_kernel(self.folder, self.manifest, cache_dir)
        lib = load_library(self.library)
        self._entry = {}
        for law in LAWS:
            fn = getattr(lib, f"{self.robot}_simulate_{law}")
            fn.argtypes = _ARGTYPES
            fn.restype = ctypes.c_int
            self._entry[law] = fn
        #: Loops per SIMD block of the batched kernel (1: no SIMD lanes, scalar runs).
        width = getattr(lib, f"{self.robot}_simd_width", None)
        self.simd_width = int(width()) if width is not None else 1
        self._batch_entry = {}
        if self.simd_width > 1:
            for law in LAWS:
                fn = getattr(lib, f"{self.robot}_simulate_batch_{law}")
                fn.argtypes = batch.batch_argtypes()
                fn.restype = ctypes.c_int
                self._batch_entry[law] = fn

    def params(self, values: Mapping[str, float] | Sequence[float] | np.ndarray | None = None
               ) -> np.ndarray:
        """Runtime parameters: the defaults, updated by name from a mapping, or a full vector."""
        p = self.default_params.copy()
        if values is None:
            return p
        if isinstance(values, Mapping):
            for name, value in values.items():
                if name not in self.param_names:
                    raise ValueError(f"{self.robot}: unknown parameter {name!r}; known: "
                                     f"{', '.join(self.param_names)}")
                p[self.param_names.index(name)] = float(value)
            return p
        array = np.asarray(values, dtype=float)
        if array.shape != p.shape:
            raise ValueError(f"{self.robot}: expected {p.size} parameters "
                             f"({', '.join(self.param_names)}), got shape {array.shape}")
        return array.copy()

    def _vector(self, name: str, value, allow_scalar: bool = False) -> np.ndarray:
        array = np.asarray(value, dtype=float)
        if allow_scalar and array.ndim == 0:
            array = np.full(self.dof, float(array))
        if array.shape != (self.dof,):
            raise ValueError(f"{name}: expected shape ({self.dof},), got {array.shape}")
        return np.ascontiguousarray(array)

    def _samples(self, name: str, array, rows: int) -> np.ndarray:
        array = np.ascontiguousarray(np.asarray(array, dtype=float))
        if array.shape != (rows, self.dof):
            raise ValueError(f"{name}: expected shape ({rows}, {self.dof}), got {array.shape}")
        return array

    def run(
        self,
        law: str,
        gains: Gains | PDGains,
        reference: Reference,
        q0: Sequence[float] | np.ndarray,
        qd0: Sequence[float] | np.ndarray,
        *,
        duration: float,
        dt: float = 1e-4,
        disturbance: Disturbance | None = None,
        params: Mapping[str, float] | Sequence[float] | None = None,
        plant_params: Mapping[str, float] | Sequence[float] | None = None,
        torque_limit: float | Sequence[float] | None = None,
    ) -> Trajectory:
        """Simulate ``duration`` seconds of the closed loop; radians, SI units.

        Parameters
        ----------
        law : ``"ntsm"``, ``"fntsm"``, ``"computed_torque"`` or ``"pd_gravity"``
        gains : Gains or PDGains
            Gains of the law (:class:`codegen.gains.Gains` for NTSM and FNTSM,
            :class:`codegen.gains.PDGains` for the baselines).
        reference : callable
            ``reference(t) -> (q_ref, qd_ref, qdd_ref)`` for an array of times, each
            (len(t), n); sampled on the grid before the run.
        q0, qd0 : (n,)
            Initial state.
        duration, dt : float
            Run length and RK4 step = control period [s]; N = round(duration / dt).
        disturbance : callable, optional
            ``F(t)`` (len(t), n), sampled at t = j·dt/2, j = 0..2N (the RK4 stages).
        params : optional
            The controller's model parameters (mapping of overrides or full vector);
            default the generated defaults.
        plant_params : optional
            The plant's parameters; default ``params`` (no model uncertainty).
        torque_limit : float or (n,), optional
            Symmetric limits: τ is clipped to [−limit, limit]; default none.

        Raises
        ------
        SimulationDiverged
            At the first sample whose state is not finite.
        """
        if law not in self._entry:
            raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
        check_gains(law, gains)
        if not (dt > 0 and math.isfinite(dt)) or not (duration > 0 and math.isfinite(duration)):
            raise ValueError(f"need dt > 0 and duration > 0, got dt={dt}, duration={duration}")
        steps = round(duration / dt)
        if steps < 1:
            raise ValueError(f"duration {duration} s is shorter than one step dt = {dt} s")
        n = self.dof
        t = np.arange(steps + 1) * dt
        q_ref, qd_ref, qdd_ref = (self._samples(name, a, steps + 1) for name, a in
                                  zip(("q_ref", "qd_ref", "qdd_ref"), reference(t), strict=True))
        force = None
        if disturbance is not None:
            force = self._samples("disturbance", disturbance(np.arange(2 * steps + 1) * (dt / 2)),
                                  2 * steps + 1)
        p_ctrl = self.params(params)
        p_plant = self.params(plant_params) if plant_params is not None else p_ctrl
        limit = None
        if torque_limit is not None:
            limit = self._vector("torque_limit", torque_limit, allow_scalar=True)
            if np.any(~(limit >= 0)):
                raise ValueError(f"torque_limit: must be >= 0, got {limit.tolist()}")
        gain_vector = np.ascontiguousarray(gains.vector(n))
        x0 = self._vector("q0", q0), self._vector("qd0", qd0)
        status, k, out_t, *out = self._scalar(law, steps, dt, x0[0], x0[1], q_ref, qd_ref,
                                              qdd_ref, force, gain_vector, p_ctrl, p_plant,
                                              limit)
        if status != 0:
            partial = Trajectory(out_t[:k], out[0][:k], out[1][:k], out[2][:k], q_ref[:k],
                                 qd_ref[:k], law=law)
            raise SimulationDiverged(law, k, k * dt, partial)
        return Trajectory(out_t, out[0], out[1], out[2], q_ref, qd_ref, law=law)


    def _scalar(self, law: str, steps: int, dt: float, *inputs: np.ndarray | None):
        """One run of the scalar kernel: (status, bad, t, q, qd, tau), inputs in the
        kernel's order (q0, qd0, q_ref, qd_ref, qdd_ref, force, gains, p_ctrl, p_plant,
        tau_limit), each C-contiguous float64 or None where the kernel allows it."""
        n = self.dof
        out_t = np.empty(steps + 1)
        out = [np.full((steps + 1, n), np.nan) for _ in range(3)]
        bad = ctypes.c_long(-1)
        status = self._entry[law](steps, dt, *(pointer(a) for a in inputs), pointer(out_t),
                                  *(pointer(a) for a in out), ctypes.byref(bad))
        return status, int(bad.value), out_t, *out

    def run_batch(
        self,
        law: str,
        gains,
        reference,
        q0,
        qd0,
        *,
        duration: float,
        dt: float = 1e-4,
        disturbance=None,
        params=None,
        plant_params=None,
        torque_limit=None,
        record_every: int | None = 1,
        threads: int | None = None,
    ) -> BatchResult:
        """Simulate K independent closed loops in lockstep; radians, SI units.

        Each loop is what :meth:`run` computes for its own inputs (the same RK4 + ZOH,
        equal to rounding). Every input is either shared by all loops (the shape
        :meth:`run` takes) or given per loop with a leading axis of length K; K is
        that length, the same for every per-loop input (1 if none is per loop).

        Parameters
        ----------
        law : ``"ntsm"``, ``"fntsm"``, ``"computed_torque"`` or ``"pd_gravity"``
        gains : Gains or PDGains, a sequence of K of them, or an array
            Gains of the law's kind; arrays are :meth:`codegen.gains.Gains.vector`
            ((4n + 5,) or (K, 4n + 5)) or :meth:`codegen.gains.PDGains.vector` ((2n,) or
            (K, 2n)) layouts.
        reference : callable or (q_ref, qd_ref, qdd_ref)
            ``reference(t)`` as for :meth:`run` (shared), or the arrays sampled at
            t_k = k dt, each (N + 1, n) or (K, N + 1, n).
        q0, qd0 : (n,) or (K, n)
            Initial states.
        duration, dt : float
            As for :meth:`run`: N = round(duration / dt) steps.
        disturbance : callable, array (2N + 1, n) or (K, 2N + 1, n), optional
            F at t = j dt / 2, j = 0..2N; a callable is sampled there (shared).
        params, plant_params : mapping, (P,) or (K, P), optional
            Controller-model and plant parameters as for :meth:`run`
            (``plant_params`` defaults to ``params``).
        torque_limit : float, (n,) or (K, n), optional
            Symmetric torque limits.
        record_every : int or None, default 1
            Keep samples 0, m, 2m, ... of each trajectory (m = ``record_every``);
            None keeps none (final states and metrics only: memory O(K n)).
        threads : int, optional
            Threads to split the loops across; default the CPUs available to the
            process. Results do not depend on it.

        Returns
        -------
        BatchResult
            Per-loop trajectories, final states, divergence flags and tracking metrics.
            A loop whose state becomes non-finite is flagged in ``diverged_step``
            (the first non-finite sample) and does not stop the others; nothing is
            raised for it.
        """
        if law not in self._entry:
            raise ValueError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
        return batch.run_batch(self, law, gains, reference, q0, qd0, duration=duration, dt=dt,
                               disturbance=disturbance, params=params,
                               plant_params=plant_params, torque_limit=torque_limit,
                               record_every=record_every, threads=threads)


_simulators: dict[str, Simulator] = {}


def simulator_of(robot: str | Path | GeneratedPackage) -> Simulator:
    """The process's :class:`Simulator` of ``robot`` (its kernel compiled once)."""
    key = str(Path(robot.folder).resolve() if isinstance(robot, GeneratedPackage) else
              Path(robot).resolve() if Path(str(robot)).is_dir() else robot)
    with _lock:
        sim = _simulators.get(key)
    if sim is None:
        sim = Simulator(robot)
        with _lock:
            sim = _simulators.setdefault(key, sim)
    return sim


def simulate(robot: str | Path | GeneratedPackage, law: str, gains: Gains | PDGains,
             reference: Reference, q0, qd0, **options) -> Trajectory:
    """One closed-loop run; see :meth:`Simulator.run` for the arguments.

    The :class:`Simulator` of ``robot`` (and its compiled kernel) is kept for the
    next call (:func:`simulator_of`).
    """
    return simulator_of(robot).run(law, gains, reference, q0, qd0, **options)
