"""``kanegen show``: a robot's kinematic skeleton drawn at home and at a configuration."""

from __future__ import annotations

from pathlib import Path

import click

from codegen.cli.common import console
from codegen.cli.values import float_list, writable_file
from codegen.loaders import RobotSpecError, load_robot


@click.command()
@click.argument("robot")
@click.option("--q", "q", default=None, callback=float_list, metavar="Q1,Q2,...",
              help="Configuration of the second panel, rad (m for prismatic joints) "
                   "[default: home].")
@click.option("--out", "out_path", type=click.Path(dir_okay=False, path_type=Path),
              default=Path("robot.png"), show_default=True, callback=writable_file,
              help="PNG file to write.")
@click.option("--tip", help="For a URDF file: the chain's last link, the tool frame "
              "[default: a shipped robot's, else the whole tree].")
@click.option("--lock", "locked", multiple=True, metavar="JOINT",
              help="For a URDF file: hold this joint at 0 as if fixed (repeatable).")
@click.option("--frame", "frames", multiple=True, metavar="[NAME=]LINK",
              help="For a URDF file: also draw this link's frame (repeatable).")
def show(robot: str, q, out_path: Path, tip: str | None, locked: tuple[str, ...],
         frames: tuple[str, ...]) -> None:
    """Draw ROBOT's kinematic skeleton (joint axes, link COM frames, tool frame, frames on
    request) at home and at --q, to check a description by looking."""
    from sim import show as drawing

    try:
        description = load_robot(robot, tip=tip, lock=locked, frames=frames)
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None
    try:
        path, _ = drawing.show(description, q, out_path)
    except drawing.ConfigurationError as exc:
        raise click.BadParameter(str(exc).removeprefix("--q "), param_hint="'--q'") from None
    console.print(f"wrote {path}")
