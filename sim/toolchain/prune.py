"""What the build cache holds, and pruning it by age.

Every build adds an entry ``<root>/<name>/<key>/`` (:mod:`sim.toolchain.cache`); nothing
removes them, so a cache used across many regenerations grows without bound.
:func:`prune` removes the entries built more than a given number of days ago (the
checksum file's modification time, written when the entry was completed; an entry
without one, a build that never finished, counts from its folder's). Whatever is still
needed is rebuilt on its next use, so pruning loses time, never results. An entry whose
lock another process holds (a build under way) is skipped; one that is removed is first
renamed aside (atomic), so no build ever sees half an entry. Only folders of the cache's
own layout are touched, never through a symbolic link, and only in a cache that passes
:func:`~sim.toolchain.cache.check_safe`.
"""

from __future__ import annotations

import os
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

from sim.limits import check_number
from sim.toolchain.cache import CHECKSUM_SUFFIX, cache_root, check_safe

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no lock to test
    fcntl = None  # type: ignore[assignment]

__all__ = ["Entry", "entries", "prune"]

_KEY = re.compile(r"[0-9a-f]{24}")
_DAY = 86400.0


@dataclass(frozen=True)
class Entry:
    """One cache entry: ``name`` (e.g. ``_panda_c``), its folder, size and build time."""

    name: str
    path: Path
    size: int
    built: float   # seconds since the epoch


def _built(folder: Path) -> float:
    stamps = [p.stat().st_mtime for p in folder.iterdir()
              if p.name.endswith(CHECKSUM_SUFFIX) and p.is_file()]
    return max(stamps) if stamps else folder.stat().st_mtime


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file() and not p.is_symlink())


def entries(root: Path | None = None) -> list[Entry]:
    """The cache's entries (name, then build time), or none if the cache does not exist."""
    root = cache_root() if root is None else Path(root)
    if not root.is_dir():
        return []
    check_safe(root)
    found = []
    for name in sorted(os.listdir(root)):
        folder = root / name
        if folder.is_symlink() or not folder.is_dir():
            continue
        for key in sorted(os.listdir(folder)):
            entry = folder / key
            if _KEY.fullmatch(key) and entry.is_dir() and not entry.is_symlink():
                found.append(Entry(name, entry, _size(entry), _built(entry)))
    return sorted(found, key=lambda e: (e.name, e.built))


def _try_lock(entry: Path) -> int | None:
    """The entry's lock, taken without waiting: its descriptor (-1 without a lock file or
    on a platform without flock), or None if another process holds it."""
    if fcntl is None or not (entry / ".lock").exists():  # pragma: no cover - no flock
        return -1
    fd = os.open(entry / ".lock", os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def prune(max_age_days: float, root: Path | None = None, now: float | None = None
          ) -> list[Entry]:
    """Remove the entries built more than ``max_age_days`` days ago (a finite number >= 0,
    else :class:`sim.limits.OptionError`: nan would prune every entry); returns them."""
    check_number("max_age_days", max_age_days, 0.0)
    root = cache_root() if root is None else Path(root)
    now = time.time() if now is None else now
    removed = []
    for entry in entries(root):
        if now - entry.built <= max_age_days * _DAY:
            continue
        check_safe(entry.path.parent)
        fd = _try_lock(entry.path)
        if fd is None:   # a build of this key is under way
            continue
        aside = entry.path.with_name(f".pruned-{entry.path.name}-{os.getpid()}")
        try:
            os.replace(entry.path, aside)   # under the lock: no build sees half of it
        finally:
            if fd >= 0:
                os.close(fd)
        shutil.rmtree(aside, ignore_errors=True)
        removed.append(entry)
    return removed
