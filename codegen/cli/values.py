"""Checks of command-line values and the ``kanegen`` error handler.

Every bad value is refused before any work, with one line naming the option:
``Error: Invalid value for '--dt': nan is not a finite number.`` The group class
:class:`CommandGroup` turns the errors bad input can cause anywhere below (a file
that cannot be written, an output folder in the way) into that same one line,
never a traceback, and prints usage errors on one line too.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
from pathlib import Path

import click

from codegen.emit.writer import OutputFolderError


class FiniteFloat(click.ParamType):
    """A finite float, optionally bounded: ``FiniteFloat(min=0, min_open=True)`` is > 0
    (checked by :func:`sim.limits.check_number`, the tools' one checker)."""

    name = "float"

    def __init__(self, min: float | None = None, max: float | None = None,
                 min_open: bool = False) -> None:
        self.min, self.max, self.min_open = min, max, min_open

    def convert(self, value, param, ctx):
        from sim.limits import OptionError, check_number

        if not isinstance(value, float):
            try:
                value = float(str(value).strip())
            except ValueError:
                self.fail(f"{value!r} is not a number", param, ctx)
        try:
            return check_number("", value, self.min, self.max, self.min_open)
        except OptionError as exc:
            self.fail(exc.message, param, ctx)


def bad_option(exc) -> click.BadParameter:
    """A :class:`sim.limits.OptionError` as click's error naming its options
    (``period`` → ``--period``)."""
    hints = [f"--{option.replace('_', '-')}" for option in exc.options]
    return click.BadParameter(exc.message, param_hint=hints)


def float_list(ctx, param, value: str | None) -> tuple[float, ...] | None:
    """Callback: ``"0.5,1,2"`` → (0.5, 1.0, 2.0); empty items, non-numbers and
    non-finite values are refused."""
    if value is None:
        return None
    items = [v.strip() for v in value.split(",")]
    if not any(items):
        raise click.BadParameter(f"no number in {value!r}; give e.g. 0.5,1,2")
    numbers = []
    for item in items:
        if not item:
            raise click.BadParameter(f"empty item in {value!r}; give e.g. 0.5,1,2")
        try:
            number = float(item)
        except ValueError:
            raise click.BadParameter(f"{item!r} is not a number (in {value!r})") from None
        if not math.isfinite(number):
            raise click.BadParameter(f"{item} is not a finite number (in {value!r})")
        numbers.append(number)
    return tuple(numbers)


def _first_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists() or candidate.is_symlink():
            return candidate
    return Path(".")


def writable_folder(ctx, param, value: Path | None) -> Path | None:
    """Callback: a folder that is, or can be created, writable; checked, not created."""
    if value is None:
        return None
    existing = _first_existing(Path(value))
    if not existing.is_dir():
        where = "is" if existing == Path(value) else f"is below {existing}, which is"
        raise click.BadParameter(f"{value} {where} a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise click.BadParameter(f"{existing} is not writable")
    return value


def writable_file(ctx, param, value: Path | None) -> Path | None:
    """Callback: a file path that can be written (its folder is, or can be, created)."""
    if value is None:
        return None
    path = Path(value)
    if path.is_dir():
        raise click.BadParameter(f"{value} is a folder, not a file")
    if path.exists() and not os.access(path, os.W_OK):
        raise click.BadParameter(f"{value} is not writable")
    existing = _first_existing(path.parent)
    if not existing.is_dir():
        raise click.BadParameter(f"{value} is below {existing}, which is a file, not a folder")
    if not path.exists() and not os.access(existing, os.W_OK | os.X_OK):
        raise click.BadParameter(f"{existing} is not writable")
    return value


def _os_message(exc: OSError) -> str:
    where = exc.filename if exc.filename is not None else ""
    what = exc.strerror or str(exc)
    return f"{where}: {what}" if where else what


def _terminated(signum, frame) -> None:
    """SIGTERM unwinds like Ctrl-C: staging folders are removed on the way out."""
    click.echo("Error: terminated (SIGTERM)", err=True)
    raise SystemExit(128 + signum)


class CommandGroup(click.Group):
    """A click group whose errors are one line on stderr, never a traceback.

    Handled: click's usage and parameter errors (printed as ``Error: ...`` with the
    command's ``--help`` hint on the same line), :class:`OutputFolderError` and
    ``OSError`` (a file or folder of the user's in the way), Ctrl-C (exit 130) and
    SIGTERM (exit 143; both unwind, so staging folders are removed).
    """

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except OutputFolderError as exc:
            raise click.ClickException(str(exc)) from None
        except OSError as exc:
            raise click.ClickException(_os_message(exc)) from None

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        main_thread = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGTERM, _terminated) if main_thread else None
        try:
            result = super().main(*args, standalone_mode=False, **kwargs)
        except click.UsageError as exc:
            hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
            click.echo(f"Error: {exc.format_message()}{hint}", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            click.echo(f"Error: {exc.format_message()}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("Aborted.", err=True)
            sys.exit(130)
        finally:
            if main_thread:
                signal.signal(signal.SIGTERM, previous)
        sys.exit(result if isinstance(result, int) else 0)
