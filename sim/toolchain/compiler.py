"""The C/C++ compiler: which command, which flags, what it builds, running it.

The compiler is ``$KANEGEN_CC`` (C) or ``$KANEGEN_CXX`` (C++), a shell-style command,
else sysconfig's ``CC`` / ``CXX``, else ``cc`` / ``c++``. A malformed variable is a
:class:`~sim.toolchain.errors.ConfigurationError` naming it; a compiler that cannot be
found or started is :class:`~sim.toolchain.errors.CompilerUnavailable`; one that exits
with an error is :class:`~sim.toolchain.errors.CompilationFailed` with its message.
"""

from __future__ import annotations

import concurrent.futures
import enum
import functools
import importlib.machinery
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from sim.toolchain.errors import CompilationFailed, CompilerUnavailable, ConfigurationError

#: Environment variables choosing the compilers (shell-style commands).
CC_ENV = "KANEGEN_CC"
CXX_ENV = "KANEGEN_CXX"

#: Optimisation and code-generation flags. ``-ffp-contract=fast`` lets the compiler fuse
#: a*b + c into one FMA where the CPU has it: g++ does by default, but gcc in an ISO C
#: mode (``-std=c99``) does not (panda's τ: 163 → 122 ns in a C loop).
OPT_FLAGS: tuple[str, ...] = ("-O3", "-march=native", "-ffp-contract=fast", "-fPIC")
#: Language and warning flags used for builds; a call of an undeclared function is an
#: error at compile time (C99 would warn, then fail only at import: "undefined symbol").
STD_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra",
                              "-Werror=implicit-function-declaration")
#: Strict flags the generated robot sources must pass (for tests/CI).
STRICT_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror")
#: ``KANEGEN_SIMD=0`` builds the scalar code only (``-DKG_SIMD=0``: ``KG_SIMD_W`` is 1 in
#: ``kg_simd.h``); unset or ``1``: SIMD lanes where the target has them. The flag is in
#: the build key, so both builds live side by side in the cache.
SIMD_ENV = "KANEGEN_SIMD"
#: GCC's limits on four passes whose cost grows faster than the size of a function
#: (the combiner's 3- and 4-instruction combinations; LRA's reload candidates; the
#: alias walks of value numbering and of dead-store elimination). The generated
#: functions are long straight-line bodies: with the limits GCC 12 emits the same
#: instructions (per function within ±1 %, general12) in 20-33 % less compile time
#: (general12.c 17.1 → 12.0 CPU s, a SIMD part 10.0 → 6.7). C builds add them when the
#: compiler accepts them (:func:`pass_limit_flags`); they are in the build key.
GCC_PASS_LIMITS: tuple[str, ...] = (
    "--param=max-combine-insns=2",
    "--param=lra-max-considered-reload-pseudos=100",
    "--param=sccvn-max-alias-queries-per-access=100",
    "--param=dse-max-alias-queries-per-store=32",
)
#: Seconds before a compiler run is killed.
COMPILE_TIMEOUT = 1800.0

_LANGUAGES = {"c": (CC_ENV, "CC", "cc"), "c++": (CXX_ENV, "CXX", "c++")}


class Kind(enum.Enum):
    """What a build produces."""

    #: A CPython extension module (``<name><EXT_SUFFIX>``), imported with importlib.
    EXTENSION = "extension"
    #: A shared library for ctypes (``lib<name>.so`` / ``.dylib``).
    SHARED = "shared"
    #: An executable (a benchmark harness).
    EXECUTABLE = "executable"

    def file_name(self, name: str) -> str:
        """The artefact's file name for ``name``."""
        if self is Kind.EXTENSION:
            return name + importlib.machinery.EXTENSION_SUFFIXES[0]
        if self is Kind.SHARED:
            return f"lib{name}{'.dylib' if sys.platform == 'darwin' else '.so'}"
        return name

    def flags(self) -> list[str]:
        """Flags this kind adds (before the sources)."""
        return [] if self is Kind.EXECUTABLE else ["-shared", "-fPIC"]

    def link_flags(self) -> list[str]:
        """Flags this kind adds after the sources."""
        if self is Kind.EXTENSION and sys.platform == "darwin":
            return ["-undefined", "dynamic_lookup"]
        return []


def split_command(value: str, origin: str) -> list[str]:
    """Split a shell-style compiler command; ``origin`` names where it came from.

    Raises
    ------
    ConfigurationError
        One line naming ``origin`` when the quoting is broken or the command empty.
    """
    try:
        argv = shlex.split(value)
    except ValueError as exc:
        raise ConfigurationError(
            f"{origin}={value!r} is not a valid shell-style command ({exc}); fix its "
            f"quoting, e.g. {origin}='gcc -O2', or unset it") from None
    if not argv:
        raise ConfigurationError(f"{origin}={value!r} names no compiler; set it to a "
                                 f"command such as 'gcc' or unset it")
    return argv


def compiler_command(cc: str | Sequence[str] | None = None, *, language: str = "c"
                     ) -> list[str]:
    """The compiler command, its first element an absolute path.

    Parameters
    ----------
    cc : str or sequence of str, optional
        The command (a string is split shell-style); default ``$KANEGEN_CC``
        (``$KANEGEN_CXX`` for C++), else sysconfig's ``CC`` (``CXX``), else ``cc``
        (``c++``).
    language : ``"c"`` or ``"c++"``

    Raises
    ------
    ConfigurationError
        If the environment variable (or ``cc``) is malformed.
    CompilerUnavailable
        If the executable cannot be found.
    """
    env, config_var, fallback = _LANGUAGES[language]
    from_sysconfig = False
    if cc is None and os.environ.get(env):
        argv = split_command(os.environ[env], env)
    elif cc is None:
        from_sysconfig = True
        argv = shlex.split(sysconfig.get_config_var(config_var) or fallback) or [fallback]
    elif isinstance(cc, str):
        argv = split_command(cc, "the compiler command")
    else:
        argv = [str(a) for a in cc]
        if not argv:
            raise ConfigurationError("the compiler command is empty")
    exe = shutil.which(argv[0])
    if exe is None and from_sysconfig:
        argv, exe = [fallback], shutil.which(fallback)
    if exe is None:
        raise CompilerUnavailable(f"{language.upper()} compiler {argv[0]!r} not found "
                                  f"(set ${env} to choose one)", cmd=argv)
    return [exe, *argv[1:]]


def simd_flags(simd: bool | None = None) -> tuple[str, ...]:
    """The flags a C build gets for its SIMD lanes: ``("-DKG_SIMD=0",)`` for the scalar
    code only, else ().

    ``simd`` True or False decides; None (the default) follows ``$KANEGEN_SIMD``
    (0: scalar; unset or 1: lanes).

    Raises
    ------
    ConfigurationError
        One line naming the variable when it is neither 0 nor 1.
    """
    if simd is not None:
        return () if simd else ("-DKG_SIMD=0",)
    value = os.environ.get(SIMD_ENV, "").strip()
    if value in ("", "1"):
        return ()
    if value == "0":
        return ("-DKG_SIMD=0",)
    raise ConfigurationError(f"{SIMD_ENV}={value!r} must be 0 (scalar code only) or 1 (SIMD "
                             f"lanes, the default); set it to 0 or 1, or unset it")


def check_compiler_variables() -> None:
    """Parse ``$KANEGEN_CC`` and ``$KANEGEN_CXX`` if set (:class:`ConfigurationError`)."""
    for env, _, _ in _LANGUAGES.values():
        if os.environ.get(env):
            split_command(os.environ[env], env)
    simd_flags()


@functools.cache
def _version(exe: str, size: int, mtime_ns: int) -> str:
    try:
        proc = subprocess.run([exe, "--version"], capture_output=True, text=True,
                              timeout=60, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return (proc.stdout.splitlines() or ["unknown"])[0].strip()


def compiler_version(cmd: Sequence[str]) -> str:
    """First line of ``<cmd[0]> --version`` (cached per executable and its mtime)."""
    stat = os.stat(cmd[0])
    return _version(cmd[0], stat.st_size, stat.st_mtime_ns)


@functools.cache
def _accepts(argv: tuple[str, ...], size: int, mtime_ns: int) -> bool:
    try:
        proc = subprocess.run([*argv, "-Werror", "-x", "c", "-c", os.devnull, "-o", os.devnull],
                              capture_output=True, text=True, timeout=60, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return proc.returncode == 0 and not proc.stderr.strip()


def pass_limit_flags(cmd: Sequence[str]) -> tuple[str, ...]:
    """:data:`GCC_PASS_LIMITS` if the C compiler ``cmd`` compiles an empty file with them
    silently (GCC; not Clang, which warns that they are unused), else none. One probe per
    command and executable (size and mtime)."""
    stat = os.stat(cmd[0])
    if _accepts((*cmd, *GCC_PASS_LIMITS), stat.st_size, stat.st_mtime_ns):
        return GCC_PASS_LIMITS
    return ()


def compiler_identity(cmd: Sequence[str]) -> str:
    """The command, its executable's size and mtime and its version: a key part."""
    stat = os.stat(cmd[0])
    return (f"{shlex.join(cmd)}|{stat.st_size}|{stat.st_mtime_ns}|"
            f"{_version(cmd[0], stat.st_size, stat.st_mtime_ns)}")


def python_include_dirs() -> list[str]:
    """Python's and numpy's include folders (for extension modules)."""
    import numpy

    paths = sysconfig.get_paths()
    dirs = [paths["include"], paths.get("platinclude", paths["include"]), numpy.get_include()]
    return list(dict.fromkeys(dirs))


def command_line(cmd: Sequence[str], kind: Kind, sources: Iterable[Path | str],
                 output: Path | str, *, flags: Sequence[str] = (),
                 include_dirs: Iterable[Path | str] = (), libs: Sequence[str] = ()
                 ) -> list[str]:
    """The full compiler invocation building ``output`` from ``sources``."""
    return [*cmd, *flags, *kind.flags(), *(f"-I{d}" for d in include_dirs),
            *(str(s) for s in sources), "-o", str(output), *kind.link_flags(), *libs]


def run_compiler(argv: Sequence[str], what: str, timeout: float = COMPILE_TIMEOUT) -> None:
    """Run a compiler invocation.

    Raises
    ------
    CompilerUnavailable
        If it cannot be started.
    CompilationFailed
        If it exits with an error (or is killed after ``timeout`` seconds).
    """
    try:
        proc = subprocess.run(list(argv), capture_output=True, text=True, timeout=timeout,
                              check=False)
    except subprocess.TimeoutExpired:
        raise CompilationFailed(what, argv, -1, f"killed after {timeout:g} s") from None
    except OSError as exc:
        raise CompilerUnavailable(f"could not run the compiler {argv[0]!r}: {exc}",
                                  cmd=argv) from None
    if proc.returncode != 0:
        raise CompilationFailed(what, argv, proc.returncode, proc.stderr)


def build_jobs() -> int:
    """Compiler processes run at once: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _size(path: Path | str) -> int:
    """A source's size in bytes (0 if unreadable): the proxy of its compile time."""
    try:
        return os.path.getsize(path)
    except OSError:
        return 0


def build(cmd: Sequence[str], kind: Kind, sources: Sequence[Path | str], output: Path | str,
          *, flags: Sequence[str] = (), include_dirs: Iterable[Path | str] = (),
          libs: Sequence[str] = (), what: str = "build",
          unit_flags: Mapping[str, Sequence[str]] | None = None,
          timeout: float = COMPILE_TIMEOUT,
          compile_unit: Callable[[list[str], str, float], None] | None = None) -> None:
    """Build ``output`` from ``sources``: one compiler run for one source; for several
    (or with ``unit_flags``), each translation unit compiled to an object file (``-c``)
    by :func:`build_jobs` compilers at once (the largest files first, so that a long unit
    does not start last while the other compilers idle), then one link.

    ``unit_flags[file name]`` are added after ``flags`` for that source only (a later
    ``-O`` wins). The objects are written beside ``output`` as
    ``.<output name>.<k>.o.tmp`` and removed afterwards; the link adds nothing but the
    kind's flags (``-shared``). ``compile_unit(argv, what, timeout)`` runs each unit's
    ``-c`` command (default :func:`run_compiler`; the cache's shares objects between
    builds: :mod:`sim.toolchain.objects`).

    Raises
    ------
    CompilerUnavailable, CompilationFailed
    """
    sources = list(sources)
    unit_flags = dict(unit_flags or {})
    if len(sources) < 2 and not unit_flags:
        run_compiler(command_line(cmd, kind, sources, output, flags=flags,
                                  include_dirs=include_dirs, libs=libs), what, timeout)
        return
    output = Path(output)
    objects = [output.with_name(f".{output.name}.{k}.o.tmp") for k in range(len(sources))]
    code = [*flags, *(["-fPIC"] if kind is not Kind.EXECUTABLE and "-fPIC" not in flags
                      else [])]
    includes = [f"-I{d}" for d in include_dirs]
    runs = [[*cmd, *code, *unit_flags.get(Path(src).name, ()), *includes, "-c", str(src),
             "-o", str(obj)]
            for src, obj in zip(sources, objects, strict=True)]
    order = sorted(range(len(runs)), key=lambda k: -_size(sources[k]))   # longest first
    try:
        with concurrent.futures.ThreadPoolExecutor(min(build_jobs(), len(runs))) as pool:
            unit = compile_unit or run_compiler
            for done in [pool.submit(unit, runs[k], what, timeout) for k in order]:
                done.result()
        run_compiler([*cmd, *flags, *kind.flags(), *(str(o) for o in objects), "-o",
                      str(output), *kind.link_flags(), *libs], what, timeout)
    finally:
        for obj in objects:
            obj.unlink(missing_ok=True)


def compile_shared(sources: Iterable[Path | str], output: Path | str, *,
                   include_dirs: Iterable[Path | str] = (),
                   cflags: Sequence[str] = OPT_FLAGS + STD_FLAGS,
                   extra_flags: Sequence[str] = (), cc: str | Sequence[str] | None = None,
                   timeout: float = COMPILE_TIMEOUT) -> Path:
    """Compile C sources into a shared library at ``output``: uncached, for one-off builds.

    Only for tests of C on its own; everything kanegen loads goes through
    :func:`sim.toolchain.cache.cached_build` (keyed, verified). The library is written to
    a temporary file beside ``output`` and renamed into place.

    Raises
    ------
    CompilerUnavailable, CompilationFailed
    """
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=output.parent, prefix=f".{output.name}.", suffix=".tmp")
    os.close(fd)
    try:
        argv = command_line(compiler_command(cc), Kind.SHARED, sources, tmp, flags=cflags,
                            include_dirs=include_dirs, libs=extra_flags)
        run_compiler(argv, str(output.name), timeout)
        os.replace(tmp, output)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return output
