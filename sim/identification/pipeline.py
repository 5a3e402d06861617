"""The identification of one data set: states, regressor, OLS, WLS, the consistent SDP.

:func:`identify` takes checked :class:`~sim.identification.data.Samples` (with τ); when q̇,
q̈ are absent they are estimated (:mod:`.filtering`, cut-off ``cutoff`` Hz), the
filter's edges are dropped and the samples decimated to the rate 2 f_c ("parallel
decimation", Gautier 1997): the filtered noise is then nearly white again, so the
least-squares σ hold. The result holds every estimate and their residuals.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from sim.identification import IdentificationError, estimation, filtering
from sim.identification.base import BaseParameters, base_parameters
from sim.identification.consistent import REGULARIZATION, ConsistentEstimate, consistent_estimate
from sim.identification.data import Samples
from sim.identification.model import IdentificationModel

#: Default low-pass cut-off [Hz] for estimating q̇, q̈ (and filtering τ alike).
CUTOFF = 10.0
#: Floor of the consistent estimate's σ_j relative to joint j's torque RMS.
WEIGHT_FLOOR = 1e-4


@dataclass
class Identification:
    """Every estimate of one data set, on the samples actually used.

    ``predicted`` maps a method (``OLS``, ``WLS``, ``consistent``) to its torques (N, n);
    ``rms`` to its residual RMS per joint (n,); ``seconds`` the time of each stage.
    """

    samples: Samples
    base: BaseParameters
    ols: estimation.Estimate
    wls: estimation.Estimate
    consistent: ConsistentEstimate | None
    nominal: np.ndarray
    predicted: dict[str, np.ndarray] = field(default_factory=dict)
    rms: dict[str, np.ndarray] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def condition(self) -> float:
        """cond of the (unweighted) stacked base regressor of the data."""
        return self.ols.condition


def states(samples: Samples, cutoff: float = CUTOFF) -> Samples:
    """``samples`` with q̇, q̈ (given, or estimated and trimmed)."""
    if samples.qd is not None:
        return samples
    dt = filtering.sample_time(samples)
    span = 2.0 / cutoff   # ~two time constants of the filter [s], dropped at each end
    recorded = float(samples.t[-1] - samples.t[0])
    if not 2 * span < recorded:
        raise IdentificationError(f"{samples.source}: the {recorded:g} s recorded are shorter "
                                  f"than the low-pass filter's edges (2 × {span:g} s at "
                                  f"--cutoff {cutoff:g} Hz); raise --cutoff or record longer")
    estimated = filtering.differentiate(samples, cutoff)
    edge = int(np.ceil(2.0 / (cutoff * dt)))
    return filtering.decimate(filtering.trim(estimated, edge), max(1, int(0.5 / (cutoff * dt))))


def identify(model: IdentificationModel, samples: Samples, cutoff: float = CUTOFF,
             regularization: float = REGULARIZATION, consistent: bool = True,
             base: BaseParameters | None = None) -> Identification:
    """OLS, WLS and (``consistent``) the physically consistent estimate of ``samples``
    (BLAS on one thread: predictable on a shared machine)."""
    with threadpool_limits(1):
        return _identify(model, samples, cutoff, regularization, consistent, base)


def _chunks(model: IdentificationModel, used: Samples, size: int):
    for k in range(0, len(used), size):
        s = slice(k, k + size)
        yield model.Yb(used.q[s], used.qd[s], used.qdd[s]), used.tau[s]


def predict(model: IdentificationModel, used: Samples, pi_b: np.ndarray,
            size: int = estimation.CHUNK) -> np.ndarray:
    """Y₁ π_b along the samples, (N, n) (or (N, n, k) for k columns ``pi_b`` (b, k)),
    chunk by chunk (the generated base regressor)."""
    return np.concatenate([model.Yb(used.q[k:k + size], used.qd[k:k + size],
                                    used.qdd[k:k + size]) @ pi_b
                           for k in range(0, len(used), size)])


def _identify(model, samples, cutoff, regularization, consistent, base) -> Identification:
    if samples.tau is None:
        raise IdentificationError(f"{samples.source}: no torque columns tau1..; identify "
                                  "needs measured torques")
    if not np.any(samples.tau):
        raise IdentificationError(f"{samples.source}: every torque is zero: nothing to "
                                  "identify; record the joint torques tau1..")
    seconds = {}
    start = time.perf_counter()
    used = states(samples, cutoff)
    seconds["states"] = time.perf_counter() - start
    base = base or base_parameters(model)
    estimation.check_size(len(used), model.dof, base.size, samples.source)
    start = time.perf_counter()
    data = estimation.compress(_chunks(model, used, estimation.CHUNK), base.size, base.live)
    seconds["base regressor and Grams"] = time.perf_counter() - start
    start = time.perf_counter()
    estimation.check_excitation(data, base.names, samples.source)
    ols = estimation.ols(data)
    wls = estimation.wls(data, ols)
    seconds["least squares"] = time.perf_counter() - start
    result = Identification(used, base, ols, wls, None, model.standard())
    if consistent:
        start = time.perf_counter()
        # σ_j floored at 1e-4 of joint j's torque RMS: exact data stay a well-scaled SDP
        floor = WEIGHT_FLOOR * np.sqrt(np.mean(used.tau**2, axis=0))
        sigma = np.maximum(wls.joint_sigma, np.maximum(floor, 1e-12))
        result.consistent = consistent_estimate(model, base, data, 1.0 / sigma,
                                                result.nominal, regularization)
        seconds["consistent"] = time.perf_counter() - start
    start = time.perf_counter()
    methods = {est.method: est.values for est in (ols, wls)}
    if result.consistent is not None:
        methods["consistent"] = base.of(result.consistent.values)
    both = predict(model, used, np.column_stack(list(methods.values())))  # one pass
    result.predicted = {name: both[..., k] for k, name in enumerate(methods)}
    seconds["prediction"] = time.perf_counter() - start
    result.rms = {k: np.sqrt(np.mean((used.tau - v) ** 2, axis=0))
                  for k, v in result.predicted.items()}
    result.seconds = seconds
    return result
