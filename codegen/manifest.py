"""The typed manifest of a generated package: what each generated function takes and returns.

One :class:`Manifest` describes a ``generated/<robot>/`` folder: the robot, its runtime
parameters and every generated function with its input and output arrays. The
generator builds it and renders every template from it; it is written to the package
as ``manifest.json``, and every runtime reader (the loader, the simulation, the bench)
reads it back with :meth:`Manifest.read` instead of parsing the JSON itself.

Conventions: arrays are flat, row-major ``double`` arrays; an :class:`Argument`'s
``size`` is the product of its ``shape`` (1 for a scalar, shape ``()``), computed here
and nowhere else. A function of the runtime parameters takes them as its last input,
named ``p``, of size ``len(manifest.parameters)`` (without runtime parameters, an input
named ``p`` is an ordinary one).

Stdlib only: generated packages import this module at run time.
"""

from __future__ import annotations

import hashlib
import json
import keyword
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

#: File name of the manifest inside a generated folder.
FILE_NAME = "manifest.json"
#: Name of the runtime-parameter input.
PARAMS = "p"
#: Name of the output argument of every generated Python function.
OUT = "out"


class ManifestError(ValueError):
    """A manifest that is inconsistent or cannot be read."""


#: Translation units the C extension's SIMD variants are split into (``<robot>_simd_<k>.c``,
#: balanced by operations): compiled in parallel with ``<robot>.c`` and the wrappers. The
#: files and extensions of each backend: :mod:`codegen.emit.backends`.
SIMD_PARTS = 3
#: The scalar C is split into translation units of about this many arithmetic operations
#: (``<robot>.c`` and ``<robot>_part_<k>.c``, k ≥ 1, balanced by operations; at most
#: :data:`MAX_C_PARTS`), so that a large package's C compiles on several cores at once:
#: gcc's time grows faster than the size of a unit.
C_PART_OPERATIONS = 50_000
MAX_C_PARTS = 4


def balanced_parts(functions: Sequence[tuple[str, int]], count: int) -> dict[str, int]:
    """The part (0 ≤ k < ``count``) of each of ``functions`` (C name, operations): longest
    first, each to the part with the fewest operations so far (ties: the lowest k), so that
    the parts compile in about equal times. Deterministic (operations, then order)."""
    load = [0] * count
    parts: dict[str, int] = {}
    for name, operations in sorted(functions, key=lambda f: -f[1]):
        k = load.index(min(load))
        parts[name] = k
        load[k] += operations
    return parts


@dataclass(frozen=True)
class Argument:
    """An input or output array of a generated function.

    Attributes
    ----------
    name
        Argument name (a C and Python identifier).
    shape
        Core shape, row-major; ``()`` for a scalar.
    doc
        One line saying what it holds (units, order).
    """

    name: str
    shape: tuple[int, ...]
    doc: str = ""

    @property
    def size(self) -> int:
        """Number of doubles of one value: the product of :attr:`shape`."""
        return math.prod(self.shape)


@dataclass(frozen=True)
class Parameter:
    """A runtime parameter: an entry of ``p``, also a keyword argument by its name."""

    name: str
    default: float
    unit: str = ""
    doc: str = ""


@dataclass(frozen=True)
class Function:
    """One generated function ``void c_name(const double *in..., double *out)``.

    Attributes
    ----------
    name
        Python name, e.g. ``"mass_matrix"``.
    c_name
        C symbol, e.g. ``"planar2_mass_matrix"``.
    doc
        One-line docstring.
    inputs
        Inputs in C argument order.
    output
        The output array (the first one, when there are several).
    operations
        Arithmetic operations of the generated C (0 when unknown).
    more_outputs
        Further output arrays: a function with several outputs returns a tuple
        (``out=`` takes a tuple) and its C takes one pointer per output, named as the
        outputs (``out`` when there is one).
    """

    name: str
    c_name: str
    doc: str
    inputs: tuple[Argument, ...]
    output: Argument
    operations: int = 0
    more_outputs: tuple[Argument, ...] = ()

    @property
    def outputs(self) -> tuple[Argument, ...]:
        """Every output, in order (one for most functions)."""
        return (self.output, *self.more_outputs)

    @property
    def output_names(self) -> tuple[str, ...]:
        """The C names of the output pointers: ``("out",)``, or the outputs' names."""
        if not self.more_outputs:
            return (OUT,)
        return tuple(a.name for a in self.outputs)

    @property
    def input_names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.inputs)

    @property
    def has_params(self) -> bool:
        """Whether the last input is the runtime-parameter vector ``p``."""
        return bool(self.inputs) and self.inputs[-1].name == PARAMS

    @property
    def positional(self) -> tuple[Argument, ...]:
        """The inputs other than ``p``: positional or keyword in Python."""
        return self.inputs[:-1] if self.has_params else self.inputs

    def input(self, name: str) -> Argument:
        """The input ``name``; KeyError if there is none."""
        for arg in self.inputs:
            if arg.name == name:
                return arg
        raise KeyError(f"{self.name} has no input {name!r}")


@dataclass(frozen=True)
class Manifest:
    """Everything known about a generated package, without its code.

    Attributes
    ----------
    robot
        Robot name: prefix of every file and C symbol.
    description
        Free text from the robot description (escaped wherever it is written).
    source
        The description's path, relative to the project root when inside it.
    spec_hash
        :func:`files_hash` of the description and the files it reads (staleness check).
    depends
        The files the description reads (a URDF-based TOML's URDF), relative like
        ``source``; written only when there are some.
    dof
        Number of joints n.
    floating
        Whether the base floats (Pinocchio's free-flyer in front of the joints: q has
        :attr:`nq` = n + 7 entries, velocities :attr:`nv` = n + 6); written only when so.
    joints
        Joint names, in order.
    contacts
        A floating robot's rigid contacts, (frame, ``"point"`` | ``"6d"``) in the row
        order of the contact functions; written only when there are some.
    parameters
        Runtime parameters, in the order of ``p``.
    functions
        The generated functions.
    """

    robot: str
    description: str = ""
    source: str = ""
    spec_hash: str = ""
    depends: tuple[str, ...] = ()
    dof: int = 0
    floating: bool = False
    joints: tuple[str, ...] = ()
    contacts: tuple[tuple[str, str], ...] = ()
    parameters: tuple[Parameter, ...] = ()
    functions: tuple[Function, ...] = field(default=())

    # -- queries ----------------------------------------------------------

    @property
    def nq(self) -> int:
        """Size of the configuration q."""
        return self.dof + (7 if self.floating else 0)

    @property
    def nv(self) -> int:
        """Size of the velocities, accelerations and torques."""
        return self.dof + (6 if self.floating else 0)

    @property
    def has_rk4(self) -> bool:
        """Whether the package composes ``linearize`` and ``rk4_step(_jacobian)`` from
        forward dynamics and its derivatives (kg_rk4.h, :mod:`sim.rk4`): a fixed base's
        (its RK4 adds in q's vector space; a floating base's is not composed yet)."""
        return "forward_dynamics_derivatives" in self.function_names and not self.floating

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def param_defaults(self) -> tuple[float, ...]:
        return tuple(p.default for p in self.parameters)

    @property
    def function_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.functions)

    def function(self, name: str) -> Function:
        """The function ``name``; KeyError naming the robot if there is none."""
        for f in self.functions:
            if f.name == name:
                return f
        raise KeyError(f"{self.robot} has no generated function {name!r}; "
                       f"known: {', '.join(self.function_names)}")

    @property
    def c_parts(self) -> int:
        """Translation units of the scalar C: one per :data:`C_PART_OPERATIONS` of the
        functions' operations (rounded, at least 1, at most :data:`MAX_C_PARTS`)."""
        total = sum(f.operations for f in self.functions)
        return max(1, min(MAX_C_PARTS, round(total / C_PART_OPERATIONS)))

    @property
    def c_sources(self) -> tuple[str, ...]:
        """The scalar C's files: ``<robot>.c``, then ``<robot>_part_<k>.c`` for k ≥ 1."""
        return (f"{self.robot}.c",
                *(f"{self.robot}_part_{k}.c" for k in range(1, self.c_parts)))

    @property
    def c_part_of(self) -> dict[str, int]:
        """The part of the scalar C (index into :attr:`c_sources`) defining each function,
        by C name (:func:`balanced_parts`); the compositions of :attr:`has_rk4` are in part 0."""
        return balanced_parts([(f.c_name, f.operations) for f in self.functions], self.c_parts)

    def c_sources_of(self, names: Sequence[str]) -> tuple[str, ...]:
        """The scalar C's files that define the functions ``names`` (C names of this
        manifest); all of them if one is not a generated function (a composition, which
        calls into other parts)."""
        part = self.c_part_of
        if any(name not in part for name in names):
            return self.c_sources
        return tuple(src for k, src in enumerate(self.c_sources)
                     if any(part[name] == k for name in names))

    @property
    def simulation_sources(self) -> tuple[str, ...]:
        """The files of the closed-loop simulation kernel (``<robot>_simulate.c`` first)."""
        return (f"{self.robot}_simulate.c", *self.c_sources)

    def with_c_prefix(self, prefix: str) -> Manifest:
        """A copy whose C symbols are ``<robot>_<prefix><name>`` (e.g. CasADi's adapter)."""
        return replace(self, functions=tuple(
            replace(f, c_name=f"{self.robot}_{prefix}{f.name}") for f in self.functions))

    # -- checks -----------------------------------------------------------

    def validate(self) -> Manifest:
        """Return self; raise :class:`ManifestError` naming the first inconsistency."""
        _identifier(self.robot, "robot name")
        if not all(math.isfinite(p.default) for p in self.parameters):
            raise ManifestError(f"{self.robot}: parameter defaults must be finite")
        names = self.param_names
        if len(set(names)) != len(names):
            raise ManifestError(f"{self.robot}: duplicate parameter names {list(names)}")
        inputs = {a.name for f in self.functions for a in f.inputs}
        for name in names:
            _identifier(name, "parameter name")
            if name in (PARAMS, OUT) or name in inputs:
                raise ManifestError(f"parameter name {name!r} clashes with an argument name")
        seen: set[str] = set()
        for f in self.functions:
            _identifier(f.name, "function name")
            _identifier(f.c_name, f"C name of {f.name}")
            if f.name in seen:
                raise ManifestError(f"duplicate function name {f.name!r}")
            seen.add(f.name)
            if len(set(f.input_names)) != len(f.input_names):
                raise ManifestError(f"{f.name}: duplicate input names {list(f.input_names)}")
            outs = [a.name for a in f.more_outputs]
            if outs and len(set(f.output_names)) != len(f.output_names):
                raise ManifestError(f"{f.name}: duplicate output names {list(f.output_names)}")
            if set(outs) & set(f.input_names):
                raise ManifestError(f"{f.name}: an output is named like an input")
            for arg in (*f.inputs, *f.outputs):
                _identifier(arg.name, f"{f.name}: argument name")
                if any(d < 1 for d in arg.shape):
                    raise ManifestError(f"{f.name}: {arg.name} has shape {arg.shape}")
            if OUT in f.input_names:
                raise ManifestError(f"{f.name}: an input may not be called 'out'")
            if PARAMS in f.input_names and self.parameters:  # else p is an ordinary input
                if not f.has_params:
                    raise ManifestError(f"{f.name}: the parameter input p must be last")
                if f.inputs[-1].size != len(self.parameters):
                    raise ManifestError(f"{f.name}: p has size {f.inputs[-1].size} but there "
                                        f"are {len(self.parameters)} parameters")
        return self

    # -- JSON -------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        return {
            "robot": self.robot,
            "description": self.description,
            "source": self.source,
            "spec_hash": self.spec_hash,
            **({"depends": list(self.depends)} if self.depends else {}),
            "dof": self.dof,
            **({"floating": True} if self.floating else {}),
            "joints": list(self.joints),
            **({"contacts": [{"frame": f, "type": k} for f, k in self.contacts]}
               if self.contacts else {}),
            "parameters": [{"name": p.name, "default": p.default, "unit": p.unit,
                            "doc": p.doc} for p in self.parameters],
            "functions": [{"name": f.name, "c_name": f.c_name, "doc": f.doc,
                           "inputs": [_argument_dict(a) for a in f.inputs],
                           "output": _argument_dict(f.output),
                           "operations": f.operations,
                           **({"more_outputs": [_argument_dict(a) for a in f.more_outputs]}
                              if f.more_outputs else {})} for f in self.functions],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Manifest:
        """The manifest of ``data`` (as :meth:`to_dict` writes it), validated."""
        try:
            return cls(
                robot=str(data["robot"]),
                description=str(data.get("description", "")),
                source=str(data.get("source", "")),
                spec_hash=str(data.get("spec_hash", "")),
                depends=tuple(str(d) for d in data.get("depends", ())),
                dof=int(data.get("dof", 0)),
                floating=bool(data.get("floating", False)),
                joints=tuple(str(j) for j in data.get("joints", ())),
                contacts=tuple((str(c["frame"]), str(c["type"]))
                               for c in data.get("contacts", ())),
                parameters=tuple(Parameter(str(p["name"]), float(p["default"]),
                                           str(p.get("unit", "")), str(p.get("doc", "")))
                                 for p in data.get("parameters", ())),
                functions=tuple(Function(str(f["name"]), str(f["c_name"]), str(f.get("doc", "")),
                                         tuple(_argument(a) for a in f["inputs"]),
                                         _argument(f["output"]), int(f.get("operations", 0)),
                                         tuple(_argument(a) for a in f.get("more_outputs", ())))
                                for f in data.get("functions", ())),
            ).validate()
        except (KeyError, TypeError, ValueError) as exc:
            if isinstance(exc, ManifestError):
                raise
            raise ManifestError(f"malformed manifest: {type(exc).__name__}: {exc}") from None

    def to_json(self) -> str:
        """Deterministic JSON text (sorted keys, ASCII only: every character escaped)."""
        return json.dumps(self.to_dict(), indent=1, sort_keys=True, ensure_ascii=True) + "\n"

    @classmethod
    def from_json(cls, text: str) -> Manifest:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"manifest is not JSON: {exc}") from None
        if not isinstance(data, dict):
            raise ManifestError("manifest is not a JSON object")
        return cls.from_dict(data)

    @classmethod
    def read(cls, folder: Path | str) -> Manifest:
        """The manifest of the generated folder ``folder``."""
        path = Path(folder) / FILE_NAME
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as exc:
            raise ManifestError(f"{path}: cannot read the manifest ({exc.strerror})") from None
        try:
            return cls.from_json(text)
        except ManifestError as exc:
            raise ManifestError(f"{path}: {exc}") from None

    def write(self, folder: Path | str) -> Path:
        path = Path(folder) / FILE_NAME
        path.write_text(self.to_json(), encoding="utf-8")
        return path


def files_hash(paths: Sequence[Path]) -> str:
    """The staleness hash of a description: sha256 of the one file's bytes, or, when it
    reads further files, sha256 of the lines ``<sha256 of each file's bytes>`` in order."""
    digests = [hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths]
    if len(digests) == 1:
        return digests[0]
    return hashlib.sha256("\n".join(digests).encode()).hexdigest()


def _argument_dict(arg: Argument) -> dict[str, Any]:
    return {"name": arg.name, "shape": list(arg.shape), "doc": arg.doc}


def _argument(data: Mapping[str, Any]) -> Argument:
    return Argument(str(data["name"]), tuple(int(d) for d in data["shape"]),
                    str(data.get("doc", "")))


def _identifier(name: str, what: str) -> None:
    if not (name.isidentifier() and name.isascii()) or keyword.iskeyword(name):
        raise ManifestError(f"{what} {name!r} is not a valid C and Python identifier")
