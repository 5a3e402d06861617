"""The C backend: C99 functions, their SIMD variants and the CPython extension.

``<robot>.c``/``.h`` (scalar, re-entrant, no heap; a large package's functions are split
over ``<robot>.c`` and ``<robot>_part_<k>.c``: :attr:`~codegen.manifest.Manifest.c_sources`),
``<robot>_simd.h`` with its translation units ``<robot>_simd_<k>.c`` (W states at once),
the extension source ``<robot>_python.c``, the closed-loop simulation kernel ``<robot>_simulate.c``,
``CMakeLists.txt`` and the fixed C of :data:`codegen.templating.RUNTIME`. Printers:
:mod:`.printer` (scalar), :mod:`.simd` (vector lanes); files: :mod:`.generator`.
This module is the runtime's descriptor (stdlib only).
"""

from __future__ import annotations

from codegen.emit.backends.protocol import Backend, CompiledExtension, View
from codegen.manifest import SIMD_PARTS, Manifest


def views(manifest: Manifest) -> dict[str, View]:
    """``c``: the extension ``_<robot>_c`` of ``<robot>_python.c``, the scalar C's parts
    and the SIMD parts."""
    robot = manifest.robot
    return {"c": CompiledExtension(f"_{robot}_c", (
        f"{robot}_python.c", *manifest.c_sources,
        *(f"{robot}_simd_{k}.c" for k in range(SIMD_PARTS))))}


BACKEND = Backend(
    name="c",
    summary="C99 functions, SIMD variants and the CPython extension (imported by default)",
    languages=("c",),
    views=views,
    generator="codegen.emit.backends.c.generator",
    required=True,
    at_import=True,
)
