"""The PyTorch backend: ``<robot>_torch.py``, the package's functions in pure ``torch``
operations (autograd through every one of them; leading batch axes broadcast; the
inputs' dtype and device), loaded as ``PACKAGE.torch``. Written only when named
(``--backend torch``), so that a package and its users without PyTorch are unaffected.
Printer: :mod:`.printer`; files: :mod:`.generator`. This module is the runtime's
descriptor (stdlib only).
"""

from __future__ import annotations

from codegen.emit.backends.protocol import Backend, PythonModule, View
from codegen.manifest import Manifest


def views(manifest: Manifest) -> dict[str, View]:
    """``torch``: the module ``<robot>_torch`` of the package."""
    return {"torch": PythonModule(f"{manifest.robot}_torch")}


BACKEND = Backend(
    name="torch",
    summary="pure torch functions (autograd, batches, float32/float64, any device)",
    languages=("python",),
    views=views,
    generator="codegen.emit.backends.torch.generator",
    default=False,
)
