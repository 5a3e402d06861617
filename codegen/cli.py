"""The ``kanegen`` command line: derive, generate, bench, paper."""

from __future__ import annotations

import time
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
from rich.table import Table

from codegen.kane import derive as derive_model
from codegen.robot_toml import RobotSpecError, load_robot, shipped_robots

console = Console()
GENERATED = Path(__file__).resolve().parents[1] / "generated"
STAGE_COLUMNS = ("derive", "cse", "emit", "casadi", "compile")


def _load(name: str):
    try:
        return load_robot(name)
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


@click.group()
def main() -> None:
    """Symbolic code generation of robot dynamics (POE + Kane) and sliding-mode control."""


def _robots(names: tuple[str, ...]) -> list[str]:
    return list(names) or shipped_robots()


@main.command()
@click.argument("robots", nargs=-1)
def derive(robots: tuple[str, ...]) -> None:
    """Derive Kane's equations of ROBOTS (shipped names or TOML paths; default: all shipped)
    and report the time of each stage."""
    table = Table(title="Kane derivation (SymPy)")
    for column in ("robot", "dof", "stage", "seconds"):
        table.add_column(column)
    for name in _robots(robots):
        robot = _load(name)
        model = derive_model(robot)
        for stage, seconds in model.timings.items():
            table.add_row(robot.name, str(robot.dof), stage, f"{seconds:.3f}")
        table.add_row(robot.name, str(robot.dof), "[b]total[/b]",
                      f"[b]{sum(model.timings.values()):.3f}[/b]", end_section=True)
    console.print(table)


@main.command()
@click.argument("robots", nargs=-1)
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=GENERATED, show_default=True, help="Folder that receives <robot>/.")
@click.option("--casadi/--no-casadi", default=True, show_default=True,
              help="Also write the CasADi Functions and CasADi's C.")
@click.option("--compile/--no-compile", "compile_", default=True, show_default=True,
              help="Compile the C into the extension cache right away.")
def generate(robots: tuple[str, ...], out_dir: Path, casadi: bool, compile_: bool) -> None:
    """Generate C, numpy and CasADi code for ROBOTS (shipped names or TOML paths;
    default: all shipped) into OUT/<robot>/, atomically."""
    from codegen.emit import generate as generate_robot
    from sim.loader import compile_folder

    table = Table(title=f"kanegen generate → {out_dir}")
    for column in ("robot", "dof", *STAGE_COLUMNS, "total s", "operations (M, C, G, h, τ, q̈)"):
        table.add_column(column, justify="right")
    names = _robots(robots)
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  TimeElapsedColumn(), console=console, transient=True) as progress:
        task = progress.add_task("", total=len(names))
        for name in names:
            robot = _load(name)

            def on_stage(stage: str, robot=robot) -> None:
                progress.update(task, description=f"{robot.name}: {stage}")

            report = generate_robot(robot, out_dir, casadi=casadi, on_stage=on_stage)
            if compile_:
                on_stage("compile")
                start = time.perf_counter()
                compiled = compile_folder(report.folder)
                report.seconds["compile"] = time.perf_counter() - start
                if not compiled:
                    console.print(f"[yellow]{robot.name}: no working C compiler; "
                                  "the numpy module will be used[/yellow]")
            progress.advance(task)
            seconds = [f"{report.seconds.get(s, 0.0):.2f}" for s in STAGE_COLUMNS]
            ops = ", ".join(str(v) for v in report.operations.values())
            table.add_row(robot.name, str(robot.dof), *seconds,
                          f"{sum(report.seconds.values()):.2f}", ops)
    console.print(table)


if __name__ == "__main__":
    main()
