"""Progress of a long command: a rich bar on a terminal, plain lines in a log.

When standard output is not a terminal (``make run > log``, ``| tee``, CI), a live bar
prints nothing until it ends; :func:`progress` then writes a plain line instead —
``[step/total mm:ss] description`` — whenever the phase changes (the description's text
before its first ``:``) and at least every :data:`HEARTBEAT_S` seconds, flushed at once.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
)

#: In a log, the longest silence between two progress lines [s].
HEARTBEAT_S = 30.0

#: ``update(description=None, advance=0, completed=None, total=None, reset=False)``;
#: ``reset``: start the bar's rate and time afresh at ``completed`` (a resumed task).
Update = Callable[..., None]


class PlainLines:
    """Progress as plain lines on ``console`` (see the module docstring)."""

    def __init__(self, console: Console, title: str, total: float | None,
                 clock: Callable[[], float] = time.monotonic):
        self.console, self.title, self.total = console, title, total
        self.clock = clock
        self.start = self.last = clock()
        self.completed = 0.0
        self.phase: str | None = None
        self.description = ""

    def update(self, description: str | None = None, advance: float = 0,
               completed: float | None = None, total: float | None = None,
               reset: bool = False) -> None:
        """Record the new state; print a line on a new phase or after a silence."""
        if total is not None:
            self.total = total
        self.completed = completed if completed is not None else self.completed + advance
        if description is not None:
            self.description = description
        phase = self.description.split(":", 1)[0]
        now = self.clock()
        if phase != self.phase or now - self.last >= HEARTBEAT_S:
            self.phase, self.last = phase, now
            self.line()

    def line(self) -> None:
        elapsed = int(self.clock() - self.start)
        count = f"{self.completed:g}/{self.total:g} " if self.total else ""
        self.console.print(f"{self.title} [{count}{elapsed // 60:02d}:{elapsed % 60:02d}] "
                           f"{self.description}", markup=False, highlight=False)
        self.console.file.flush()


@contextlib.contextmanager
def progress(console: Console, title: str, total: float | None,
             columns: tuple[ProgressColumn, ...] = (), transient: bool = True
             ) -> Iterator[Update]:
    """``update(description=, advance=, completed=, total=, reset=)`` for a task of ``total``
    steps: a bar on a terminal (``columns`` after the description and the bar, elapsed
    time by default), plain lines otherwise; a last line when it ends."""
    if not console.is_terminal:
        lines = PlainLines(console, title, total)
        yield lines.update
        lines.description = "done" if lines.description == "" else f"{lines.description} (done)"
        lines.line()
        return
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(),
                  *(columns or (TextColumn("{task.completed}/{task.total}"),
                                TimeElapsedColumn())),
                  console=console, transient=transient) as bar:
        task = bar.add_task(title, total=total)

        def update(description: str | None = None, advance: float = 0,
                   completed: float | None = None, total: float | None = None,
                   reset: bool = False) -> None:
            if reset:
                bar.reset(task, total=total, completed=completed or 0)
            bar.update(task, description=description, advance=advance or None,
                       completed=None if reset else completed, total=total)

        yield update


@contextlib.contextmanager
def status(console: Console, text: str) -> Iterator[None]:
    """A spinner with ``text`` on a terminal; in a log, the line ``text…`` first."""
    if not console.is_terminal:
        console.print(f"{text}…", markup=False, highlight=False)
        console.file.flush()
        yield
        return
    with console.status(text):
        yield
