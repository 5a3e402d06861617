"""The specification of a generated-code extension and its rendered C source.

An :class:`ExtensionSpec` lists the generated functions to wrap (flat-array C
signature ``void f(const double *in..., double *out)``), their inputs and output
shapes, and the runtime parameters' names and defaults. :func:`render_extension`
renders ``templates/extension.c.j2`` for it: METH_FASTCALL entry points with
shape checks, batching over leading axes and keyword parameters. Compilation and
caching live in :mod:`sim.build`.
"""

from __future__ import annotations

import keyword
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from codegen.templating import TEMPLATES, render

#: Folder holding ``extension.c.j2``.
TEMPLATES_DIR = TEMPLATES
#: Name of the extension template inside the templates folder.
TEMPLATE_NAME = "extension.c.j2"


# ---------------------------------------------------------------------------
# Specification
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class InputSpec:
    """One input of a generated function.

    Parameters
    ----------
    name : str
        Argument name (a C identifier, not ``out``).
    size : int
        Length of the flat row-major input array.
    """

    name: str
    size: int


@dataclass(frozen=True)
class FunctionSpec:
    """One generated function ``void c_name(const double *in0, ..., double *out)``.

    Parameters
    ----------
    name : str
        Python-level name, e.g. ``"mass_matrix"``.
    c_name : str
        C symbol, e.g. ``"planar2_mass_matrix"``.
    doc : str
        One-line docstring.
    inputs : tuple of InputSpec
        Inputs in C argument order.
    output_shape : tuple of int
        Core shape of the output, e.g. ``(2, 2)``; ``()`` for a scalar.
    """

    name: str
    c_name: str
    doc: str
    inputs: tuple[InputSpec, ...]
    output_shape: tuple[int, ...]

    @property
    def output_size(self) -> int:
        """Number of doubles in one output."""
        return math.prod(self.output_shape)


@dataclass(frozen=True)
class ExtensionSpec:
    """Everything the extension template needs.

    Parameters
    ----------
    module : str
        Extension module name, e.g. ``"_planar2_c"``.
    header : str
        Generated header to include, e.g. ``"planar2.h"``.
    functions : tuple of FunctionSpec
        Functions to wrap.
    param_defaults : tuple of float
        Default of the input named ``p``, the runtime-parameter vector.
        When given, every function with an input ``p`` (which must be its
        last) is called as ``f(q[, qd, ...], *, <name>=<default>, ...,
        p=None, out=None)``: the other inputs positionally or by keyword,
        the parameters keyword-only, each by its name or all at once as
        ``p``.  Empty: an input named ``p`` is an ordinary required input.
    param_names : tuple of str
        Names of the entries of ``p`` (same length and order as
        ``param_defaults``), accepted as keyword arguments.
    """

    module: str
    header: str
    functions: tuple[FunctionSpec, ...]
    param_defaults: tuple[float, ...] = field(default=())
    param_names: tuple[str, ...] = field(default=())

    @property
    def robot(self) -> str:
        """Robot name, the stem of :attr:`header`."""
        return Path(self.header).stem

    @classmethod
    def coerce(cls, spec: Any) -> ExtensionSpec:
        """Normalise and validate any object with the spec attributes.

        Parameters
        ----------
        spec : object
            Object with ``module``, ``header``, ``functions`` (each with
            ``name``, ``c_name``, ``doc``, ``inputs`` and ``output_shape``;
            inputs with ``name`` and ``size``) and optionally
            ``param_defaults`` and ``param_names``.

        Returns
        -------
        ExtensionSpec
            A validated copy made of plain Python values.

        Raises
        ------
        ValueError
            If a name is not a valid identifier, names clash, sizes are not
            positive, a default is not finite, ``param_names`` and
            ``param_defaults`` differ in length, or ``param_defaults`` does
            not match the size of ``p`` or ``p`` is not the last input.
        """
        functions = tuple(
            FunctionSpec(
                name=str(f.name),
                c_name=str(f.c_name),
                doc=str(getattr(f, "doc", "") or ""),
                inputs=tuple(InputSpec(str(i.name), int(i.size)) for i in f.inputs),
                output_shape=tuple(int(d) for d in f.output_shape),
            )
            for f in spec.functions
        )
        out = cls(
            module=str(spec.module),
            header=str(spec.header),
            functions=functions,
            param_defaults=tuple(float(v) for v in getattr(spec, "param_defaults", ()) or ()),
            param_names=tuple(str(n) for n in getattr(spec, "param_names", ()) or ()),
        )
        out.validate()
        return out

    def validate(self) -> None:
        """Raise ``ValueError`` if the specification is inconsistent."""
        _check_identifier(self.module, "module name")
        if not self.header.endswith(".h") or Path(self.header).name != self.header:
            raise ValueError(f"header must be a bare '*.h' file name, got {self.header!r}")
        if not self.functions:
            raise ValueError("spec.functions is empty")
        if not all(math.isfinite(v) for v in self.param_defaults):
            raise ValueError("param_defaults must be finite")
        if len(self.param_names) != len(self.param_defaults):
            raise ValueError(
                f"{len(self.param_names)} param_names for "
                f"{len(self.param_defaults)} param_defaults (one name per default)"
            )
        if len(set(self.param_names)) != len(self.param_names):
            raise ValueError(f"duplicate param_names {list(self.param_names)}")
        input_names = {i.name for f in self.functions for i in f.inputs}
        for name in self.param_names:
            _check_identifier(name, "parameter name")
            if keyword.iskeyword(name):
                raise ValueError(f"parameter name {name!r} is a Python keyword")
            if name in ("p", "out") or name in input_names:
                raise ValueError(f"parameter name {name!r} clashes with an argument name")
        seen: set[str] = set()
        for f in self.functions:
            _check_identifier(f.name, "function name")
            _check_identifier(f.c_name, f"C name of {f.name}")
            if f.name in seen:
                raise ValueError(f"duplicate function name {f.name!r}")
            seen.add(f.name)
            names = [i.name for i in f.inputs]
            if len(set(names)) != len(names):
                raise ValueError(f"{f.name}: duplicate input names {names}")
            for i in f.inputs:
                _check_identifier(i.name, f"{f.name}: input name")
                if i.name == "out":
                    raise ValueError(f"{f.name}: an input may not be called 'out'")
                if i.size < 1:
                    raise ValueError(f"{f.name}: input {i.name} has size {i.size}")
            if any(d < 1 for d in f.output_shape):
                raise ValueError(f"{f.name}: bad output_shape {f.output_shape}")
            if self.param_defaults and "p" in names:
                p = f.inputs[names.index("p")]
                if names[-1] != "p":
                    raise ValueError(f"{f.name}: the optional input p must be last")
                if p.size != len(self.param_defaults):
                    raise ValueError(
                        f"{f.name}: p has size {p.size} but "
                        f"{len(self.param_defaults)} param_defaults were given"
                    )


def _check_identifier(name: str, what: str) -> None:
    if not (name.isidentifier() and name.isascii()):
        raise ValueError(f"{what} {name!r} is not a valid C identifier")


# ---------------------------------------------------------------------------
# Rendering
# ---------------------------------------------------------------------------


def render_extension(spec: Any, templates_dir: Path | None = None) -> str:
    """Render the C source of the extension module.

    Parameters
    ----------
    spec : ExtensionSpec or compatible object
        The specification; validated with :meth:`ExtensionSpec.coerce`.
    templates_dir : Path, optional
        Folder holding ``extension.c.j2``; defaults to :data:`TEMPLATES_DIR`.

    Returns
    -------
    str
        The C source text.
    """
    return render(TEMPLATE_NAME, ExtensionSpec.coerce(spec), Path(templates_dir or TEMPLATES_DIR))
