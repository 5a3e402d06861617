"""``kanegen sweep``: robustness and gain studies of closed loops, on all cores or Ray."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn
from rich.table import Table

from codegen.cli.common import check_build_environment, console
from codegen.cli.values import writable_folder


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
    one Parquet row per run, with a summary and figures (see README)."""
    from rich.progress import MofNCompleteColumn, ProgressColumn, TimeRemainingColumn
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

    runner = make_engine(engine, address, workers)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  MofNCompleteColumn(), TextColumn("runs"), Rate(), TimeRemainingColumn(),
                  console=console) as progress:
        task = progress.add_task(f"{study.name} ({engine})", total=study.runs)
        first = True

        def on_progress(done: int, total: int) -> None:
            nonlocal first
            if first:   # resumed runs: done before, not part of the rate
                progress.reset(task, total=total, completed=done)
                first = False
            else:
                progress.update(task, completed=done)

        try:
            path = run_sweep(study, out_dir, runner, on_progress, prepared)
        except (StoreError, BuildError, EngineError) as exc:
            raise click.ClickException(str(exc)) from None
        finally:
            if hasattr(runner, "close"):
                runner.close()
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    summary = summarize(table)
    write_summary(summary, out_dir / "summary.json")
    paths = sweep_figures.sweep_figures(table, summary, f"{study.name}: {study.runs} runs of "
                                        f"{study.duration:g} s", out_dir)
    out = console if console.is_terminal else Console(width=160)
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
    for p in [path, out_dir / "summary.json", *paths]:
        out.print(f"wrote {p}")


def _sweep_bench(study, address) -> None:
    from sim.sweep.bench import bench, report

    with console.status("sweep bench") as status:
        result = bench(study, address=address,
                       on_stage=lambda text: status.update(f"sweep bench: {text}"))
    out = console if console.is_terminal else Console(width=160)
    for line in report(result):
        out.print(line)
