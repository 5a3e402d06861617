"""The ranking of a study's controllers (``ranking.json``), from its table alone.

Per run, over the joints j = 1..n (errors in degrees):

- ``l2`` = sqrt(1/n Σ_j l2_j²), the RMS over the joints of the per-joint L2 (the run's
  sqrt(1/(nT) ∫ |e|² dt)); ``l2_late`` the same over the last half (t ≥ T/2, ranking
  studies only);
- ``e_max`` = max_j e_max_j; ``tau_peak`` = max_j max_t |τ_j| [N m];
- ``settling`` the slowest joint's settling time [s], +∞ for a run that does not settle
  (so its percentiles are null when too few runs settle).

Per controller: the median (p50) and p90 of each over its runs (a diverged run counts as
+∞), the settled and diverged rates, and its rank (1 = best) in each metric by the
median; the controllers are listed by the median L2. Where the study has ``fntsm`` and
``adaptive`` (or ``adaptive_fntsm``), the paired late-L2 ratio adaptive / FNTSM (same
sample, same plant; ``adaptive_fntsm_vs_fntsm`` for the latter) is
summarised: median and p90 over the samples, and over the samples with a payload of at
least :data:`HEAVY` of the study's largest; with the adaptive law's payload terms,
:func:`payload_terms` gives the relative error ‖π̂ − π‖ / ‖π̂(0) − π‖ of the final
estimates (0: converged, 1: no progress).
"""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa

METRICS = ("l2", "l2_late", "e_max", "settling", "tau_peak")
#: "Heavy" payloads: at least this fraction of the largest payload of the table.
HEAVY = 5.0 / 6.0


def _col(table: pa.Table, name: str) -> np.ndarray:
    return table.column(name).to_numpy(zero_copy_only=False)


def _joints(table: pa.Table, prefix: str, exclude: str | None = None) -> np.ndarray | None:
    names = [n for n in table.column_names if n.startswith(prefix)
             and not (exclude and n.startswith(exclude))]
    if not names:
        return None
    return np.stack([_col(table, n) for n in names], axis=1)


def run_metrics(table: pa.Table) -> dict[str, np.ndarray]:
    """Each run's ``l2``, ``l2_late`` (if recorded), ``e_max``, ``settling``, ``tau_peak``
    (module docstring); +∞ for a diverged run."""
    diverged = _col(table, "diverged").astype(bool)
    out = {"l2": np.sqrt(np.mean(_joints(table, "l2_", "l2_late_") ** 2, axis=1))}
    late = _joints(table, "l2_late_")
    if late is not None:
        out["l2_late"] = np.sqrt(np.mean(late ** 2, axis=1))
    out["e_max"] = np.max(_joints(table, "e_max_"), axis=1)
    settling = _col(table, "settling").astype(float)
    out["settling"] = np.where(np.isfinite(settling), settling, math.inf)
    out["tau_peak"] = _col(table, "tau_peak").astype(float)
    for name in out:
        out[name] = np.where(diverged | np.isnan(out[name]), math.inf, out[name])
    return out


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"p50": float(np.percentile(values, 50, method="higher")),
            "p90": float(np.percentile(values, 90, method="higher"))}


def paired_ratio(table: pa.Table, metrics: dict[str, np.ndarray], law: str = "adaptive",
                 against: str = "fntsm") -> dict | None:
    """``law``'s late L2 over ``against``'s on each sample (module docstring)."""
    controller = _col(table, "controller").astype(str)
    if "l2_late" not in metrics or law not in controller or against not in controller:
        return None
    sample, payload = _col(table, "sample"), _col(table, "payload")
    a, b = controller == law, controller == against
    order_a, order_b = np.argsort(sample[a], kind="stable"), np.argsort(sample[b], kind="stable")
    if not np.array_equal(sample[a][order_a], sample[b][order_b]):
        return None
    ratio = metrics["l2_late"][a][order_a] / metrics["l2_late"][b][order_b]
    mass = payload[a][order_a]
    heavy = mass >= HEAVY * mass.max() if mass.max() > 0 else np.zeros(mass.size, bool)
    out = {"law": law, "against": against, "samples": int(ratio.size), **_stats(ratio),
           "heavy_payload_min": float(HEAVY * mass.max()), "heavy_samples": int(heavy.sum())}
    if heavy.any():
        out["heavy"] = _stats(ratio[heavy])
    return out


def payload_terms(table: pa.Table, start: dict[str, float], law: str = "adaptive"
                  ) -> dict | None:
    """``law``'s runs' final payload terms against the plant's: per run the relative
    error ‖π̂ − π‖ / ‖π̂(0) − π‖ over the terms (p50, p90), and per term the median of
    |π̂ − π| / |π̂(0) − π|; ``start`` is π̂(0) per term."""
    hats = [n.removeprefix("pi_hat_") for n in table.column_names if n.startswith("pi_hat_")]
    rows = _col(table, "controller").astype(str) == law
    if not hats or not rows.any():
        return None
    hat = np.stack([_col(table, f"pi_hat_{x}")[rows] for x in hats], axis=1)
    true = np.stack([_col(table, f"pi_true_{x}")[rows] for x in hats], axis=1)
    begin = np.array([start[x] for x in hats])
    with np.errstate(divide="ignore", invalid="ignore"):
        norm = np.linalg.norm(hat - true, axis=1) / np.linalg.norm(begin - true, axis=1)
        each = np.abs(hat - true) / np.abs(begin - true)
    ok = np.isfinite(norm)
    return {"relative_error_norm": _stats(norm[ok]) if ok.any() else None,
            "runs": int(ok.sum()),
            "terms": {x: float(np.nanmedian(each[:, i])) for i, x in enumerate(hats)}}


def rank(table: pa.Table) -> dict:
    """``{"controllers": [{controller, runs, settled_rate, diverged_rate, <metric>: {p50,
    p90}, rank: {<metric>: k}}, ...] (by median L2), "adaptive_vs_fntsm": ...}``."""
    metrics = run_metrics(table)
    controller = _col(table, "controller").astype(str)
    diverged = _col(table, "diverged").astype(bool)
    entries = []
    for law in dict.fromkeys(controller):
        rows = controller == law
        entry = {"controller": law, "runs": int(rows.sum()),
                 "settled_rate": float(np.isfinite(metrics["settling"][rows]).mean()),
                 "diverged_rate": float(diverged[rows].mean())}
        entry.update({name: _stats(values[rows]) for name, values in metrics.items()})
        entries.append(entry)
    for name in metrics:
        order = sorted(entries, key=lambda e, m=name: e[m]["p50"])
        for k, entry in enumerate(order):
            entry.setdefault("rank", {})[name] = k + 1
    entries.sort(key=lambda e: (e["l2"]["p50"], e["controller"]))
    out = {"controllers": entries, "adaptive_vs_fntsm": paired_ratio(table, metrics)}
    if "adaptive_fntsm" in controller:
        out["adaptive_fntsm_vs_fntsm"] = paired_ratio(table, metrics, law="adaptive_fntsm")
    return out
