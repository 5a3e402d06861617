"""What the ``kanegen`` commands share: the console (full width in a log), loading a
description with its errors as one line, and the build environment's check."""

from __future__ import annotations

from pathlib import Path

import click
from rich.console import Console

from codegen.loaders import RobotSpecError, codegen_options, load_robot, shipped_robots

#: A log's console: no terminal width to fit, so tables keep their natural width and
#: lines are never cut or wrapped (Rich's default off a terminal is 80 columns).
LOG_WIDTH = 100_000


def make_console() -> Console:
    """The console of the commands: a terminal's width, or :data:`LOG_WIDTH` and no
    wrapping when standard output is not a terminal."""
    terminal = Console()
    return terminal if terminal.is_terminal else Console(width=LOG_WIDTH, soft_wrap=True)


console = make_console()


def load_description(name: str):
    """The robot of a shipped name or description file; its error as one line."""
    try:
        return load_robot(name)
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


def derivatives_wanted(name: str, flag: bool | None) -> bool:
    """--derivatives/--no-derivatives if given, else the description's [codegen] option."""
    if flag is not None:
        return flag
    try:
        return codegen_options(name)["derivatives"]
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


def load_urdf_chain(path: Path, tip: str | None, name: str | None, locked: tuple[str, ...],
                    frames: tuple[str, ...] = (), floating: bool | None = None,
                    contacts: tuple[str, ...] = ()):
    """The robot of a URDF file: its tree, or the chain to ``--tip`` (``--urdf`` with
    ``--tip``, ``--lock``, ``--frame``; ``--floating``: on a floating base; ``--contact
    FRAME[=point|6d]``, which asks for ``--frame FRAME`` too when no --frame names it)."""
    from codegen.loaders import contacts as contact_requests
    from codegen.loaders.urdf import load_urdf

    try:
        wanted = contact_requests.cli_requests(str(path), contacts)
        robot = load_urdf(path, tip=tip, name=name, lock=locked,
                          frames=contact_requests.frame_requests(str(path), frames, wanted),
                          floating=floating)
        return contact_requests.attach(robot, wanted)
    except RobotSpecError as exc:
        raise click.ClickException(str(exc)) from None


def check_build_environment() -> None:
    """$KANEGEN_CC / $KANEGEN_CXX / $KANEGEN_CACHE, checked before any work (one line)."""
    from sim.toolchain import BuildError, check_environment

    try:
        check_environment()
    except BuildError as exc:
        raise click.ClickException(str(exc)) from None


def robots_or_shipped(names: tuple[str, ...]) -> list[str]:
    """The robots named on the command line, or every shipped robot."""
    return list(names) or shipped_robots()
