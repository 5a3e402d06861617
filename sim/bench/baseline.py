"""The call-overhead baseline: a trivial FASTCALL function per benchmarked function.

``trivial-ext`` takes the same arrays as the generated function (checked: aligned,
C-contiguous float64 of the right size) and returns a new array of the same output
shape holding the first input (``sim/bench/templates/trivial_extension.c.j2``): the least a C
function taking and filling numpy arrays costs from Python. The generated functions'
call overhead, their ``python-call`` time minus their ``c-loop`` time, is reported
against it.
"""

from __future__ import annotations

import dataclasses
import functools
from types import ModuleType

from codegen.emit.context import Context
from codegen.templating import render
from sim import toolchain
from sim.bench import native
from sim.bench.cases import Case


def source(case: Case, module: str) -> str:
    """The rendered extension of ``case``'s function signatures."""
    manifest = case.package.manifest
    functions = tuple(manifest.function(name) for name in case.functions)
    return render("trivial_extension.c.j2", Context(
        dataclasses.replace(manifest, functions=functions), module=module), native.TEMPLATES)


@functools.cache
def _module(module: str, text: str) -> ModuleType:
    return toolchain.build_module(module, [toolchain.SourceText(f"{module}.c", text)])


def trivial_module(case: Case) -> ModuleType:
    """The compiled baseline of ``case`` (cached); raises toolchain.CompilerUnavailable."""
    module = f"_kanegen_trivial_{case.name}"
    return _module(module, source(case, module))
