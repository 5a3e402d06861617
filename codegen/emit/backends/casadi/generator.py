"""The CasADi backend's files of one package (:func:`write`).

- ``<robot>_<name>.casadi``: the serialized ``casadi.Function`` (``Function.load``);
- ``<robot>_casadi.c`` / ``.h``: C from ``casadi.CodeGenerator``, all functions in
  one file, named ``<robot>_casadi_<name>_impl`` with CasADi's calling convention;
- ``<robot>_casadi_adapter.c`` / ``.h``: ``void <robot>_casadi_<name>(const double *q,
  ..., double *out)``, the flat row-major signature of the C backend, calling the
  CasADi code with work arrays on the stack (no heap, no static state);
- ``<robot>_casadi_python.c``: the extension wrapping the adapter (``c/extension.c.j2``);
- its runtime files (:data:`codegen.templating.RUNTIME`).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import casadi

from codegen.emit.backends.casadi import BACKEND
from codegen.emit.backends.casadi.sx import (
    casadi_operations,
    matrix_outputs,
    program_sx,
    sx_function,
)
from codegen.emit.context import Context, Printed
from codegen.emit.emission import Emission, write_files
from codegen.emit.program import Program
from codegen.manifest import Function, Manifest
from codegen.templating import render, runtime_files

#: Options of ``casadi.CodeGenerator``: plain C99, double precision, with a header.
CODEGEN_OPTIONS = {
    "casadi_real": "double",
    "casadi_int": "long long int",
    "with_header": True,
}

ADAPTER_TEMPLATE = "c/casadi_adapter.c.j2"
ADAPTER_HEADER_TEMPLATE = "c/casadi_adapter.h.j2"
#: The templates it renders, in ``templates/``.
TEMPLATES = (ADAPTER_TEMPLATE, ADAPTER_HEADER_TEMPLATE, "c/extension.c.j2")


def write(emission: Emission, folder: Path) -> None:
    """Write the CasADi backend's files of ``emission``'s package into ``folder``."""
    write_casadi(emission.programs, emission.manifest, folder)
    write_files(folder, dict([extension_source(emission.manifest)]))


def extension_source(man: Manifest) -> tuple[str, str]:
    """File name and C source of the extension wrapping CasADi's C (adapter names)."""
    extension = BACKEND.views(man)["casadi_c"]
    return extension.sources[0], render("c/extension.c.j2", Context(
        man.with_c_prefix("casadi_"), module=extension.module,
        header=f"{man.robot}_casadi_adapter.h"))


def adapter_function(signature: Function, impl: casadi.Function) -> Printed:
    """Adapter description of one function (``signature`` with the adapter's C name),
    with CasADi's work-array sizes taken from ``impl``."""
    return Printed(signature, extra={
        "impl": impl.name(),
        "operations": casadi_operations(impl),
        "instructions": impl.n_instructions(),
        "sz_arg": impl.sz_arg(),
        "sz_res": impl.sz_res(),
        "sz_iw": impl.sz_iw(),
        "sz_w": impl.sz_w(),
    })


def render_adapter(spec: Context, template: str = ADAPTER_TEMPLATE) -> str:
    """The C source of ``<robot>_casadi_adapter.c`` (or, with the header template, .h)."""
    return render(template, spec)


def write_casadi(programs: Iterable[Program], manifest: Manifest, folder: Path) -> list[Path]:
    """Write the CasADi files of one robot into ``folder``.

    Parameters
    ----------
    programs
        The functions to write, in the order of ``manifest.functions``.
    manifest
        The package's manifest (names, shapes, docs of the functions).
    folder
        Destination; created if missing.

    Returns
    -------
    list of Path
        ``<robot>_<name>.casadi`` per program, then ``<robot>_casadi.c``,
        ``<robot>_casadi.h``, ``<robot>_casadi_adapter.c`` and ``.h``, and its runtime
        files (``kg_common.h``, which the adapter header includes).
    """
    programs = list(programs)
    robot_name = manifest.robot
    signatures = manifest.with_c_prefix("casadi_")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    unit = f"{robot_name}_casadi"
    generator = casadi.CodeGenerator(unit, CODEGEN_OPTIONS)
    written: list[Path] = []
    functions = []
    for program, signature in zip(programs, signatures.functions, strict=True):
        inputs, output = program_sx(program)
        path = folder / f"{robot_name}_{program.name}.casadi"
        sx_function(program.name, program, inputs, matrix_outputs(program, output)).save(
            str(path))
        written.append(path)
        impl = sx_function(f"{unit}_{program.name}_impl", program, inputs, output)
        generator.add(impl)
        functions.append(adapter_function(signature, impl))
    generator.generate(str(folder) + "/")
    written += [folder / f"{unit}.c", folder / f"{unit}.h"]
    spec = Context(signatures, tuple(functions), module=f"{unit}.c", header=f"{unit}.h")
    adapter = folder / f"{unit}_adapter.c"
    adapter.write_text(render_adapter(spec), encoding="utf-8")
    header = folder / f"{unit}_adapter.h"
    header.write_text(render_adapter(spec, ADAPTER_HEADER_TEMPLATE), encoding="utf-8")
    fixed = runtime_files(BACKEND.name, manifest, programs)
    write_files(folder, fixed)
    written += [adapter, header, *(folder / name for name in fixed)]
    return written
