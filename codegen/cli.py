"""The ``kanegen`` command line: derive, generate, bench, paper."""

from __future__ import annotations

import click
from rich.console import Console
from rich.table import Table

from codegen.kane import derive as derive_model
from codegen.robot_toml import RobotSpecError, load_robot, shipped_robots

console = Console()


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
        try:
            robot = load_robot(name)
        except RobotSpecError as exc:
            raise click.ClickException(str(exc)) from None
        model = derive_model(robot)
        for stage, seconds in model.timings.items():
            table.add_row(robot.name, str(robot.dof), stage, f"{seconds:.3f}")
        table.add_row(robot.name, str(robot.dof), "[b]total[/b]",
                      f"[b]{sum(model.timings.values()):.3f}[/b]", end_section=True)
    console.print(table)


if __name__ == "__main__":
    main()
