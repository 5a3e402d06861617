"""The backend registry: the one list of backends the pipeline, the command line and the
runtime read.

Each backend is a folder of this package (:mod:`.protocol` says what it provides); its
``__init__`` is a stdlib-only :class:`~codegen.emit.backends.protocol.Backend`
descriptor, so that ``sim.loader`` reads this registry without SymPy or the generator.
Order matters: backends are written in it (the C first, so that a caller's build starts
while the others print). docs/recipes/add-a-backend.md adds one.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable, Mapping
from types import ModuleType

from codegen.emit.backends import c, casadi, jax, numpy, torch
from codegen.emit.backends.protocol import Backend, View
from codegen.manifest import Manifest

#: Every backend, in writing order.
BACKENDS: tuple[Backend, ...] = (c.BACKEND, numpy.BACKEND, casadi.BACKEND, jax.BACKEND,
                                 torch.BACKEND)


def names() -> tuple[str, ...]:
    """The registered backends' names, in order."""
    return tuple(b.name for b in BACKENDS)


def backend(name: str) -> Backend:
    """The backend ``name``; ``KeyError`` listing the known ones."""
    for b in BACKENDS:
        if b.name == name:
            return b
    raise KeyError(f"no backend {name!r}; known: {', '.join(names())}")


def selection(chosen: Iterable[str] | None = None,
              toggles: Mapping[str, bool | None] | None = None) -> tuple[Backend, ...]:
    """The backends to write, in registry order: the required ones, then ``chosen`` (by
    name; ``None``: the default ones), with each ``toggles[name]`` of True added and of
    False removed (a flag such as ``--no-casadi``; ``None``: unchanged).

    Raises ``KeyError`` for an unknown name, ``ValueError`` for a required one toggled off.
    """
    wanted = {b.name for b in BACKENDS if b.default} if chosen is None else set(chosen)
    for name, on in (toggles or {}).items():
        if on is not None:
            (wanted.add if on else wanted.discard)(name)
            if not on and backend(name).required:
                raise ValueError(f"backend {name!r} is written for every package")
    for name in sorted(wanted):
        backend(name)   # the KeyError of an unknown name
    return tuple(b for b in BACKENDS if b.required or b.name in wanted)


def imported() -> Backend:
    """The backend whose compiled extension a package's functions come from."""
    (found,) = (b for b in BACKENDS if b.at_import)
    return found


def fallback() -> Backend:
    """The backend whose module gives the functions when no C compiler works."""
    (found,) = (b for b in BACKENDS if b.fallback)
    return found


def views(manifest: Manifest) -> dict[str, tuple[Backend, View]]:
    """Every backend's views of a package, by view name (names are unique)."""
    found: dict[str, tuple[Backend, View]] = {}
    for b in BACKENDS:
        for name, view in b.views(manifest).items():
            if name in found:
                raise KeyError(f"view {name!r} of {b.name!r} is also {found[name][0].name!r}'s")
            found[name] = (b, view)
    return found


def generator(b: Backend) -> ModuleType:
    """The generator part of ``b`` (imports SymPy and the templates: the generator only)."""
    return importlib.import_module(b.generator)


__all__ = ["BACKENDS", "Backend", "backend", "fallback", "generator", "imported", "names",
           "selection", "views"]
