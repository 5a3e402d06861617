"""CPython extension modules: build with :func:`~sim.toolchain.cache.cached_build`, import.

:func:`build_module` compiles C sources into an extension module (cached and verified
like every artefact) and imports it; :func:`build_extension` does so for the files of
a generated package folder (its include path). Nothing is rendered here.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import threading
import types
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sim.toolchain.cache import Artefact, SourceText, cached_build
from sim.toolchain.compiler import OPT_FLAGS, STD_FLAGS, Kind, python_include_dirs

_loaded: dict[tuple[str, Path], types.ModuleType] = {}
_loaded_lock = threading.Lock()


def load_extension(path: Path | str, module: str) -> types.ModuleType:
    """Import a compiled extension file (not registered in ``sys.modules``).

    Loading the same file again returns the same module object. Call it only on a
    path :func:`~sim.toolchain.cache.cached_build` returned (a verified entry).
    """
    path = Path(path)
    with _loaded_lock:
        cached = _loaded.get((module, path))
        if cached is not None:
            return cached
        loader = importlib.machinery.ExtensionFileLoader(module, str(path))
        mod_spec = importlib.util.spec_from_file_location(module, path, loader=loader)
        assert mod_spec is not None
        mod = importlib.util.module_from_spec(mod_spec)
        loader.exec_module(mod)
        _loaded[(module, path)] = mod
        return mod


def ensure_module(module: str, sources: Sequence[Path | SourceText], *,
                  include_dirs: Sequence[Path | str] = (),
                  cflags: Sequence[str] = OPT_FLAGS + STD_FLAGS, **options: Any) -> Artefact:
    """The cached, verified extension module ``module`` built from ``sources``.

    ``options`` go to :func:`~sim.toolchain.cache.cached_build` (``cc``, ``cache_dir``,
    ``force``, ``compile``, ...); Python's and numpy's headers are on the include path.
    """
    return cached_build(module, sources, kind=Kind.EXTENSION,
                        flags=[*cflags, "-fvisibility=hidden"], include_dirs=include_dirs,
                        system_include_dirs=python_include_dirs(), **options)


def build_module(module: str, sources: Sequence[Path | SourceText], **options: Any
                 ) -> types.ModuleType:
    """:func:`ensure_module`, then import it; ``__kanegen_build__`` is its :class:`Artefact`."""
    artefact = ensure_module(module, sources, **options)
    mod = load_extension(artefact.path, module)
    mod.__kanegen_build__ = artefact
    return mod


def _sources(source_dir: Path, sources: Sequence[Path | str | SourceText]
             ) -> list[Path | SourceText]:
    return [s if isinstance(s, SourceText) else source_dir / s for s in sources]


def ensure_built(source_dir: Path | str, module: str,
                 sources: Sequence[Path | str | SourceText], **options: Any) -> Artefact:
    """The cached, verified extension ``module`` of a generated package's files.

    Parameters
    ----------
    source_dir : path
        The package folder: the include path, its headers in the key.
    module : str
        Extension module name (one source defines its ``PyInit_<module>``).
    sources : sequence of path or SourceText
        C files to compile and link, relative to ``source_dir`` or absolute.
    **options
        ``cflags`` and :func:`~sim.toolchain.cache.cached_build`'s ``cc``, ``cache_dir``,
        ``force``, ``compile``, ``unit_flags``.
    """
    source_dir = Path(source_dir).resolve()
    return ensure_module(module, _sources(source_dir, sources), include_dirs=[source_dir],
                         **options)


def build_extension(source_dir: Path | str, module: str,
                    sources: Sequence[Path | str | SourceText], **options: Any
                    ) -> types.ModuleType:
    """:func:`ensure_built`, then import it; ``__kanegen_build__`` is its :class:`Artefact`.

    Raises
    ------
    CompilerUnavailable
        Without a compiler (the one case a caller may fall back to numpy).
    CompilationFailed, ConfigurationError, UnsafeCache
        Errors to report.
    """
    artefact = ensure_built(source_dir, module, sources, **options)
    mod = load_extension(artefact.path, artefact.name)
    mod.__kanegen_build__ = artefact
    return mod
