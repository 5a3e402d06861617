"""Atomic replacement of a generated folder ``OUT/<robot>``.

Files are written into a staging sibling ``OUT/.<robot>.staging-<pid>-<random>``;
only when all of them are written is it swapped in. Rules:

- ``OUT/<robot>`` may be absent, an empty folder, or a generated package
  (recognized by its ``manifest.json`` naming the same robot), which is replaced
  atomically (``renameat2(RENAME_EXCHANGE)`` where the kernel has it, else two
  renames under the lock, repaired by the next run if cut short). Anything else —
  a file, a symlink, a folder of other files — is an :class:`OutputFolderError`
  naming the path and the fix; it is never moved aside or deleted.
- A staging folder is ``flock``-ed by its writer for its whole life. A staging
  folder nobody holds (its writer was killed: SIGKILL, SIGTERM, power loss) is
  removed by the next run in the same ``OUT``; a live writer's never is.
- Swaps and sweeps hold an ``flock`` on ``OUT`` itself (no lock file is left), so
  concurrent writers of the same robot serialize their swaps: the last one wins and
  neither fails nor leaves a folder behind. Importers hold it shared while they read a
  package (:func:`codegen.folder_lock.reading` in :func:`sim.loader.load_package`): a
  swap waits for them, and they see the old package or the new one, never a mix.
- The robot name must be one plain path component: nothing is written outside ``OUT``.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager, suppress
from pathlib import Path

from codegen.folder_lock import exclusive as _flock

_STAGING = re.compile(r"\.(?P<robot>.+)\.staging-(?P<pid>\d+)-[^/]+\Z")
_RENAME_EXCHANGE = 2


class OutputFolderError(Exception):
    """The output folder cannot receive a package; the message names the path and fix."""


def _backup(target: Path) -> Path:
    return target.with_name(f".{target.name}.old")


def is_package(folder: Path, robot: str | None = None) -> bool:
    """Whether ``folder`` is a generated package (of ``robot``): a real folder whose
    ``manifest.json`` is a JSON object naming the robot and listing its functions."""
    if folder.is_symlink() or not folder.is_dir():
        return False
    try:
        data = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return (isinstance(data, dict) and isinstance(data.get("functions"), list)
            and isinstance(data.get("robot"), str)
            and (robot is None or data["robot"] == robot))


def check_name(name: str) -> None:
    """A robot name must be one plain path component (no separator, not hidden)."""
    if (not name or name in (".", "..") or name.startswith(".") or "/" in name
            or "\\" in name or "\0" in name or os.sep in name):
        raise OutputFolderError(f"robot name {name!r} is not a plain folder name; "
                                "rename the robot (or use --name with --urdf)")


def package_folder(out: Path, name: str) -> Path:
    """``out/name`` after checking that ``name`` is one plain path component."""
    check_name(name)
    return Path(out) / name


def prepare_out(out: Path) -> None:
    """Create ``out`` if needed; a file in its place or on its path, or a folder that is
    not writable, is an :class:`OutputFolderError` (one line, naming the path)."""
    out = Path(out)
    for ancestor in (out, *out.parents):
        if ancestor.exists() or ancestor.is_symlink():
            if not ancestor.is_dir():
                where = "is" if ancestor == out else f"is below {ancestor}, which is"
                raise OutputFolderError(f"output folder {out} {where} a file, not a folder; "
                                        "choose another --out")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFolderError(f"cannot create output folder {out}: {exc.strerror}; "
                                "choose another --out") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise OutputFolderError(f"output folder {out} is not writable; choose another --out "
                                "or fix its permissions")


def check_target(target: Path) -> None:
    """``target`` must be absent, an empty folder, or a package of the same robot."""
    if target.is_symlink():
        raise OutputFolderError(f"{target} is a symlink, not a generated package; remove it "
                                "or choose another --out (it is never replaced)")
    if not target.exists():
        return
    if not target.is_dir():
        raise OutputFolderError(f"{target} is a file, not a generated package; remove it or "
                                "choose another --out (it is never replaced)")
    if is_package(target, target.name):
        return
    with suppress(OSError):
        if not any(target.iterdir()):
            return
    raise OutputFolderError(f"{target} is a folder but not a generated package of "
                            f"{target.name!r} (no matching manifest.json); move it away or "
                            "choose another --out (it is never replaced)")


def sweep_stale(out: Path) -> list[Path]:
    """Remove the staging folders in ``out`` whose writer is gone; call with ``out``
    locked. Returns the folders removed."""
    removed = []
    for entry in sorted(Path(out).iterdir()):
        if not _STAGING.match(entry.name) or entry.is_symlink() or not entry.is_dir():
            continue
        try:
            with _flock(entry, blocking=False) as free:
                if free is not True:
                    continue   # a live writer holds it (or liveness is unknown)
                shutil.rmtree(entry, ignore_errors=True)
                removed.append(entry)
        except FileNotFoundError:
            continue
    return removed


def recover(target: Path) -> None:
    """Repair a swap cut short between its two renames (call with the parent locked).

    A backup is restored when ``target`` is missing; it is removed when ``target``
    exists and the backup is a generated package; anything else is left alone.
    """
    backup = _backup(target)
    if not (backup.exists() or backup.is_symlink()):
        return
    if not (target.exists() or target.is_symlink()):
        os.rename(backup, target)
    elif is_package(backup):
        shutil.rmtree(backup)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2``); False when unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd = -100
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(a))


def _swap(staging: Path, target: Path) -> None:
    """Put ``staging`` at ``target`` (parent locked, ``target`` checked)."""
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):   # staging now holds the previous package
        shutil.rmtree(staging, ignore_errors=True)
        return
    backup = _backup(target)
    os.rename(target, backup)
    os.rename(staging, target)
    shutil.rmtree(backup, ignore_errors=True)


@contextmanager
def atomic_folder(target: Path) -> Iterator[Path]:
    """Yield a staging folder; on success it replaces ``target`` as a whole.

    Raises :class:`OutputFolderError` before any work when ``target`` cannot be
    written (see the module docstring); an exception in the body removes the
    staging folder and leaves ``target`` byte-identical.
    """
    target = Path(target)
    check_name(target.name)
    out = target.parent
    prepare_out(out)
    with ExitStack() as held:
        with _flock(out):
            sweep_stale(out)
            recover(target)
            check_target(target)
            try:
                staging = Path(tempfile.mkdtemp(
                    prefix=f".{target.name}.staging-{os.getpid()}-", dir=out))
            except OSError as exc:
                raise OutputFolderError(f"cannot write in output folder {out}: "
                                        f"{exc.strerror}; choose another --out") from None
            staging.chmod(0o755)
            held.enter_context(_flock(staging))   # until the swap; a crash releases it
        try:
            yield staging
            with _flock(out):
                recover(target)
                check_target(target)
                _swap(staging, target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
