"""The locks of an output folder ``OUT`` (stdlib only: the generator's writer and the
runtime's loader both take them; no lock file is ever left).

- :func:`exclusive`: a writer's ``flock`` on ``OUT`` while it sweeps stale staging
  folders and swaps a package in, and on its own staging folder for its whole life
  (:mod:`codegen.emit.writer`);
- :func:`reading`: an importer's shared ``flock`` on ``OUT`` while it reads a package
  (:func:`sim.loader.load_package`): a swap waits for it, so the importer sees the old
  package or the new one, never a mix.

Where the system has no ``flock`` (not POSIX) or refuses it (ENOLCK on a network file
system), nothing is held, and writers and readers rely on the atomic swap alone.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

try:
    import fcntl
except ImportError:   # not POSIX: no locking
    fcntl = None


@contextmanager
def exclusive(path: Path, blocking: bool = True) -> Iterator[bool | None]:
    """Hold an exclusive ``flock`` on the folder ``path``; yields True when taken, False
    when another holds it, None when the system has no locks (then nobody is presumed
    dead, and writers rely on the renames alone)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        if fcntl is None:
            yield None
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        except OSError:   # e.g. ENOLCK on a network file system
            yield None
            return
        yield True
    finally:
        os.close(fd)


@contextmanager
def reading(out: Path) -> Iterator[None]:
    """Hold a shared ``flock`` on ``out`` while a package in it is read: every swap into
    ``out`` (which holds it exclusively) waits until the reader is done, so all the
    files read come from one generation. Nothing is held where ``out`` cannot be opened
    (then the reader relies on the atomic swap alone)."""
    try:
        fd = os.open(out, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        yield
        return
    try:
        if fcntl is not None:
            with suppress(OSError):   # e.g. ENOLCK on a network file system
                fcntl.flock(fd, fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)   # releases the lock
