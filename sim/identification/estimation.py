"""Ordinary and weighted least squares on the base parameters, with standard deviations.

Rows are samples × joints: W_b (N n × b) π_b = y (N n). The data are first compressed,
per joint j and chunk by chunk, to the Gram matrix G_j = A_jᵀ A_j of

    A_j = [W_b,j | τ_j]        ((b+1) × (b+1); only joint j's structurally nonzero
                                columns enter the product, the others are zero in G_j)

(one BLAS product per joint and chunk: memory and the later cost do not grow with N).
For any π_b, ‖τ_j − W_b,j π_b‖² = cᵀ G_j c with c = [π_b; −1]; the consistent estimate
(:mod:`.consistent`) uses the same G_j with π_b = π₁ + K π₂ of the standard parameters.
The normal equations are solved with the columns scaled to unit norm (Cholesky), which
leaves them as well conditioned as cond(W_b)² of the scaled W_b (about 10⁴ for an
optimized excitation).

OLS: π̂ = argmin Σ_j ‖τ_j − W_b,j π‖² = (WᵀW)⁻¹ Wᵀτ. Its covariance is reported for
noise of one level σ_j per joint (what torque sensors and the synthetic data have):
cov π̂ = (WᵀW)⁻¹ (Σ_j σ_j² W_jᵀW_j) (WᵀW)⁻¹ with σ_j² = ‖r_j‖² / (N − b/n) (the
"sandwich"; with one level for all joints it is the textbook σ² (WᵀW)⁻¹).
WLS (Gautier 1997) weights joint j by 1/σ_j and cov π̂ = (Wᵀ Σ⁻¹ W)⁻¹.
Relative standard deviation: 100 σ_k / |π̂_k| %.
Before solving, the data's rank is checked (columns normalized, QR with column
pivoting of a square root of the Gram matrix, which pivots as W itself would):
parameters the data do not excite are named.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from sim.identification import IdentificationError

#: Relative tolerance on |R_kk|/|R_00| of the column-normalized data matrix.
DATA_RANK_TOL = 1e-6
#: Floor of the WLS σ_j relative to joint j's torque RMS (below any sensor's noise, above
#: the rounding of exact data).
SIGMA_FLOOR = 1e-9
#: Samples per chunk of the compression.
CHUNK = 2048


@dataclass(frozen=True)
class Compressed:
    """Per joint Gram matrices ``G`` (n, b+1, b+1) of [W_b | τ] of ``samples`` samples
    with ``b`` base parameters."""

    G: np.ndarray
    b: int
    samples: int

    @property
    def base_block(self) -> np.ndarray:
        """(n, b+1, b+1): the Gram matrices of [W_b,j | τ_j]."""
        return self.G[:, : self.b + 1, : self.b + 1]

    def residual_norms(self, values: np.ndarray) -> np.ndarray:
        """‖τ_j − W_b,j π_b‖ per joint, (n,)."""
        x = np.append(values, -1.0)
        return np.sqrt(np.maximum(np.einsum("a,jab,b->j", x, self.base_block, x), 0.0))


def square_root(G: np.ndarray) -> np.ndarray:
    """R with RᵀR = G for a symmetric positive semidefinite G (eigenvalues clipped at 0)."""
    w, v = np.linalg.eigh(0.5 * (G + G.T))
    return np.sqrt(np.maximum(w, 0.0))[:, None] * v.T


def compress(chunks, b: int, live: np.ndarray | None = None) -> Compressed:
    """Compress an iterable of (W_b (m, n, b), τ (m, n)) chunks; ``live`` (n, b) marks
    each joint's structurally nonzero columns (default: all)."""
    G = None
    samples = 0
    for Wb, tau in chunks:
        m, n = tau.shape
        if G is None:
            G = np.zeros((n, b + 1, b + 1))
            mask = np.ones((n, b), bool) if live is None else np.asarray(live, bool)
            keep = [np.append(np.flatnonzero(mask[j]), b) for j in range(n)]
        for j in range(n):
            A = np.empty((m, len(keep[j])))
            A[:, :-1] = Wb[:, j, keep[j][:-1]]
            A[:, -1] = tau[:, j]
            G[j][np.ix_(keep[j], keep[j])] += A.T @ A
        samples += m
    if G is None:
        raise ValueError("no samples")
    return Compressed(G, b, samples)


@dataclass(frozen=True)
class Estimate:
    """A least-squares estimate of the base parameters.

    Attributes
    ----------
    method
        ``"OLS"`` or ``"WLS"``.
    values, sigma
        (b,) estimate and standard deviation.
    joint_sigma
        (n,) residual standard deviation per joint (the WLS weights are its inverse).
    condition
        Condition number of the (weighted, for WLS) base regressor.
    """

    method: str
    values: np.ndarray
    sigma: np.ndarray
    joint_sigma: np.ndarray
    condition: float

    @property
    def relative_sigma(self) -> np.ndarray:
        """100 σ / |π̂| in %, inf where π̂ = 0."""
        with np.errstate(divide="ignore"):
            return 100.0 * self.sigma / np.abs(self.values)


def check_size(samples: int, n: int, b: int, source: str) -> None:
    """Too few samples for ``b`` base parameters: an error naming the file."""
    if samples * n < b:
        raise IdentificationError(
            f"{source}: {samples} samples give {samples * n} equations for {b} base "
            f"parameters; record at least {-(-b // n)} samples (more for useful σ)")


def check_excitation(data: Compressed, names: tuple[str, ...], source: str,
                     tol: float = DATA_RANK_TOL) -> None:
    """Raise when the data do not identify every base parameter, naming those they
    cannot identify."""
    b = data.b
    gram = data.G[:, :b, :b].sum(axis=0)     # WᵀW of the stacked W_b
    scale = np.sqrt(np.maximum(np.diag(gram), 0.0))
    dead = [names[k] for k in np.flatnonzero(scale == 0)]
    scale[scale == 0] = 1.0
    root = square_root(gram / np.outer(scale, scale))
    _, r, piv = scipy.linalg.qr(root, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > tol * diag[0])) if diag[0] > 0 else 0
    if rank < b:
        missing = dead or [names[k] for k in sorted(piv[rank:])]
        shown = ", ".join(missing[:8]) + (f", ... ({len(missing)} in all)"
                                          if len(missing) > 8 else "")
        raise IdentificationError(
            f"{source}: the samples do not excite {b - rank} of {b} base parameters "
            f"(rank {rank}, tolerance {tol:g}); cannot identify: {shown}; record a longer "
            f"or more exciting trajectory (kanegen excite)")


def _solve(blocks: np.ndarray):
    """Least squares from the summed [W | y] Gram blocks: values, (WᵀW)⁻¹, cond W."""
    b = blocks.shape[-1] - 1
    gram = blocks.sum(axis=0)
    d = np.sqrt(np.diag(gram)[:b])
    d[d == 0] = 1.0
    scaled = gram[:b, :b] / np.outer(d, d)
    factor = scipy.linalg.cho_factor(scaled)
    values = scipy.linalg.cho_solve(factor, gram[:b, b] / d) / d
    inverse = scipy.linalg.cho_solve(factor, np.eye(b)) / np.outer(d, d)
    return values, inverse, float(np.sqrt(np.linalg.cond(gram[:b, :b])))


def ols(data: Compressed) -> Estimate:
    """Ordinary least squares (σ: the per-joint sandwich of the module docstring)."""
    n, b = data.G.shape[0], data.b
    values, inv, cond = _solve(data.base_block)
    norms = data.residual_norms(values)
    sigma_j = norms / np.sqrt(max(data.samples - b / n, 1.0))
    meat = np.einsum("j,jab->ab", sigma_j**2, data.G[:, :b, :b])
    cov = inv @ meat @ inv
    return Estimate("OLS", values, np.sqrt(np.maximum(np.diag(cov), 0.0)),
                    norms / np.sqrt(data.samples), cond)


def wls(data: Compressed, first: Estimate | None = None) -> Estimate:
    """Weighted least squares, weights 1/σ_j from the OLS residuals per joint.

    σ_j is floored at :data:`SIGMA_FLOOR` × joint j's torque RMS (the largest RMS for a
    joint without torque, 1 N m without any): exact data (residuals of rounding only, or
    none at all) keep finite weights. The weights are applied relative to the largest
    σ_j, so that tiny σ_j do not underflow when squared.
    """
    n, b = data.G.shape[0], data.b
    first = first or ols(data)
    norms = data.residual_norms(first.values)
    sigma_j = norms / np.sqrt(max(data.samples - b / n, 1.0))
    rms = np.sqrt(data.G[:, b, b] / data.samples)
    floor = SIGMA_FLOOR * np.where(rms > 0, rms, float(rms.max()) or 1.0)
    sigma_j = np.maximum(sigma_j, floor)
    top = float(sigma_j.max())
    values, inv, cond = _solve(data.base_block * ((top / sigma_j) ** 2)[:, None, None])
    return Estimate("WLS", values, top * np.sqrt(np.diag(inv)), sigma_j, cond)
