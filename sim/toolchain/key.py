"""The one cache-key recipe of every compiled artefact.

:func:`build_key` hashes everything that goes into a build: the recipe version, the
output kind, the Python ABI and numpy, the platform, the CPU's model and feature
flags (a ``-march=native`` build must never run on another CPU), the compiler
(command, executable size and mtime, version), the flags and libraries, every
source and every header a source includes from the hashed include folders
(:func:`included_headers`: the ``#include`` lines, followed through the headers).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import platform
import re
import shlex
import sys
import sysconfig
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from sim.toolchain.compiler import Kind, compiler_identity

#: Bump to invalidate every cached build when the recipe changes.
RECIPE_VERSION = "2"

_INCLUDE = re.compile(rb'^[ \t]*#[ \t]*include[ \t]*[<"]([^">\r\n]+)[">]', re.MULTILINE)


@dataclass(frozen=True)
class SourceText:
    """A source given as text (written into the cache entry and compiled from there)."""

    name: str
    text: str


def cpuinfo(keys: tuple[str, ...]) -> str | None:
    """The value of the first /proc/cpuinfo line starting with one of ``keys``, or None."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.startswith(keys):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return None


def cpu_id() -> str:
    """The CPU's model and feature flags: ``-march=native`` builds must not cross CPUs."""
    fields = [cpuinfo((k,)) for k in ("model name", "flags", "Features", "CPU part")]
    found = [f for f in fields if f]
    return " | ".join(found) or f"{platform.processor()} | {platform.machine()}"


def _python_abi() -> str:
    import numpy

    return "|".join([sys.version, sys.implementation.cache_tag or "",
                     importlib.machinery.EXTENSION_SUFFIXES[0],
                     str(sysconfig.get_config_var("SOABI")), numpy.__version__])


def build_key(kind: Kind, cmd: Sequence[str], flags: Sequence[str], sources: Sequence[Path |
              SourceText], *, header_dirs: Sequence[Path] = (), libs: Sequence[str] = (),
              identity: str = "") -> str:
    """The one cache key recipe: SHA-256 of labelled, length-prefixed build inputs.

    Parameters
    ----------
    kind : Kind
    cmd : sequence of str
        The resolved compiler command (:func:`~sim.toolchain.compiler.compiler_command`).
    flags, libs : sequence of str
    sources : sequence of Path or SourceText
        Hashed by name and content.
    header_dirs : sequence of Path
        The headers the sources include from them are hashed by name and content
        (:func:`included_headers`).
    identity : str
        Extra text (e.g. the version of a header-only library).
    """
    parts: list[tuple[str, bytes]] = [
        ("recipe", RECIPE_VERSION.encode()),
        ("kind", kind.value.encode()),
        ("python", _python_abi().encode()),
        ("platform", f"{sys.platform}|{platform.machine()}".encode()),
        ("cpu", cpu_id().encode()),
        ("compiler", compiler_identity(cmd).encode()),
        ("flags", shlex.join(flags).encode()),
        ("libs", shlex.join(libs).encode()),
        ("identity", identity.encode()),
    ]
    texts = []
    for src in sources:
        if isinstance(src, SourceText):
            texts.append(src.text.encode())
            parts.append((f"text:{src.name}", texts[-1]))
        else:
            texts.append(Path(src).read_bytes())
            parts.append((f"source:{src.name}", texts[-1]))
    for header, data in included_headers(texts, header_dirs):
        parts.append((f"header:{header.name}", data))
    digest = hashlib.sha256()
    for label, data in parts:
        digest.update(label.encode())
        digest.update(len(data).to_bytes(8, "little"))
        digest.update(data)
    return digest.hexdigest()


def included_headers(texts: Sequence[bytes], header_dirs: Sequence[Path]
                     ) -> list[tuple[Path, bytes]]:
    """The headers that C/C++ ``texts`` include from ``header_dirs``, and their bytes.

    Every ``#include "name"`` or ``#include <name>`` line, conditional ones too, is
    looked up in ``header_dirs`` in order (as ``-I`` does) and the headers found are
    followed in turn; names found in none of them (the system's, Python's, a library
    named in the key's identity) are not. So a header of the folder that no source
    reaches (a CasADi header beside kanegen's C) does not enter the key, and the key of
    a generated package's C is known as soon as its C files are written. Sorted by
    path; each header once.
    """
    dirs = [Path(d) for d in header_dirs]
    found: dict[Path, bytes] = {}
    pending = list(texts)
    while pending:
        for name in _INCLUDE.findall(pending.pop()):
            for folder in dirs:
                path = folder / name.decode(errors="replace")
                if path in found:
                    break
                if path.is_file():
                    found[path] = data = path.read_bytes()
                    pending.append(data)
                    break
    return sorted(found.items())
