"""The one Jinja environment of every template in ``templates/``, and the fixed C files.

Strict (undefined names are errors), no HTML escaping, whitespace-controlled so the
rendered sources are tidy and byte-deterministic. Every template gets the escaping
filters of :mod:`codegen.escape` (``pydoc``, ``pystr``, ``ccomment``, ``cstr``,
``json``, ``md``) and ``pyfloat``, ``pytuple`` and ``csignature``.

Templates are rendered at generation time only (and by the bench harnesses): a
generated package carries its rendered sources and copies of :data:`FIXED_C`, so
importing it needs neither Jinja nor this folder.
"""

from __future__ import annotations

import functools
from pathlib import Path

import jinja2

from codegen.escape import FILTERS
from codegen.manifest import Function
from codegen.paths import TEMPLATES

#: Plain C files of ``templates/c/`` copied unchanged into every generated package.
FIXED_C = ("kg_common.h", "kg_sincos.h", "kg_tanh.h", "kg_extension.h", "kg_simd.h",
           "kg_simulate_batch.h")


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


def fixed_c(name: str) -> str:
    """The text of the plain C file ``templates/c/<name>`` (one of :data:`FIXED_C`)."""
    if name not in FIXED_C:
        raise KeyError(f"{name!r} is not a fixed C file; known: {', '.join(FIXED_C)}")
    return (TEMPLATES / "c" / name).read_text(encoding="utf-8")
