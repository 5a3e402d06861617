"""Import-time loading of a ``generated/<robot>`` package.

``from generated.planar2 import mass_matrix`` runs :func:`load_package`, which
checks the folder is not stale (its recorded spec hash against the description
file it came from), compiles the package's own C files (the functions and the
extension source, both rendered at generation time: no Jinja, no templates) into
an extension cached by source hash (:mod:`sim.build`), and falls back to the
generated numpy module, with one warning, when no C compiler works. Other
backends (CasADi Functions, CasADi's C) load on demand.
"""

from __future__ import annotations

import importlib
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from codegen.manifest import Manifest, files_hash
from codegen.paths import resolve_source
from sim import build


class StaleGenerationError(ImportError):
    """The generated folder does not match the robot description it came from."""


class NumpyFallbackWarning(RuntimeWarning):
    """No working C compiler: the generated numpy module is used instead."""


def read_manifest(folder: Path) -> Manifest:
    """The typed manifest of a generated folder (:meth:`codegen.manifest.Manifest.read`)."""
    return Manifest.read(folder)


def check_fresh(folder: Path, manifest: Manifest) -> None:
    """Raise :class:`StaleGenerationError` if the description file, or a file it reads
    (``manifest.depends``), changed since generation; no check when one is absent (an
    installed package without its descriptions)."""
    if not manifest.source:
        return
    files = [resolve_source(s) for s in (manifest.source, *manifest.depends)]
    if not all(f.is_file() for f in files):  # relative to the project root, or absolute
        return
    digest = files_hash(files)
    if digest != manifest.spec_hash:
        what = " or ".join(str(f.resolve()) for f in files)
        raise StaleGenerationError(
            f"{folder} is stale: {what} changed since it was generated "
            f"(spec hash {digest[:12]} != {manifest.spec_hash[:12]}); run `make generate` "
            f"or `kanegen generate {manifest.robot}`"
        )


def build_backend(folder: Path, manifest: Manifest, backend: str = "c", **options: Any):
    """Compile (or fetch from the cache) and import the package's extension of ``backend``.

    Only the package's own files are compiled (their C was rendered at generation
    time); ``options`` go to :func:`sim.build.build_extension`.
    """
    extension = manifest.extension(backend)
    return build.build_extension(folder, extension.module, extension.sources, **options)


@dataclass
class GeneratedPackage:
    """The backends of one generated robot folder."""

    module_name: str
    folder: Path
    manifest: Manifest
    c: ModuleType | None = None
    _cache: dict = field(default_factory=dict)

    @property
    def backend(self) -> str:
        """``"c"`` when the compiled extension is in use, else ``"numpy"``."""
        return "c" if self.c is not None else "numpy"

    @property
    def function_names(self) -> list[str]:
        return list(self.manifest.function_names)

    @property
    def numpy(self) -> ModuleType:
        """The generated numpy module."""
        if "numpy" not in self._cache:
            self._cache["numpy"] = importlib.import_module(
                f"{self.module_name}.{self.manifest.robot}_numpy")
        return self._cache["numpy"]

    def function(self, name: str):
        """The public function ``name``: compiled C if available, numpy otherwise."""
        return getattr(self.c if self.c is not None else self.numpy, name)

    def casadi_functions(self) -> dict:
        """The serialized ``casadi.Function`` objects, by function name."""
        if "casadi" not in self._cache:
            import casadi

            robot = self.manifest.robot
            self._cache["casadi"] = {
                name: casadi.Function.load(str(self.folder / f"{robot}_{name}.casadi"))
                for name in self.function_names
            }
        return self._cache["casadi"]

    def casadi_c(self) -> ModuleType:
        """CasADi's generated C, compiled behind the same extension wrapper as the Jinja C."""
        if "casadi_c" not in self._cache:
            self._cache["casadi_c"] = build_backend(self.folder, self.manifest, "casadi")
        return self._cache["casadi_c"]


def load_package(module_name: str, init_file: str) -> GeneratedPackage:
    """Load the generated package whose ``__init__.py`` is ``init_file``."""
    folder = Path(init_file).resolve().parent
    manifest = read_manifest(folder)
    check_fresh(folder, manifest)
    package = GeneratedPackage(module_name, folder, manifest)
    try:
        package.c = build_backend(folder, manifest)
    except build.CompilerUnavailable as exc:
        warnings.warn(
            f"{manifest.robot}: no working C compiler ({exc}); using the generated numpy "
            f"module instead",
            NumpyFallbackWarning,
            stacklevel=3,
        )
    return package


def compile_folder(folder: Path) -> bool:
    """Compile a generated folder's C into the extension cache; False without a compiler."""
    manifest = read_manifest(Path(folder))
    extension = manifest.extension("c")
    try:
        build.ensure_built(folder, extension.module, extension.sources)
    except build.CompilerUnavailable:
        return False
    return True
