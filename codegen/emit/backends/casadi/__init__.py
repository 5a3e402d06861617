"""The CasADi backend: each function as a serialized ``casadi.Function``
(``<robot>_<name>.casadi``), as CasADi's C (``<robot>_casadi.c``/``.h``) with an adapter
to the flat signature of the C backend (``<robot>_casadi_adapter.c``/``.h``) and the
extension wrapping it (``<robot>_casadi_python.c``). Printer (SymPy → SX): :mod:`.sx`;
files: :mod:`.generator`. This module is the runtime's descriptor (stdlib only).
"""

from __future__ import annotations

from codegen.emit.backends.protocol import Backend, CompiledExtension, FunctionFiles, View
from codegen.manifest import Manifest


def views(manifest: Manifest) -> dict[str, View]:
    """``casadi_functions``: the ``casadi.Function`` of each function, by name;
    ``casadi_c``: the extension ``_<robot>_casadi`` of CasADi's C."""
    robot = manifest.robot
    return {
        "casadi_functions": FunctionFiles("{robot}_{name}.casadi", "casadi.Function.load"),
        "casadi_c": CompiledExtension(f"_{robot}_casadi", (
            f"{robot}_casadi_python.c", f"{robot}_casadi.c", f"{robot}_casadi_adapter.c")),
    }


BACKEND = Backend(
    name="casadi",
    summary="casadi.Function files and CasADi's C behind the same extension wrapper",
    languages=("c",),
    views=views,
    generator="codegen.emit.backends.casadi.generator",
    switch=True,
    stage="casadi",
)
