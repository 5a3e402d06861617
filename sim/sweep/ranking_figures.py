"""PNG figures of a ranking study (matplotlib, Agg canvas, no pyplot state).

- ``ranking_distribution.png``: per controller, the distribution over the runs of the
  L2 error (whole run and last half), e_max and the peak torque (box plots: median,
  quartiles, whiskers at the 5th and 95th percentiles, log scale);
- ``ranking_median_error.png``: the error |e|(t) = sqrt(1/n Σ_j e_j²) [°] of each
  controller's median run (by L2), simulated again (:mod:`sim.sweep.replay`);
- ``ranking_convergence.png`` (``ranking_convergence_adaptive_fntsm.png``): the adaptive
  law's (adaptive FNTSM's) payload terms over one run with the payload fixed (e.g. 3 kg):
  ‖π̂ − π‖ / ‖π̂(0) − π‖ over all of them (1 at the start, 0 at the truth), and π̂ − π of
  the :data:`SHOWN` farthest from the truth at the start.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
from matplotlib.figure import Figure

from sim.figures import envelope
from sim.sweep.figures import _save
from sim.sweep.ranking import run_metrics
from sim.sweep.replay import Replay

LABELS = {"ntsm": "NTSM", "fntsm": "FNTSM", "adaptive": "adaptive",
          "adaptive_fntsm": "adaptive FNTSM", "computed_torque": "computed torque",
          "pd_gravity": "PD + G"}
COLORS = {"ntsm": "tab:blue", "fntsm": "tab:red", "adaptive": "tab:green",
          "adaptive_fntsm": "tab:orange", "computed_torque": "tab:purple",
          "pd_gravity": "tab:gray"}
#: Payload terms drawn one by one in the convergence figure (the largest initial errors).
SHOWN = 6
PANELS = (("l2", "L2 error, whole run [°]"), ("l2_late", "L2 error, last half [°]"),
          ("e_max", "max error [°]"), ("tau_peak", "peak |τ| [N m]"))


def distribution_figure(table: pa.Table, title: str, path: Path) -> Path:
    metrics = run_metrics(table)
    controller = table.column("controller").to_numpy(zero_copy_only=False).astype(str)
    laws = list(dict.fromkeys(controller))
    panels = [p for p in PANELS if p[0] in metrics]
    fig = Figure(figsize=(3.3 * len(panels), 3.8))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (name, label) in zip(axes, panels, strict=True):
        data = [metrics[name][(controller == law) & np.isfinite(metrics[name])] for law in laws]
        box = ax.boxplot(data, whis=(5, 95), showfliers=False, patch_artist=True)
        for patch, law in zip(box["boxes"], laws, strict=True):
            patch.set_facecolor(COLORS.get(law, "white"))
            patch.set_alpha(0.5)
        ax.set_xticks(range(1, len(laws) + 1), [LABELS.get(law, law) for law in laws],
                      rotation=30, fontsize=7)
        ax.set_yscale("log")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def error_figure(replays: dict[str, Replay], title: str, path: Path) -> Path:
    fig = Figure(figsize=(7.0, 4.0))
    ax = fig.add_subplot()
    for law, run in replays.items():
        norm = np.sqrt(np.mean(run.error ** 2, axis=1))
        t, y = envelope(run.t, norm)
        ax.plot(t, y, color=COLORS.get(law), lw=0.8, label=LABELS.get(law, law))
    ax.set_yscale("log")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("|e| = sqrt(mean_j e_j²) [°]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def convergence_figure(run: Replay, report: dict, title: str, path: Path,
                       shown: int = SHOWN, terms: dict | None = None) -> Path | None:
    """The convergence figure of one adaptive law's run (``terms``: its payload terms in
    the report; default the Slotine–Li law's, ``report["terms"]``)."""
    terms = report.get("terms") if terms is None else terms
    if not terms or run.pi_hat is None:
        return None
    columns = report["columns"]
    labels = list(terms)
    true = np.array([terms[x]["true"] for x in labels])
    error = run.pi_hat[:, columns] - true
    fig = Figure(figsize=(11.0, 4.0))
    left, right = fig.subplots(1, 2)
    left.plot(run.pi_t, np.linalg.norm(error, axis=1) / np.linalg.norm(error[0]), color="k")
    left.set_ylabel("‖π̂ − π‖ / ‖π̂(0) − π‖ (payload terms)")
    left.set_title(f"all {len(labels)} payload terms", fontsize=9)
    for i in np.argsort(-np.abs(error[0]), kind="stable")[:shown]:
        term = terms[labels[i]]
        right.plot(run.pi_t, error[:, i], lw=1.0,
                   label=f"{labels[i]}: {term['start']:.3g} → {term['final']:.3g} "
                         f"(true {term['true']:.3g})")
    right.axhline(0.0, color="k", lw=0.6)
    right.set_ylabel("π̂ − π [kg, kg m, kg m²]")
    right.set_title(f"the {min(shown, len(labels))} terms farthest from the truth at t = 0",
                    fontsize=9)
    right.legend(fontsize=6)
    for ax in (left, right):
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)
