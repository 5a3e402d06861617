"""A ranking study's outputs: ``ranking.json`` and the three figures.

:func:`write_ranking` ranks the table (:mod:`sim.sweep.ranking`), simulates again each
controller's median run (by L2) and one run at the study's largest payload (sample 0's
draw with the payload replaced by that mass, under FNTSM and the adaptive law:
:func:`sim.sweep.replay.payload_run`), and writes ``ranking.json`` (the ranking, the
median runs' indices, ``payload_terms`` (the adaptive runs' final payload terms against
the truth: :func:`sim.sweep.ranking.payload_terms`; ``payload_terms_adaptive_fntsm`` the
adaptive FNTSM runs') and ``payload_run``: the late-L2
ratio adaptive / FNTSM there and the payload terms' convergence) and the figures
(:mod:`sim.sweep.ranking_figures`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from sim.sweep import adaptive_runs
from sim.sweep import ranking_figures as figures
from sim.sweep.chunks import simulator
from sim.sweep.ranking import payload_terms, rank, run_metrics
from sim.sweep.replay import payload_report, payload_run, replay
from sim.sweep.study import Study
from sim.sweep.summary import write_summary


def largest_payload(study: Study) -> float | None:
    """The largest mass the study's payload spread draws (None without a payload)."""
    spread = study.payload
    if spread is None or study.payload_parameter is None:
        return None
    if spread.distribution == "list":
        return float(max(spread.values))
    return float(spread.center + spread.spread)


def median_runs(table: pa.Table) -> dict[str, int]:
    """Each controller's run whose L2 is its median (the higher of the two middle ones)."""
    l2 = run_metrics(table)["l2"]
    controller = table.column("controller").to_numpy(zero_copy_only=False).astype(str)
    runs = table.column("run").to_numpy()
    out = {}
    for law in dict.fromkeys(controller):
        rows = np.flatnonzero(controller == law)
        order = rows[np.argsort(l2[rows], kind="stable")]
        out[law] = int(runs[order[len(order) // 2]])
    return out


def write_ranking(study: Study, folder: Path, table: pa.Table, out: Path) -> tuple[dict,
                                                                                  list[Path]]:
    """``(ranking, paths written)`` of a ranking study into ``out``."""
    out = Path(out)
    sim = simulator(folder)
    ranking = rank(table)
    medians = median_runs(table)
    ranking["median_runs"] = medians
    title = f"{study.name}: {study.runs} runs of {study.duration:g} s"
    paths = [figures.distribution_figure(table, title, out / "ranking_distribution.png")]
    replays = {law: replay(study, sim, index) for law, index in medians.items()}
    paths.append(figures.error_figure(replays, f"{study.name}: each controller's median run "
                                               "(by L2)", out / "ranking_median_error.png"))
    adaptive = [law for law in ("adaptive", "adaptive_fntsm") if law in study.controllers]
    if adaptive and study.payload_parameter is not None:
        package = adaptive_runs.package_of(folder)
        keep = adaptive_runs.payload_columns(study, package, sim.param_names,
                                             sim.default_params)
        labels = adaptive_runs.column_labels(package)
        begin = adaptive_runs.base_parameters(package, sim.default_params)
        start = {labels[c]: float(begin[c]) for c in keep}
        for law in adaptive:
            key = "payload_terms" if law == "adaptive" else f"payload_terms_{law}"
            ranking[key] = payload_terms(table, start, law)
    mass = largest_payload(study)
    if mass is not None and {"fntsm", "adaptive", "adaptive_fntsm"} & set(study.controllers):
        runs = payload_run(study, sim, mass)
        report = payload_report(study, sim, runs, mass)
        ranking["payload_run"] = report
        for law, suffix, what in (("adaptive", "", "adaptive law"),
                                  ("adaptive_fntsm", "_adaptive_fntsm", "adaptive FNTSM")):
            if law not in runs:
                continue
            path = figures.convergence_figure(
                runs[law], report, f"{study.name}: {what}'s payload terms, {mass:g} kg "
                f"payload (sample 0's plant)", out / f"ranking_convergence{suffix}.png",
                terms=report.get("terms" + suffix))
            if path is not None:
                paths.append(path)
    write_summary(ranking, out / "ranking.json")
    return ranking, [out / "ranking.json", *paths]
