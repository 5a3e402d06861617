"""The one Jinja environment of every template in ``templates/``, and the runtime files.

Strict (undefined names are errors), no HTML escaping, whitespace-controlled so the
rendered sources are tidy and byte-deterministic. Every template gets the escaping
filters of :mod:`codegen.escape` (``pydoc``, ``pystr``, ``ccomment``, ``cstr``,
``json``, ``md``) and ``pyfloat``, ``pytuple`` and ``csignature``.

Templates are rendered at generation time only: a generated package carries its
rendered sources and copies of the plain runtime files of ``templates/runtime/``
(:data:`RUNTIME`), so importing it needs neither Jinja nor this folder.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2

from codegen.escape import FILTERS
from codegen.gains import ADAPTIVE_FUNCTIONS
from codegen.manifest import Function, Manifest
from codegen.paths import TEMPLATES


def adaptive_kernel(man: Manifest) -> bool:
    """Whether the package's simulation kernel has adaptive FNTSM (it has
    :data:`codegen.gains.ADAPTIVE_FUNCTIONS` and ``forward_dynamics``)."""
    return {"forward_dynamics", *ADAPTIVE_FUNCTIONS} <= set(man.function_names)


#: The folder of the plain runtime files (C headers, Python) that packages carry.
RUNTIME_FOLDER = TEMPLATES / "runtime"


@dataclass(frozen=True)
class RuntimeFile:
    """A plain file of ``templates/runtime/`` copied unchanged into a package.

    Attributes
    ----------
    name
        Its name, in ``templates/runtime/`` and in the package.
    backends
        The backends that write it (the first one written wins; the bytes are the same).
    when
        ``when(manifest, programs)`` (the package's :class:`~codegen.emit.program.Program`
        objects): whether the package needs it (None: always).
    why
        What it holds, or why the condition.
    """

    name: str
    backends: tuple[str, ...]
    why: str
    when: Callable[[Manifest, Sequence[Any]], bool] | None = None


#: Which runtime file goes into which backend's files, and when: the one table.
RUNTIME: tuple[RuntimeFile, ...] = (
    RuntimeFile("kg_common.h", ("c", "casadi"), "portability macros (KG_RESTRICT, extern C)"),
    RuntimeFile("kg_sincos.h", ("c",), "the branch-free sine and cosine"),
    RuntimeFile("kg_tanh.h", ("c",), "the branch-free tanh (smooth friction)"),
    RuntimeFile("kg_extension.h", ("c",), "the CPython extensions' argument checks, dispatch"),
    RuntimeFile("kg_simd.h", ("c",), "the W-lane vector type of the SIMD variants"),
    RuntimeFile("kg_simulate_batch.h", ("c",), "the batched simulation loops"),
    RuntimeFile("kg_outputs.h", ("c",), "a function with several outputs (derivatives)",
                lambda man, programs: any(p.more_outputs for p in programs)),
    RuntimeFile("kg_solve.h", ("c",), "an LDLᵀ solve epilogue (Solve)",
                lambda man, programs: any(p.solves for p in programs)),
    RuntimeFile("kg_rk4.h", ("c",), "the RK4 composition of forward_dynamics_derivatives",
                lambda man, programs: "forward_dynamics_derivatives" in man.function_names),
    RuntimeFile("kg_rls.h", ("c",), "the recursive least squares of adaptive FNTSM's kernel",
                lambda man, programs: adaptive_kernel(man)),
    RuntimeFile("kg_numpy.py", ("numpy",), "the numpy module's argument checks"),
)


def c_signature(f: Function) -> str:
    """``void <c_name>(const double *KG_RESTRICT <in>, ..., double *KG_RESTRICT out)``
    (one pointer per output, named as the outputs, when there are several).

    ``KG_RESTRICT`` (``kg_common.h``) is ``restrict`` in C99 and the compiler's
    extension in C++.
    """
    args = [f"const double *KG_RESTRICT {a.name}" for a in f.inputs]
    outs = [f"double *KG_RESTRICT {name}" for name in f.output_names]
    return f"void {f.c_name}({', '.join([*args, *outs])})"


def py_tuple(shape: tuple[int, ...]) -> str:
    """A shape as Python writes a tuple: ``()``, ``(2,)``, ``(2, 2)``."""
    return repr(tuple(shape))


@functools.cache
def environment(folder: Path = TEMPLATES) -> jinja2.Environment:
    """The Jinja environment loading templates from ``folder``."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(folder)),
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,
    )
    env.filters.update(FILTERS)
    env.filters["pyfloat"] = lambda v: repr(float(v))  # a Python float literal
    env.filters["pytuple"] = py_tuple
    env.filters["csignature"] = c_signature
    return env


def render(template: str, spec: object, folder: Path = TEMPLATES) -> str:
    """Render ``template`` (a path inside ``folder``) with its one ``spec`` object."""
    return environment(folder).get_template(template).render(spec=spec)


def runtime_text(name: str) -> str:
    """The text of the runtime file ``templates/runtime/<name>`` (one of :data:`RUNTIME`)."""
    known = [f.name for f in RUNTIME]
    if name not in known:
        raise KeyError(f"{name!r} is not a runtime file; known: {', '.join(known)}")
    return (RUNTIME_FOLDER / name).read_text(encoding="utf-8")


def runtime_files(backend: str, manifest: Manifest, programs: Sequence[Any]
                  ) -> dict[str, str]:
    """The runtime files ``backend`` writes into a package (:data:`RUNTIME`), by name."""
    return {f.name: runtime_text(f.name) for f in RUNTIME if backend in f.backends
            and (f.when is None or f.when(manifest, programs))}
