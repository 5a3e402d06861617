"""The numpy backend: ``<robot>_numpy.py``, the same functions as the compiled C in pure
Python (leading batch axes broadcast), the package's fallback without a C compiler; it
also writes the package's ``__init__.py``. Printer: :mod:`.printer`; files:
:mod:`.generator`. This module is the runtime's descriptor (stdlib only).
"""

from __future__ import annotations

from codegen.emit.backends.protocol import Backend, PythonModule, View
from codegen.manifest import Manifest


def views(manifest: Manifest) -> dict[str, View]:
    """``numpy``: the module ``<robot>_numpy`` of the package."""
    return {"numpy": PythonModule(f"{manifest.robot}_numpy")}


BACKEND = Backend(
    name="numpy",
    summary="pure-Python numpy module, the fallback without a C compiler",
    languages=("python",),
    views=views,
    generator="codegen.emit.backends.numpy.generator",
    required=True,
    fallback=True,
)
