"""Object files shared between builds: one translation unit compiled once per cache.

A multi-unit build (:func:`sim.toolchain.compiler.build`) compiles each unit to an object
file. Two builds often compile the same unit with the same code-generation flags: a
package's extension and the bench's C loops compile the same generated parts of a large
package (solo12's four, each 10-25 s of gcc -O3). :func:`compile_unit` keeps each object
under ``<root>/objects/<key>/unit.o`` (the cache's own entry layout, so
:func:`sim.toolchain.prune.prune` ages them out like any entry) and copies it instead of
compiling again.

The key is what decides the object's bytes: the compiler's identity, the code-generation
flags (the compile command without its ``-I``, ``-D``, ``-U`` arguments, its ``-c`` source
and ``-o`` output, duplicates dropped keeping the last, since a later flag wins) and the
unit *preprocessed* with those ``-I``/``-D``/``-U`` (``-E -P``: the text the compiler
proper sees, with every header and macro in it). So a unit shares its object across
builds whose include paths or macros differ only where the unit does not look. A unit
that does not preprocess is compiled as usual, and reports its error there.
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

from sim.atomic import atomic_write_bytes
from sim.toolchain.compiler import compiler_identity, run_compiler

#: The key recipe's version: change it when the key's inputs change.
RECIPE = "objects 1"
#: The cache entry name of the objects (``<root>/objects/<key[:24]>/``).
ENTRY = "objects"
_PREPROCESSOR_ONLY = ("-I", "-D", "-U", "-include", "-isystem", "-iquote")


def _split(argv: list[str]) -> tuple[list[str], list[str], str, str]:
    """(code-generation flags, preprocessor flags, source, output) of ``cmd … -c src -o obj``
    (each ``-I dir``-style pair kept whole)."""
    flags, preprocessor, source, output = [], [], "", ""
    k = 0
    while k < len(argv):
        arg = argv[k]
        if arg == "-c":
            source, k = argv[k + 1], k + 2
            continue
        if arg == "-o":
            output, k = argv[k + 1], k + 2
            continue
        if arg in _PREPROCESSOR_ONLY:             # the value is the next argument
            preprocessor += argv[k:k + 2]
            k += 2
            continue
        if arg.startswith(_PREPROCESSOR_ONLY):
            preprocessor.append(arg)
        else:
            flags.append(arg)
        k += 1
    return flags, preprocessor, source, output


def _last_wins(flags: list[str]) -> list[str]:
    """``flags`` without repeats, each at its last position (a later flag wins)."""
    seen: set[str] = set()
    kept = []
    for flag in reversed(flags):
        if flag not in seen:
            seen.add(flag)
            kept.append(flag)
    return kept[::-1]


def object_key(cmd: list[str], argv: list[str], timeout: float) -> str | None:
    """The key of the object ``argv`` (``[*cmd, flags…, -c src, -o obj]``) compiles, or None
    if the unit does not preprocess."""
    flags, preprocessor, source, _ = _split(argv[len(cmd):])
    try:
        proc = subprocess.run([*cmd, *flags, *preprocessor, "-E", "-P", source],
                              capture_output=True, timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if proc.returncode != 0:
        return None
    digest = hashlib.sha256()
    for label, data in (("recipe", RECIPE.encode()), ("compiler", compiler_identity(cmd).encode()),
                        ("flags", shlex.join(_last_wins(flags)).encode()),
                        ("unit", proc.stdout)):
        digest.update(label.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return digest.hexdigest()


def compile_unit(root: Path, cmd: list[str], argv: list[str], what: str, timeout: float, *,
                 existing: Callable[[Path], None], make: Callable[[Path], None]) -> None:
    """Run ``argv`` (``[*cmd, flags…, -c src, -o obj]``), or copy its object from
    ``root/objects`` when a build compiled the same unit before; store what it compiles.
    ``existing(entry)`` checks the entry's existing folders before a read, ``make(entry)``
    creates them (the cache's safety checks, :mod:`sim.toolchain.cache`)."""
    key = object_key(cmd, argv, timeout)
    output = Path(_split(argv[len(cmd):])[3])
    if key is None:
        run_compiler(argv, what, timeout)
        return
    entry = root / ENTRY / key[:24]
    cached = entry / "unit.o"
    stamp = entry / "key"
    existing(entry)
    try:
        if stamp.read_text(encoding="utf-8") == key and cached.is_file():
            shutil.copyfile(cached, output)
            return
    except OSError:
        pass
    run_compiler(argv, what, timeout)
    try:
        make(entry)
        fd, tmp = tempfile.mkstemp(dir=entry, prefix=".unit.", suffix=".tmp")
        os.close(fd)
        try:
            shutil.copyfile(output, tmp)
            os.chmod(tmp, 0o644)
            os.replace(tmp, cached)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        atomic_write_bytes(stamp, key.encode(), 0o644)   # last: the object is complete
    except OSError:
        pass   # a cache that cannot keep the object costs a compile next time, nothing else
