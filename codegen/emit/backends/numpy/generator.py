"""The numpy backend's files of one package (:func:`write`): ``<robot>_numpy.py``
(``python/numpy_module.py.j2``), the package's ``__init__.py``
(``python/package.py.j2``) and its runtime files (:data:`codegen.templating.RUNTIME`).
"""

from __future__ import annotations

from pathlib import Path

from codegen.emit.backends.numpy import BACKEND
from codegen.emit.backends.numpy.printer import PRINTER, py_function
from codegen.emit.context import Context
from codegen.emit.emission import Emission, write_files
from codegen.templating import render, runtime_files

__all__ = ["PRINTER", "TEMPLATES", "files", "write"]

#: The templates it renders, in ``templates/``.
TEMPLATES = ("python/numpy_module.py.j2", "python/package.py.j2")


def write(emission: Emission, folder: Path) -> None:
    """Write the numpy backend's files of ``emission``'s package into ``folder``."""
    write_files(folder, files(emission))


def files(emission: Emission) -> dict[str, str]:
    """The numpy backend's files, by name."""
    man, programs = emission.manifest, emission.programs
    py_spec = Context(man, tuple(py_function(sig, prog)
                                 for sig, prog in zip(man.functions, programs, strict=True)))
    return {
        f"{man.robot}_numpy.py": render("python/numpy_module.py.j2", py_spec),
        "__init__.py": render("python/package.py.j2", py_spec),
        **runtime_files(BACKEND.name, man, programs),
    }
