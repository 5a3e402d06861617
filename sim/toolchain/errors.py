"""The one error family of the build toolchain.

``BuildError`` is the base. Only :class:`CompilerUnavailable` (no compiler at all)
lets a caller fall back to something else (the loader's numpy module); every other
error is a defect to report: the generated C does not compile
(:class:`CompilationFailed`, showing the compiler's message), an environment
variable is malformed (:class:`ConfigurationError`, naming it), the cache is not
safe to load from (:class:`UnsafeCache`), or a build that may not be compiled now
was not found (:class:`NotCached`).
"""

from __future__ import annotations

import shlex
from collections.abc import Sequence

#: Lines of the compiler's standard error shown in a :class:`CompilationFailed` message.
SHOWN_LINES = 25


class BuildError(RuntimeError):
    """Base class of every error raised while building or fetching a compiled artefact."""


class ConfigurationError(BuildError, ValueError):
    """An environment variable of the toolchain is malformed (the message names it)."""


class CompilerUnavailable(BuildError):
    """No compiler could be found or started: the one case a caller may fall back from.

    Parameters
    ----------
    message : str
        Human-readable description.
    cmd : sequence of str, optional
        The command that was (or would have been) run.
    """

    def __init__(self, message: str, *, cmd: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.cmd = tuple(cmd)


class CompilationFailed(BuildError):
    """The compiler ran and exited with an error.

    The message shows the command and the first :data:`SHOWN_LINES` lines of the
    compiler's standard error (its first error is the cause); ``stderr`` keeps all.

    Parameters
    ----------
    what : str
        What was being compiled (e.g. ``"extension _planar2_c"``).
    cmd : sequence of str
        The compiler command.
    returncode : int
        Its exit status.
    stderr : str
        Its standard error.
    """

    def __init__(self, what: str, cmd: Sequence[str], returncode: int, stderr: str) -> None:
        lines = stderr.strip().splitlines()
        shown = "\n".join(lines[:SHOWN_LINES])
        if len(lines) > SHOWN_LINES:
            shown += f"\n... ({len(lines) - SHOWN_LINES} more lines)"
        super().__init__(f"compiling {what} failed (exit status {returncode}):\n"
                         f"$ {shlex.join(cmd)}\n{shown}")
        self.cmd = tuple(cmd)
        self.returncode = returncode
        self.stderr = stderr


class UnsafeCache(BuildError):
    """A cache folder or entry is not owned by the user or is group/world-writable."""


class NotCached(BuildError):
    """No valid cached build exists and compiling now was not allowed."""
