"""Batched closed-loop simulation: K independent loops of one robot in one call.

:meth:`sim.simulate.Simulator.run_batch` is the entry point; this module holds its
argument handling (:func:`batch_inputs`), its result (:class:`BatchResult`) and the
two ways it runs:

- the batched kernel ``<robot>_simulate_batch_<law>`` of the generated
  ``<robot>_simulate.c``: W loops in the W double lanes of the CPU (the generated
  SIMD functions, ``<robot>_simd.c``), blocks of W loops split across threads (the
  kernel is called through ctypes, which releases the GIL); a batch that is not a
  multiple of W is padded with copies of its last loop, whose results are dropped;
- the scalar kernel ``<robot>_simulate_<law>`` once per loop, across the same
  threads: where there are no wide lanes (W = 1) or ``KANEGEN_SIMD=0``.

Every loop is computed by the same per-lane arithmetic whatever K, the thread count
or the loop's position in the batch, so results do not depend on them. Loop k's
trajectory is the one :meth:`~sim.simulate.Simulator.run` computes for its inputs
(equal to rounding: the SIMD and scalar builds may contract multiply-adds
differently). A loop whose state becomes non-finite stops being recorded at that
sample; it is flagged in :attr:`BatchResult.diverged_step`, the others run on.
"""

from __future__ import annotations

import ctypes
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from codegen.gains import Gains, PDGains, check_gains, gains_class, law_gains_size
from sim.trajectory import Trajectory

__all__ = ["BatchInputs", "BatchResult", "batch_inputs", "default_threads", "run_batch"]


def default_threads() -> int:
    """The CPUs this process may run on (``os.sched_getaffinity``), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass(frozen=True)
class BatchResult:
    """K closed loops on the grid t_k = k·dt, k = 0..N; samples recorded every
    ``record_every`` steps (t_rec = t[::record_every]).

    Attributes
    ----------
    t : (M,)
        Recorded times, M = N // record_every + 1 (empty without recording).
    q, qd, tau : (K, M, n) or None
        Recorded joint positions, velocities and applied torques (radians, SI);
        ``tau[k, j]`` is held over the step after sample j. Rows at and after a
        loop's divergence are NaN. None when ``record_every`` was None.
    q_final, qd_final : (K, n)
        State at t_N (NaN for a diverged loop).
    diverged_step : (K,) int
        The first sample whose state is not finite, or −1 (the loop ran to the end).
    error_rms, error_max : (K, n)
        RMS and maximum of |e1| = |q_ref − q| per joint over the samples before
        divergence (all N + 1 samples, not only the recorded ones), radians.
    torque_max : (K, n)
        Maximum |τ| per joint over the same samples, N·m or N.
    q_ref, qd_ref : (M, n) or (K, M, n)
        The reference at the recorded samples (shared or per loop).
    law : str
    dt : float
    """

    t: np.ndarray
    q: np.ndarray | None
    qd: np.ndarray | None
    tau: np.ndarray | None
    q_final: np.ndarray
    qd_final: np.ndarray
    diverged_step: np.ndarray
    error_rms: np.ndarray
    error_max: np.ndarray
    torque_max: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    law: str = ""
    dt: float = 0.0

    @property
    def loops(self) -> int:
        """K."""
        return len(self.diverged_step)

    @property
    def diverged(self) -> np.ndarray:
        """(K,) bool: whether each loop's state became non-finite."""
        return self.diverged_step >= 0

    def trajectory(self, k: int):
        """Loop ``k``'s recorded samples as a :class:`~sim.trajectory.Trajectory` (up to its
        divergence)."""
        if self.q is None:
            raise ValueError("run_batch(record_every=None) recorded no trajectories")
        stop = len(self.t)
        if self.diverged_step[k] >= 0:
            stride = round((self.t[1] - self.t[0]) / self.dt) if len(self.t) > 1 else 1
            stop = int(-(-self.diverged_step[k] // stride))
        q_ref = self.q_ref if self.q_ref.ndim == 2 else self.q_ref[k]
        qd_ref = self.qd_ref if self.qd_ref.ndim == 2 else self.qd_ref[k]
        return Trajectory(self.t[:stop], self.q[k, :stop], self.qd[k, :stop],
                          self.tau[k, :stop], q_ref[:stop], qd_ref[:stop], law=self.law)


@dataclass(frozen=True)
class BatchInputs:
    """Normalised inputs of one batch: each array is (core...) when shared by every loop
    or (K, core...) per loop (C-contiguous float64); ``None`` where absent."""

    loops: int
    steps: int
    q0: np.ndarray
    qd0: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    force: np.ndarray | None
    gains: np.ndarray
    p_ctrl: np.ndarray
    p_plant: np.ndarray
    tau_limit: np.ndarray | None

    def arrays(self) -> tuple[np.ndarray | None, ...]:
        """The inputs in the kernel's order."""
        return (self.q0, self.qd0, self.q_ref, self.qd_ref, self.qdd_ref, self.force,
                self.gains, self.p_ctrl, self.p_plant, self.tau_limit)

    def loop(self, name: str, k: int) -> np.ndarray | None:
        """Input ``name`` of loop ``k``."""
        array = getattr(self, name)
        if array is None or not per_loop(name, array):
            return array
        return array[k]


_CORE_NDIM = {"q0": 1, "qd0": 1, "q_ref": 2, "qd_ref": 2, "qdd_ref": 2, "force": 2,
              "gains": 1, "p_ctrl": 1, "p_plant": 1, "tau_limit": 1}


def per_loop(name: str, array: np.ndarray) -> bool:
    """Whether ``array`` (input ``name``) has a leading loop axis."""
    return array.ndim == _CORE_NDIM[name] + 1


def _array(name: str, value, core: tuple[int, ...], found: dict[str, int]) -> np.ndarray:
    array = np.ascontiguousarray(np.asarray(value, dtype=float))
    if array.shape == core:
        return array
    if array.ndim == len(core) + 1 and array.shape[1:] == core and array.shape[0] >= 1:
        found[name] = array.shape[0]
        return array
    want = ", ".join(map(str, core))
    raise ValueError(f"run_batch: {name} must have shape ({want}) (shared by every loop) or "
                     f"(K, {want}) (one per loop), got {array.shape}")


def _params(sim, name: str, value, found: dict[str, int]) -> np.ndarray:
    if value is None or isinstance(value, Mapping):
        return sim.params(value)
    return _array(name, value, (len(sim.param_names),), found)


def batch_inputs(sim, gains, reference, q0, qd0, *, steps: int, dt: float, disturbance,
                 params, plant_params, torque_limit, law: str) -> BatchInputs:
    """Check and normalise :meth:`~sim.simulate.Simulator.run_batch`'s arguments.

    Every per-loop input must have the same K; inputs without the loop axis are shared.
    A ValueError names the argument, the shape it got and the shapes accepted; ``law``'s
    gains are :class:`~codegen.gains.Gains` or :class:`~codegen.gains.PDGains`
    (:func:`codegen.gains.gains_class`).
    """
    n, rows = sim.dof, steps + 1
    found: dict[str, int] = {}
    kind = gains_class(law)
    if isinstance(gains, (Gains, PDGains)):
        check_gains(law, gains)
        gain_array = np.ascontiguousarray(gains.vector(n))
    elif isinstance(gains, Sequence) and gains and all(isinstance(g, (Gains, PDGains))
                                                        for g in gains):
        for g in gains:
            check_gains(law, g)
        gain_array = np.ascontiguousarray(np.stack([g.vector(n) for g in gains]))
        found["gains"] = len(gains)
    else:
        gain_array = _array(f"gains ({kind.__name__}.vector layout)", gains,
                            (law_gains_size(law, n),), found)
    if callable(reference):
        refs = reference(np.arange(rows) * dt)
    else:
        refs = reference
    if len(refs) != 3:
        raise ValueError("run_batch: reference must be a callable reference(t) -> (q_ref, "
                         "qd_ref, qdd_ref) or that tuple of arrays")
    q_ref, qd_ref, qdd_ref = (_array(name, a, (rows, n), found) for name, a in
                              zip(("q_ref", "qd_ref", "qdd_ref"), refs, strict=True))
    force = None
    if disturbance is not None:
        values = disturbance(np.arange(2 * steps + 1) * (dt / 2)) if callable(disturbance) \
            else disturbance
        force = _array("disturbance", values, (2 * steps + 1, n), found)
    p_ctrl = _params(sim, "params", params, found)
    p_plant = p_ctrl if plant_params is None else _params(sim, "plant_params", plant_params,
                                                          found)
    limit = None
    if torque_limit is not None:
        limit = np.asarray(torque_limit, dtype=float)
        if limit.ndim == 0:
            limit = np.full(n, float(limit))
        limit = _array("torque_limit", limit, (n,), found)
        if np.any(~(limit >= 0)):
            raise ValueError("run_batch: torque_limit must be >= 0 everywhere")
    x0 = _array("q0", q0, (n,), found), _array("qd0", qd0, (n,), found)
    sizes = set(found.values())
    if len(sizes) > 1:
        listed = ", ".join(f"{k}: {v}" for k, v in sorted(found.items()))
        raise ValueError(f"run_batch: the per-loop inputs disagree on K ({listed}); give "
                         f"every per-loop input the same leading size")
    return BatchInputs(sizes.pop() if sizes else 1, steps, *x0, q_ref, qd_ref, qdd_ref,
                       force, gain_array, p_ctrl, p_plant, limit)


@dataclass
class BatchOutputs:
    """The arrays a batch run fills (see :class:`BatchResult`)."""

    q: np.ndarray | None
    qd: np.ndarray | None
    tau: np.ndarray | None
    q_final: np.ndarray
    qd_final: np.ndarray
    diverged_step: np.ndarray
    error_rms: np.ndarray
    error_max: np.ndarray
    torque_max: np.ndarray

    @classmethod
    def empty(cls, loops: int, samples: int, n: int, record: bool) -> BatchOutputs:
        def traj():
            return np.full((loops, samples, n), np.nan) if record else None

        return cls(traj(), traj(), traj(), np.full((loops, n), np.nan),
                   np.full((loops, n), np.nan), np.full(loops, -1, dtype=np.int64),
                   np.zeros((loops, n)), np.zeros((loops, n)), np.zeros((loops, n)))


def recorded(steps: int, record_every: int | None) -> int:
    """M, the number of recorded samples (0 without recording)."""
    return 0 if record_every is None else steps // record_every + 1


def scalar_loop(run_one, inputs: BatchInputs, out: BatchOutputs, k: int,
                record_every: int | None) -> None:
    """Loop ``k`` by the scalar kernel: ``run_one(k) -> (status, bad, q, qd, tau)`` with
    full (N + 1, n) trajectories; fills row ``k`` of ``out``."""
    status, bad, q, qd, tau = run_one(k)
    stop = inputs.steps + 1 if status == 0 else bad
    q_ref = inputs.loop("q_ref", k)[:stop]
    if stop > 0:
        error = np.abs(q_ref - q[:stop])
        out.error_rms[k] = np.sqrt(np.mean(error * error, axis=0))
        out.error_max[k] = error.max(axis=0)
        out.torque_max[k] = np.abs(tau[:stop]).max(axis=0)
    if status == 0:
        out.q_final[k], out.qd_final[k] = q[-1], qd[-1]
    else:
        out.diverged_step[k] = bad
    if record_every is not None and stop > 0:
        rows = -(-stop // record_every)   # recorded samples before `stop`
        for target, source in ((out.q, q), (out.qd, qd), (out.tau, tau)):
            target[k, :rows] = source[:stop:record_every]


def parallel(count: int, threads: int, work) -> None:
    """``work(i)`` for i in range(count) on ``threads`` threads (in order on one)."""
    if threads <= 1 or count <= 1:
        for i in range(count):
            work(i)
        return
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=min(threads, count)) as pool:
        for _ in pool.map(work, range(count)):
            pass


def result(inputs: BatchInputs, out: BatchOutputs, law: str, dt: float,
           record_every: int | None) -> BatchResult:
    """The :class:`BatchResult` of a filled ``out``."""
    if record_every is None:
        t = np.empty(0)
        q_ref = inputs.q_ref[..., :0, :]
        qd_ref = inputs.qd_ref[..., :0, :]
    else:
        t = np.arange(0, inputs.steps + 1, record_every) * dt
        q_ref = inputs.q_ref[..., ::record_every, :]
        qd_ref = inputs.qd_ref[..., ::record_every, :]
    return BatchResult(t, out.q, out.qd, out.tau, out.q_final, out.qd_final,
                       out.diverged_step, out.error_rms, out.error_max, out.torque_max,
                       q_ref, qd_ref, law=law, dt=dt)


_LONG = ctypes.c_long
_INPUTS = ("q0", "qd0", "q_ref", "qd_ref", "qdd_ref", "force", "gains", "p_ctrl", "p_plant",
           "tau_limit")


def _address(array: np.ndarray | None, offset: int) -> int | None:
    """The address of element ``offset`` (in doubles) of ``array``, None for None."""
    return None if array is None else array.ctypes.data + 8 * offset


def simd_run(entry, width: int, inputs: BatchInputs, out: BatchOutputs, dt: float,
             record_every: int | None, threads: int) -> None:
    """All loops by the batched kernel ``entry`` (``<robot>_simulate_batch_<law>``), in
    chunks of whole ``width``-loop blocks across ``threads`` threads; fills ``out``."""
    arrays = inputs.arrays()
    strides = [0 if a is None or not per_loop(name, a) else int(np.prod(a.shape[1:]))
               for name, a in zip(_INPUTS, arrays, strict=True)]
    loops, n = inputs.loops, out.q_final.shape[1]
    samples = recorded(inputs.steps, record_every)
    sums = np.zeros((loops, n))
    blocks = -(-loops // width)
    count = max(1, min(threads, blocks))
    per = -(-blocks // count) * width
    chunks = [(s, min(s + per, loops)) for s in range(0, loops, per)]
    stride_array = (_LONG * len(_INPUTS))(*strides)

    def work(c: int) -> None:
        start, stop = chunks[c]
        pointers = (ctypes.c_void_p * len(_INPUTS))(
            *(_address(a, start * s) for a, s in zip(arrays, strides, strict=True)))
        row = start * samples * n
        status = entry(stop - start, inputs.steps, dt, pointers, stride_array,
                       record_every or 0, _address(out.q, row), _address(out.qd, row),
                       _address(out.tau, row), _address(out.q_final, start * n),
                       _address(out.qd_final, start * n), _address(sums, start * n),
                       _address(out.error_max, start * n), _address(out.torque_max, start * n),
                       _address(out.diverged_step, start))
        if status != 0:
            raise RuntimeError(f"the batched kernel returned {status}")

    parallel(len(chunks), count, work)
    used = np.where(out.diverged_step >= 0, out.diverged_step, inputs.steps + 1)
    out.error_rms[:] = np.sqrt(sums / np.maximum(used, 1)[:, None])


def batch_argtypes() -> list:
    """ctypes argument types of ``<robot>_simulate_batch_<law>``."""
    pointer = ctypes.c_void_p
    return [_LONG, _LONG, ctypes.c_double, ctypes.POINTER(ctypes.c_void_p),
            ctypes.POINTER(_LONG), _LONG, *[pointer] * 8, pointer]


def run_batch(sim, law: str, gains, reference, q0, qd0, *, duration: float, dt: float,
              disturbance, params, plant_params, torque_limit, record_every: int | None,
              threads: int | None) -> BatchResult:
    """:meth:`sim.simulate.Simulator.run_batch` (documented there) for ``sim``."""
    if not (dt > 0 and math.isfinite(dt)) or not (duration > 0 and math.isfinite(duration)):
        raise ValueError(f"need dt > 0 and duration > 0, got dt={dt}, duration={duration}")
    steps = round(duration / dt)
    if steps < 1:
        raise ValueError(f"duration {duration} s is shorter than one step dt = {dt} s")
    if record_every is not None and (isinstance(record_every, bool) or not isinstance(
            record_every, int) or record_every < 1):
        raise ValueError(f"record_every must be a positive int or None, got {record_every!r}")
    if threads is None:
        threads = default_threads()
    elif isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive int, got {threads!r}")
    inputs = batch_inputs(sim, gains, reference, q0, qd0, steps=steps, dt=dt,
                          disturbance=disturbance, params=params,
                          plant_params=plant_params, torque_limit=torque_limit, law=law)
    out = BatchOutputs.empty(inputs.loops, recorded(steps, record_every), sim.dof,
                             record_every is not None)
    if law in sim._batch_entry:
        simd_run(sim._batch_entry[law], sim.simd_width, inputs, out, dt, record_every, threads)
        return result(inputs, out, law, dt, record_every)
    names = ("q0", "qd0", "q_ref", "qd_ref", "qdd_ref", "force", "gains", "p_ctrl",
             "p_plant", "tau_limit")

    def run_one(k: int):
        status, bad, _, q, qd, tau = sim._scalar(
            law, steps, dt, *(inputs.loop(name, k) for name in names))
        return status, bad, q, qd, tau

    parallel(inputs.loops, threads,
             lambda k: scalar_loop(run_one, inputs, out, k, record_every))
    return result(inputs, out, law, dt, record_every)
