"""The JAX backend: ``<robot>_jax.py``, the package's functions in pure ``jax.numpy``
(jit, vmap and grad through them; leading batch axes broadcast; dtype of the inputs),
loaded as ``PACKAGE.jax``. Written only when named (``--backend jax``), so that a
package and its users without JAX are unaffected. Printer: :mod:`.printer`; files:
:mod:`.generator`. This module is the runtime's descriptor (stdlib only).
"""

from __future__ import annotations

from codegen.emit.backends.protocol import Backend, PythonModule, View
from codegen.manifest import Manifest


def views(manifest: Manifest) -> dict[str, View]:
    """``jax``: the module ``<robot>_jax`` of the package."""
    return {"jax": PythonModule(f"{manifest.robot}_jax")}


BACKEND = Backend(
    name="jax",
    summary="pure jax.numpy functions (jit, vmap, grad)",
    languages=("python",),
    views=views,
    generator="codegen.emit.backends.jax.generator",
    default=False,
)
