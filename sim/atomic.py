"""Atomic file writes: a file under its final name is always complete.

:func:`atomic_write` writes into a temporary file in the target's folder, flushes it to
disk and renames it over the final name (``os.replace``, atomic on POSIX), so a killed
process leaves the previous file or the new one, never a truncated one, and at most a
hidden temporary (``.<name>.*.tmp``) that the failure path removes. The new file gets
the mode of an ordinary new file (0666 less the umask; ``mkstemp`` would give 0600)
unless ``mode`` says otherwise. Standard library only: the runtime (``sim.toolchain``) uses
it too.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_bytes", "atomic_write_text"]


def _default_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: str | os.PathLike, write: Callable[[Path], object],
                 mode: int | None = None, suffix: str = ".tmp") -> Path:
    """Create or replace ``path`` with what ``write(tmp)`` puts into the temporary file.

    ``write`` receives the temporary file's path (in the same folder, so the rename
    stays on one file system) and may also check it (e.g. load it back) before it is
    renamed; an exception from it leaves ``path`` untouched. ``suffix`` ends the
    temporary file's name (a loader that goes by the suffix). Parent folders are
    created. Returns ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp, _default_mode() if mode is None else mode)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def atomic_write_bytes(path: str | os.PathLike, data: bytes, mode: int | None = None) -> Path:
    """:func:`atomic_write` of ``data``."""
    return atomic_write(path, lambda tmp: tmp.write_bytes(data), mode)


def atomic_write_text(path: str | os.PathLike, text: str, mode: int | None = None) -> Path:
    """:func:`atomic_write` of ``text`` in UTF-8."""
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"), mode)
