"""The build toolchain: compile C/C++ into cached, verified artefacts.

One function builds every compiled artefact — the generated packages' extension
modules, the simulation kernel (a shared library for ctypes) and the benchmark
harnesses (executables): :func:`cached_build`, with verified cache entries
(:mod:`sim.toolchain.cache`) and one key recipe (:mod:`sim.toolchain.key`). The compiler
and its flags are in :mod:`sim.toolchain.compiler`, extension modules in
:mod:`sim.toolchain.extension`, the error family in :mod:`sim.toolchain.errors`:

- :class:`CompilerUnavailable` — no compiler at all: the only error a caller may
  fall back from (the loader's numpy module, with one warning);
- :class:`CompilationFailed` — the compiler's message, e.g. for broken generated C;
- :class:`ConfigurationError` — ``$KANEGEN_CC``/``$KANEGEN_CXX``/``$KANEGEN_CACHE``
  malformed (one line naming it; :func:`check_environment` checks them up front);
- :class:`UnsafeCache` — a cache folder or entry not the user's own or writable by
  others, never loaded;
- :class:`NotCached` — a build that may not be compiled now is not in the cache.

Typical use::

    art = cached_build("planar2_simulate", [kernel_c, folder / "planar2.c"],
                       kind=Kind.SHARED, flags=FLAGS, include_dirs=[folder], libs=["-lm"])
    lib = ctypes.CDLL(str(art.path))
"""

from sim.toolchain.cache import (
    CACHE_ENV,
    Artefact,
    cache_root,
    cached_build,
    check_environment,
    verify,
)
from sim.toolchain.compiler import (
    CC_ENV,
    CXX_ENV,
    GCC_PASS_LIMITS,
    OPT_FLAGS,
    SIMD_ENV,
    STD_FLAGS,
    STRICT_FLAGS,
    Kind,
    compile_shared,
    compiler_command,
    compiler_version,
    pass_limit_flags,
    python_include_dirs,
    simd_flags,
)
from sim.toolchain.errors import (
    BuildError,
    CompilationFailed,
    CompilerUnavailable,
    ConfigurationError,
    NotCached,
    UnsafeCache,
)
from sim.toolchain.extension import (
    build_extension,
    build_module,
    ensure_built,
    ensure_module,
    load_extension,
)
from sim.toolchain.key import SourceText, build_key, cpu_id, cpuinfo

__all__ = [
    "CACHE_ENV",
    "CC_ENV",
    "CXX_ENV",
    "GCC_PASS_LIMITS",
    "OPT_FLAGS",
    "SIMD_ENV",
    "STD_FLAGS",
    "STRICT_FLAGS",
    "Artefact",
    "BuildError",
    "CompilationFailed",
    "CompilerUnavailable",
    "ConfigurationError",
    "Kind",
    "NotCached",
    "SourceText",
    "UnsafeCache",
    "build_extension",
    "build_key",
    "build_module",
    "cache_root",
    "cached_build",
    "check_environment",
    "compile_shared",
    "compiler_command",
    "compiler_version",
    "cpu_id",
    "cpuinfo",
    "ensure_built",
    "ensure_module",
    "load_extension",
    "pass_limit_flags",
    "python_include_dirs",
    "simd_flags",
    "verify",
]
