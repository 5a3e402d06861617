"""Native timing loops: render a harness template, compile it (cached), run it.

Harness binaries live in ``<kanegen cache>/bench/<name>/<key>/``, the key a hash of
the rendered source, every other source and header, the compiler command and its
identity, the flags and the CPU, so a cached binary is reused only when nothing that
went into it changed. Compilation writes to a temporary file and renames it.
"""

from __future__ import annotations

import json
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from sim import build


class NativeError(RuntimeError):
    """A harness could not be built or run (the message says why)."""


@dataclass(frozen=True)
class Executable:
    """A compiled harness: where it is, whether it was just compiled, how."""

    path: Path
    cached: bool
    command: tuple[str, ...]


def compiler_version(cmd: Sequence[str]) -> str:
    """First line of ``cc --version``."""
    try:
        proc = subprocess.run([cmd[0], "--version"], capture_output=True, text=True,
                              timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return (proc.stdout.splitlines() or ["unknown"])[0].strip()


def cpu_name() -> str:
    """The CPU's model name from /proc/cpuinfo (or the platform's processor string)."""
    return (build.cpuinfo(("model name", "Model", "Hardware")) or platform.processor()
            or platform.machine())


def executable(name: str, source: str, suffix: str, cmd: Sequence[str], flags: Sequence[str],
               *, inputs: Sequence[Path] = (), include_dirs: Sequence[Path] = (),
               libs: Sequence[str] = (), identity: str = "", timeout: float = 1800.0,
               compile_allowed: bool = True) -> Executable:
    """The cached harness binary for ``source`` (compiling it if needed and allowed).

    ``inputs`` are further sources compiled with it (their bytes and every header
    beside them enter the key); ``identity`` is extra text for the key (e.g. the
    version of a header library).
    """
    exe = shutil.which(cmd[0])
    if exe is None:
        raise NativeError(f"compiler {cmd[0]!r} not found")
    stat = os.stat(exe)
    parts = [("source", source.encode()), ("cmd", shlex.join(cmd).encode()),
             ("exe", f"{exe}|{stat.st_size}|{stat.st_mtime_ns}".encode()),
             ("flags", shlex.join(flags).encode()), ("libs", shlex.join(libs).encode()),
             ("cpu", build.cpu_id().encode()), ("identity", identity.encode())]
    headers: set[Path] = set()
    for path in inputs:
        parts.append((f"input:{path.name}", path.read_bytes()))
        headers.update(path.parent.glob("*.h"))
    for path in sorted(headers):
        parts.append((f"header:{path.name}", path.read_bytes()))
    key = build.build_key(parts)
    folder = build.cache_root() / "bench" / name / key[:24]
    target = folder / name
    command = (exe, *flags, *(f"-I{d}" for d in include_dirs))
    if target.exists():
        return Executable(target, True, command)
    if not compile_allowed:
        raise NativeError("not cached")
    folder.mkdir(parents=True, exist_ok=True)
    src = folder / f"{name}{suffix}"
    fd, tmp_src = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=suffix)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(source)
    os.replace(tmp_src, src)   # concurrent builds of one key write identical sources
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
    os.close(fd)
    argv = [*command, str(src), *(str(p) for p in inputs), "-o", tmp, *libs]
    try:
        try:
            proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout,
                                  check=False)
        except (OSError, subprocess.TimeoutExpired) as exc:
            raise NativeError(f"could not run the compiler: {exc}") from exc
        if proc.returncode != 0:
            tail = "\n".join(proc.stderr.strip().splitlines()[-8:])
            raise NativeError(f"compilation failed ({shlex.join(argv)}):\n{tail}")
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return Executable(target, False, command)


def run_json(argv: Sequence[str], timeout: float = 1800.0) -> dict:
    """Run a harness and parse the JSON it prints."""
    try:
        proc = subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                              timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise NativeError(f"harness did not run: {exc}") from exc
    if proc.returncode != 0:
        raise NativeError(f"harness exited with status {proc.returncode}: "
                          f"{proc.stderr.strip()[-500:]}")
    try:
        return json.loads(proc.stdout)
    except json.JSONDecodeError as exc:
        raise NativeError(f"harness printed no JSON ({exc}): {proc.stdout[:200]!r}") from exc
