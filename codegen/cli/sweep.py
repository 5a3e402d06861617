"""``kanegen sweep``: robustness and gain studies of closed loops, on all cores or Ray."""

from __future__ import annotations

import shlex
from pathlib import Path

import click
from rich.table import Table

from codegen.cli.common import check_build_environment, console
from codegen.cli.progress import progress
from codegen.cli.values import writable_folder


def resume_command(study_file: Path, out_dir: Path, engine: str, address: str | None,
                   workers: int | None) -> str:
    """The command line that resumes this sweep (the same study, folder and engine)."""
    argv = ["kanegen", "sweep", str(study_file), "--out", str(out_dir)]
    if engine != "local":
        argv += ["--engine", engine]
    if address:
        argv += ["--address", address]
    if workers:
        argv += ["--workers", str(workers)]
    return shlex.join(argv)


@click.command()
@click.argument("study_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--engine", type=click.Choice(["local", "ray"]), default="local",
              show_default=True, help="local: all cores of this machine; ray: chunks as "
              "Ray tasks (see --address).")
@click.option("--address", default=None, help="With --engine ray: the cluster (ray.init's "
              "address, e.g. auto or ray://head:10001) [default: a local Ray instance].")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, callback=writable_folder,
              help="Results folder [default: out/sweep/<study name>]; rerun to resume.")
@click.option("--workers", type=click.IntRange(1, 4096), default=None,
              help="Local processes (or a local Ray instance's CPUs) [default: all CPUs].")
@click.option("--bench", is_flag=True, help="Report runs/s of the single loop and of both "
              "engines on STUDY_FILE [default: the shipped bench study]; writes no results.")
def sweep(study_file, engine, address, out_dir, workers, bench) -> None:
    """Robustness and gain study: STUDY_FILE's closed-loop runs on all cores or on Ray,
    one Parquet row per run, with a summary and figures (see docs/guide/sweeps.md)."""
    from rich.progress import MofNCompleteColumn, ProgressColumn, TextColumn, TimeRemainingColumn
    from rich.text import Text

    from sim.sweep import figures as sweep_figures
    from sim.sweep.engines import EngineError, make_engine
    from sim.sweep.runner import prepare, run_sweep
    from sim.sweep.store import StoreError
    from sim.sweep.study import StudyError, load_study
    from sim.sweep.summary import summarize, write_summary
    from sim.toolchain import BuildError

    check_build_environment()
    if study_file is None and not bench:
        raise click.UsageError("give a STUDY_FILE (or --bench)")
    if address is not None and engine != "ray":
        raise click.BadParameter("only with --engine ray", param_hint="'--address'")
    if address is not None:
        from sim.sweep.address import AddressError, check_address

        try:
            address = check_address(address)
        except AddressError as exc:
            raise click.BadParameter(str(exc), param_hint="'--address'") from None
    try:
        runner = None if bench else make_engine(engine, address, workers)
    except EngineError as exc:   # e.g. Ray not installed: the fix, before any work
        raise click.ClickException(str(exc)) from None
    try:
        study = load_study(study_file) if study_file else None
        if bench:
            _sweep_bench(study, address)
            return
        out_dir = out_dir or Path("out") / "sweep" / study.name
        prepared = prepare(study, out_dir)
    except (StudyError, StoreError, BuildError) as exc:
        raise click.ClickException(str(exc)) from None
    for chunk_path, problem in prepared[1].rerun:   # a disk fault, an interrupted copy
        what = "; set aside as .bad, its runs run again" if chunk_path.suffix == ".parquet" \
            else ""
        console.print(f"[yellow]warning:[/] {chunk_path}: {problem}{what}")

    class Rate(ProgressColumn):
        def render(self, task) -> Text:
            return Text(f"{task.speed:.1f} runs/s" if task.speed else "- runs/s")

    columns = (MofNCompleteColumn(), TextColumn("runs"), Rate(), TimeRemainingColumn())
    done_runs = 0
    with progress(console, f"{study.name} ({engine})", study.runs, columns,
                  transient=False) as update:
        first = True

        def on_progress(done: int, total: int) -> None:
            nonlocal first, done_runs
            done_runs = done
            # resumed runs: done before, not part of the rate
            update(completed=done, total=total, reset=first)
            first = False

        try:
            path = run_sweep(study, out_dir, runner, on_progress, prepared)
        except (StoreError, BuildError, EngineError) as exc:
            raise click.ClickException(str(exc)) from None
        except KeyboardInterrupt:
            click.echo(f"kanegen sweep: interrupted, {done_runs} of {study.runs} runs stored "
                       f"in {out_dir}; resume with: "
                       f"{resume_command(study_file, out_dir, engine, address, workers)}",
                       err=True)
            raise SystemExit(130) from None
        finally:
            if hasattr(runner, "close"):
                runner.close()
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    summary = summarize(table)
    write_summary(summary, out_dir / "summary.json")
    paths = sweep_figures.sweep_figures(table, summary, f"{study.name}: {study.runs} runs of "
                                        f"{study.duration:g} s", out_dir)
    out = console
    result = Table(title=f"{study.name}: {study.runs} runs, {study.duration:g} s each, "
                         f"band {study.band:g}°")
    for column in ("controller", "runs", "success", "diverged", "t_s p50 (s)", "t_s p90",
                   "t_s p99", "|τ| p50 (N m)", "Pareto points"):
        result.add_column(column, justify="right")
    for law, s in summary.items():
        fmt = [f"{x:.3f}" if x is not None else "-" for x in s["settling"].values()]
        tau = s["tau_peak"]["p50"]
        result.add_row(law.upper(), str(s["runs"]), f"{s['success_rate']:.1%}",
                       f"{s['diverged_rate']:.1%}", *fmt, "-" if tau is None else f"{tau:.1f}",
                       str(len(s["pareto"])))
    out.print(result)
    if study.ranking:
        paths += _print_ranking(study, prepared[0], table, out_dir)
    for p in [path, out_dir / "summary.json", *paths]:
        out.print(f"wrote {p}")


def _print_ranking(study, folder, table, out_dir: Path) -> list[Path]:
    """A ranking study's table of medians and p90s (sim.sweep.ranking); the files written."""
    from sim.sweep.ranking_report import write_ranking

    ranking, paths = write_ranking(study, folder, table, out_dir)
    result = Table(title=f"{study.name}: ranking (p50 / p90 over the runs; by median L2)")
    for column in ("controller", "L2 (°)", "L2 last half (°)", "e_max (°)", "settling (s)",
                   "|τ| peak (N m)", "settled"):
        result.add_column(column, justify="right")

    def cell(entry, name, digits="{:.3g}"):
        if name not in entry:
            return "-"
        return " / ".join("∞" if v == float("inf") else digits.format(v)
                          for v in entry[name].values())

    for entry in ranking["controllers"]:
        result.add_row(entry["controller"], cell(entry, "l2"), cell(entry, "l2_late"),
                       cell(entry, "e_max"), cell(entry, "settling", "{:.3f}"),
                       cell(entry, "tau_peak", "{:.1f}"), f"{entry['settled_rate']:.0%}")
    console.print(result)
    for key, label in (("adaptive_vs_fntsm", "adaptive"),
                       ("adaptive_fntsm_vs_fntsm", "adaptive FNTSM")):
        ratio = ranking.get(key)
        if ratio:
            console.print(f"{label} / FNTSM, L2 over the last half, paired by draw: median "
                          f"{ratio['p50']:.3g}, p90 {ratio['p90']:.3g} ({ratio['samples']} "
                          "draws)")
    check = ranking.get("payload_run")
    if check and "late_l2_ratio" in check:
        console.print(f"at {check['payload']:g} kg (sample 0's plant): adaptive / FNTSM late "
                      f"L2 {check['late_l2_ratio']:.3g}; payload terms' error "
                      f"{check.get('relative_error_norm', float('nan')):.3g} of the start")
    if check and "late_l2_ratio_adaptive_fntsm" in check:
        console.print(f"at {check['payload']:g} kg (sample 0's plant): adaptive FNTSM / FNTSM "
                      f"late L2 {check['late_l2_ratio_adaptive_fntsm']:.3g}; payload terms' "
                      f"error {check.get('relative_error_norm_adaptive_fntsm', float('nan')):.3g}"
                      " of the start")
    for key, label in (("payload_terms", "adaptive"),
                       ("payload_terms_adaptive_fntsm", "adaptive FNTSM")):
        terms = ranking.get(key)
        if terms and terms["relative_error_norm"]:
            spread = terms["relative_error_norm"]
            console.print(f"{label} runs: payload terms' error at the end / at the start, "
                          f"median {spread['p50']:.3g}, p90 {spread['p90']:.3g} "
                          f"({terms['runs']} runs)")
    return paths


def _sweep_bench(study, address) -> None:
    from sim.sweep.bench import bench, report
    from sim.sweep.engines import ray_missing

    missing = ray_missing()
    if missing and address:
        raise click.ClickException(missing)
    engines = ("local",) if missing else ("local", "ray")
    with progress(console, "sweep bench", None) as update:
        result = bench(study, engines=engines, address=address,
                       on_stage=lambda text: update(f"sweep bench {text}"))
    for line in report(result):
        console.print(line, markup=False, highlight=False)
    if missing:
        console.print(f"ray engine not timed: {missing}", markup=False, highlight=False)
