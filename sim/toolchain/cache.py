"""The build cache: one key recipe, verified entries, one :func:`cached_build`.

Every compiled artefact (extension modules, the simulation kernel, benchmark
harnesses) is built by :func:`cached_build` into

    <root>/<name>/<key[:24]>/<artefact>          (and <artefact>.sha256 beside it)

where ``<root>`` is ``$KANEGEN_CACHE`` or ``~/.cache/kanegen`` and the key is
:func:`sim.toolchain.key.build_key`, the one recipe hashing everything that goes into
a build (sources, headers, compiler, flags, CPU model and flags, Python ABI).

An entry is trusted only if the cache folders and its files are owned by the user
and not group- or world-writable (else :class:`UnsafeCache`, never loaded) and the
artefact matches the size and SHA-256 recorded beside it (checked before it is
loaded, so a truncated library is rebuilt rather than crashing ``dlopen``). A
missing or invalid entry is rebuilt under a per-entry lock: compiled to a
temporary file, renamed into place, its checksum file written atomically after it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import stat
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from codegen import paths
from sim.atomic import atomic_write_bytes
from sim.toolchain import objects
from sim.toolchain.compiler import (
    COMPILE_TIMEOUT,
    Kind,
    build,
    check_compiler_variables,
    compiler_command,
    pass_limit_flags,
    simd_flags,
)
from sim.toolchain.errors import ConfigurationError, NotCached, UnsafeCache
from sim.toolchain.key import SourceText, build_key

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: builds of one key are not serialized
    fcntl = None  # type: ignore[assignment]

#: Environment variable overriding the cache folder.
CACHE_ENV = paths.CACHE_ENV
#: Suffix of the checksum file beside an artefact.
CHECKSUM_SUFFIX = ".sha256"
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")


@dataclass(frozen=True)
class Artefact:
    """A verified compiled artefact.

    Attributes
    ----------
    name : str
        Its name (module name, library or executable stem).
    kind : Kind
    path : Path
        The file.
    key : str
        SHA-256 hex digest of every build input (:func:`build_key`).
    compiled : bool
        Whether this call ran the compiler (``False``: a valid cached entry).
    seconds : float
        Time spent compiling (0 on a cache hit).
    """

    name: str
    kind: Kind
    path: Path
    key: str
    compiled: bool
    seconds: float


# ---------------------------------------------------------------------------
# Root and safety
# ---------------------------------------------------------------------------


def cache_root() -> Path:
    """The cache folder: ``$KANEGEN_CACHE`` or ``~/.cache/kanegen`` (maybe not yet made).

    Raises
    ------
    ConfigurationError
        If it, or its nearest existing parent, is not a folder (naming the variable).
    """
    env = os.environ.get(CACHE_ENV)
    root = Path(env).expanduser() if env else paths.default_cache_root()
    origin = f"{CACHE_ENV}={env}" if env else f"the kanegen cache {root}"
    existing = root
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        where = "is" if existing == root else f"is below {existing}, which is"
        raise ConfigurationError(f"{origin} {where} not a folder; set {CACHE_ENV} to a "
                                 f"folder (created if missing) or unset it")
    return root


def check_environment() -> None:
    """Check every toolchain variable before any work: one line naming a bad one.

    Raises
    ------
    ConfigurationError
        ``$KANEGEN_CC`` / ``$KANEGEN_CXX`` malformed, ``$KANEGEN_CACHE`` not a folder.
    UnsafeCache
        The cache root exists but is not the user's own or is group/world-writable.
    """
    check_compiler_variables()
    root = cache_root()
    if root.is_dir():
        check_safe(root)


def check_safe(path: Path) -> None:
    """Refuse ``path`` unless the user owns it and it is not group/world-writable."""
    if not hasattr(os, "geteuid"):  # pragma: no cover - no POSIX ownership
        return
    st = os.stat(path)
    problems = []
    if st.st_uid != os.geteuid():
        problems.append(f"owned by uid {st.st_uid}, not by you (uid {os.geteuid()})")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        problems.append(f"writable by others (mode {stat.S_IMODE(st.st_mode):o})")
    if problems:
        raise UnsafeCache(f"refusing {path} in the kanegen cache: {' and '.join(problems)}; "
                          f"remove it, or set {CACHE_ENV} to a folder of your own")


def _make_safe_dirs(root: Path, entry: Path) -> None:
    """Create ``root/<name>/<key>``, new folders without group/other write; check each."""
    for path in [root, entry.parent, entry]:
        try:
            path.mkdir(parents=path == root)
        except FileExistsError:
            pass
        else:
            os.chmod(path, stat.S_IMODE(path.stat().st_mode) & ~(stat.S_IWGRP | stat.S_IWOTH))
        check_safe(path)


def _existing_dirs(root: Path, entry: Path) -> list[Path]:
    return [p for p in (root, entry.parent, entry) if p.is_dir()]


def _object_compiler(root: Path, cmd: list[str]) -> Callable[[list[str], str, float], None]:
    """A multi-unit build's unit compiler that shares objects in ``root``
    (:mod:`sim.toolchain.objects`), under the cache's safety checks."""
    def existing(entry: Path) -> None:
        for folder in _existing_dirs(root, entry):
            check_safe(folder)

    def compile_one(argv: list[str], what: str, timeout: float) -> None:
        objects.compile_unit(root, cmd, argv, what, timeout, existing=existing,
                             make=lambda entry: _make_safe_dirs(root, entry))
    return compile_one


# ---------------------------------------------------------------------------
# Entries
# ---------------------------------------------------------------------------


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def checksum_file(artefact: Path) -> Path:
    """The file recording ``artefact``'s key, size and SHA-256."""
    return artefact.with_name(artefact.name + CHECKSUM_SUFFIX)


def read_record(artefact: Path) -> dict | None:
    """The checksum file's record ``{"key", "size", "sha256"}``, or None if unreadable."""
    try:
        record = json.loads(checksum_file(artefact).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) else None


def verify(artefact: Path, key: str) -> str | None:
    """``None`` if ``artefact`` is a valid entry for ``key``, else why it is not.

    Raises :class:`UnsafeCache` if the artefact or its checksum file is not safe.
    """
    record_file = checksum_file(artefact)
    if not artefact.is_file():
        return "missing"
    check_safe(artefact)
    if not record_file.is_file():
        return "no checksum file"
    check_safe(record_file)
    record = read_record(artefact)
    if record is None:
        return "unreadable checksum file"
    if record.get("key") != key:
        return "checksum file of another build"
    if record.get("size") != artefact.stat().st_size:
        return "size differs from the checksum file (truncated?)"
    if record.get("sha256") != _sha256(artefact):
        return "content differs from its checksum"
    return None


@contextlib.contextmanager
def _locked(entry: Path) -> Iterator[None]:
    """Hold the entry's lock: one builder per key, across threads and processes."""
    if fcntl is None:  # pragma: no cover
        yield
        return
    fd = os.open(entry / ".lock", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def cached_build(name: str, sources: Sequence[Path | SourceText], *, kind: Kind,
                 flags: Sequence[str] = (), include_dirs: Sequence[Path | str] = (),
                 system_include_dirs: Sequence[Path | str] = (), libs: Sequence[str] = (),
                 cc: str | Sequence[str] | None = None, language: str = "c",
                 identity: str = "", cache_dir: Path | str | None = None,
                 compile: bool = True, force: bool = False,
                 timeout: float = COMPILE_TIMEOUT, simd: bool | None = None,
                 unit_flags: Mapping[str, Sequence[str]] | None = None,
                 on_compile: Callable[[], None] | None = None) -> Artefact:
    """The verified cached artefact of a build, compiling it if needed (and allowed).

    Parameters
    ----------
    name : str
        The artefact's name: a module name for :attr:`Kind.EXTENSION` (it must match
        its ``PyInit_<name>``), the library or executable stem otherwise.
    sources : sequence of Path or SourceText
        Files compiled in place, or texts written into the entry first.
    kind : Kind
        Extension module, shared library or executable.
    flags : sequence of str
        Compiler flags (the kind's ``-shared -fPIC`` are added).
    include_dirs : sequence of path
        ``-I`` folders whose headers enter the key (and the sources' own folders).
    system_include_dirs : sequence of path
        ``-I`` folders not hashed (Python, numpy; a library named in ``identity``).
    libs : sequence of str
        Linker arguments after the sources (``-lm``).
    cc : str or sequence of str, optional
        The compiler command; default from the environment for ``language``.
    language : ``"c"`` or ``"c++"``
    identity : str
        Extra key text.
    cache_dir : path, optional
        The cache root; default :func:`cache_root`.
    compile : bool
        ``False``: raise :class:`NotCached` rather than compile.
    force : bool
        Compile even if a valid entry exists.
    timeout : float
        Seconds before the compiler is killed.
    simd : bool, optional
        C builds: False compiles the scalar code only (``-DKG_SIMD=0``), True SIMD lanes
        where the target has them; None follows ``$KANEGEN_SIMD``
        (:func:`~sim.toolchain.compiler.simd_flags`). Part of the key.
    unit_flags : mapping of str to sequence of str, optional
        Extra flags of one source, by file name (:func:`~sim.toolchain.compiler.build`).
        Part of the key.
    on_compile : callable, optional
        Called once right before the compiler runs (not when the cache has the artefact),
        e.g. to say that an import takes seconds.

    Raises
    ------
    ConfigurationError, CompilerUnavailable, CompilationFailed, UnsafeCache, NotCached
    """
    texts = [s for s in sources if isinstance(s, SourceText)]
    for plain in (name, *(t.name for t in texts)):
        if not _NAME.fullmatch(plain):
            raise ValueError(f"{plain!r} is not a plain file name (artefact {name!r})")
    cmd = compiler_command(cc, language=language)
    if language == "c":
        flags = [*flags, *simd_flags(simd), *pass_limit_flags(cmd)]   # in the key
    files = [Path(s).resolve() for s in sources if not isinstance(s, SourceText)]
    hashed_dirs = list(dict.fromkeys([*(Path(d).resolve() for d in include_dirs),
                                      *(p.parent for p in files)]))
    unit_flags = {unit: tuple(unit_flags[unit]) for unit in sorted(unit_flags or {})}
    if unit_flags:
        identity += "|unit flags " + json.dumps(unit_flags)
    key = build_key(kind, cmd, flags, [*texts, *files], header_dirs=hashed_dirs, libs=libs,
                    identity=identity)
    root = Path(cache_dir).expanduser() if cache_dir else cache_root()
    entry = root / name / key[:24]
    artefact = entry / kind.file_name(name)
    for folder in _existing_dirs(root, entry):
        check_safe(folder)
    why = "forced" if force else verify(artefact, key)
    if why is None:
        return Artefact(name, kind, artefact, key, compiled=False, seconds=0.0)
    if not compile:
        raise NotCached(f"{kind.value} {name} is not cached ({why}: {artefact}) and may "
                        f"not be compiled now")
    _make_safe_dirs(root, entry)
    with _locked(entry):
        if not force and verify(artefact, key) is None:   # built while we waited
            return Artefact(name, kind, artefact, key, compiled=False, seconds=0.0)
        if not entry.is_dir():   # pruned while we waited (sim.toolchain.prune): make it again
            _make_safe_dirs(root, entry)
        for leftover in entry.glob(".*.tmp"):   # every write here holds the lock: a
            leftover.unlink(missing_ok=True)    # .tmp is a killed build's
        for text in texts:
            atomic_write_bytes(entry / text.name, text.text.encode(), 0o644)
        fd, tmp = tempfile.mkstemp(dir=entry, prefix=f".{artefact.name}.", suffix=".tmp")
        os.close(fd)
        try:
            if on_compile is not None:
                on_compile()
            start = time.perf_counter()
            build(cmd, kind, [*(entry / t.name for t in texts), *files], tmp, flags=flags,
                  include_dirs=[*hashed_dirs, *system_include_dirs], libs=libs,
                  what=f"{kind.value} {name}", unit_flags=unit_flags, timeout=timeout,
                  compile_unit=_object_compiler(root, list(cmd)))
            seconds = time.perf_counter() - start
            os.chmod(tmp, 0o755)
            record = {"key": key, "size": os.stat(tmp).st_size, "sha256": _sha256(Path(tmp))}
            os.replace(tmp, artefact)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
        atomic_write_bytes(checksum_file(artefact), json.dumps(record, indent=1).encode(), 0o644)
    return Artefact(name, kind, artefact, key, compiled=True, seconds=seconds)
