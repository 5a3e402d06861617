"""``kanegen sweep``: robustness and gain studies of the closed loop, locally or on Ray.

A study file (:mod:`~sim.sweep.study`) defines runs numbered by index; each run's
controller, gains and draws follow from the index (:mod:`~sim.sweep.sampling`); chunks of
runs are simulated into Arrow tables (:mod:`~sim.sweep.chunks`) by an engine, local
processes or Ray tasks (:mod:`~sim.sweep.engines`), stored one atomic Parquet file per
chunk and resumed (:mod:`~sim.sweep.store`), driven by :mod:`~sim.sweep.runner`, and
summarized (:mod:`~sim.sweep.summary`) and drawn (:mod:`~sim.sweep.figures`); a study
with the baselines or the adaptive law (:mod:`~sim.sweep.study_laws`,
:mod:`~sim.sweep.adaptive_runs`) is also ranked (:mod:`~sim.sweep.ranking`,
:mod:`~sim.sweep.ranking_report`, :mod:`~sim.sweep.replay`,
:mod:`~sim.sweep.ranking_figures`);
:mod:`~sim.sweep.bench` measures the engines' rates. Shipped studies: ``studies/``.
"""
