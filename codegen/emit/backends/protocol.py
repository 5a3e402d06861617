"""What a backend is: a runtime descriptor (this module, stdlib only) and a generator part.

A backend is one folder ``codegen/emit/backends/<name>/``. Its ``__init__.py`` holds its
:class:`Backend` descriptor, which the generator, the command line and the runtime read
(``sim.loader`` imports it, so it and this module import neither SymPy nor the
generator); its ``generator.py`` (named by :attr:`Backend.generator`) holds the printer,
the templates it renders and the one function the pipeline calls::

    def write(emission: Emission, folder: Path) -> None

which writes the backend's files of one package into ``folder`` from the package's
programs and manifest (:class:`codegen.emit.pipeline.Emission`), and nothing else.

How the runtime loads a backend is a mapping of *views* (:meth:`Backend.views`), each an
attribute of :class:`sim.loader.GeneratedPackage` (``PACKAGE.numpy``,
``PACKAGE.casadi_c``): a compiled extension (:class:`CompiledExtension`), a module of the
package (:class:`PythonModule`) or one file per function opened by a callable
(:class:`FunctionFiles`). The escaping and reserved names of the languages it writes
(:attr:`Backend.languages`) are those of :mod:`codegen.escape` and :mod:`codegen.names`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from codegen.manifest import Manifest


@dataclass(frozen=True)
class CompiledExtension:
    """A CPython extension compiled from the package's own C files (the folder is the
    include path), imported as ``module``; ``sources[0]`` defines its ``PyInit``."""

    module: str
    sources: tuple[str, ...]


@dataclass(frozen=True)
class PythonModule:
    """A Python module of the generated package, ``<package>.<module>``."""

    module: str


@dataclass(frozen=True)
class FunctionFiles:
    """One file per generated function, ``pattern.format(robot=..., name=...)``, each
    opened by the callable ``opener`` (dotted: module, then attributes); the view is a
    dict by function name."""

    pattern: str
    opener: str


View = CompiledExtension | PythonModule | FunctionFiles


@dataclass(frozen=True)
class Backend:
    """One backend, as the registry (:mod:`codegen.emit.backends`) lists it.

    Attributes
    ----------
    name
        Its name on the command line (``kanegen generate --backend NAME``).
    summary
        One line for ``--help``.
    languages
        The languages its files are written in (keys of :data:`codegen.names.RESERVED`
        and :data:`codegen.escape.LANGUAGES`).
    views
        ``views(manifest)``: how the runtime loads it, by view name.
    required
        Written for every package (what importing a package uses, and its fallback).
    default
        Written when no ``--backend`` is named (required ones always are).
    at_import
        Compiled when the package is imported: its compiled extension gives the
        package's functions (a caller's early build starts once it is written).
    fallback
        Its module gives the package's functions when no C compiler works.
    switch
        Has a ``--NAME/--no-NAME`` switch of its own on ``kanegen generate`` (besides
        ``--backend NAME``).
    stage
        The timed stage of the generation report it belongs to.
    generator
        Dotted name of its generator module (imported only by the generator).
    """

    name: str
    summary: str
    languages: tuple[str, ...]
    views: Callable[[Manifest], Mapping[str, View]]
    generator: str
    required: bool = False
    default: bool = True
    at_import: bool = False
    fallback: bool = False
    switch: bool = False
    stage: str = "emit"

    def view(self, manifest: Manifest, kind: type[View]) -> tuple[str, View]:
        """Its one view of type ``kind`` (e.g. its compiled extension), with its name;
        ``KeyError`` when it has none or several."""
        found = [(name, v) for name, v in self.views(manifest).items() if isinstance(v, kind)]
        if len(found) != 1:
            raise KeyError(f"backend {self.name!r} has {len(found)} {kind.__name__} views")
        return found[0]
