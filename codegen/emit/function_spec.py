"""What a generated function is, declared once: :class:`FunctionSpec`, and the
:class:`Family` of specs one builder makes together.

A spec is declared in the program module of its family (``codegen/emit/<family>_programs.py``,
next to the builder); :mod:`codegen.emit.function_set` lists the families in output order,
and every table about functions is derived from it: the pipeline's program list, the
operations table of ``kanegen generate``, the bench's functions, numeric references and
Pinocchio calls (C++ loop and Python), the CasADi AD rows of the derivative bench. A
family's builder takes its names, input and output arguments from its specs, and
:meth:`Family.programs` checks what it built against them.

The inputs of every function come from :func:`standard_inputs` (q, qd, qdd, tau and p, with
their docs) plus the few a family adds (:meth:`Inputs.plus`). ``p``, the runtime
parameters, is never listed in a spec: a program takes it last when the robot has
runtime parameters (and, for some families, only when its outputs use them).

The numeric reference and the Pinocchio counterpart are named, not imported: the
generator never imports ``sim`` (the tools resolve ``"module:function"`` themselves).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from codegen.manifest import Argument
from codegen.symbols import vector

#: A dimension of an output's shape: a number, ``"n"`` (the joints) or a name the
#: builder resolves (``"P"`` the regressor's parameters, ``"b"`` the base parameters).
Dim = int | str
#: Joint terms a function's output can include (:mod:`codegen.joint_terms`), and both.
FRICTION, ARMATURE = "friction", "armature"
JOINT_TERMS = frozenset((FRICTION, ARMATURE))

#: The standard inputs and their docs (the generated headers, docstrings and manifest).
STANDARD_DOCS = {
    "q": "joint positions [rad or m]",
    "qd": "joint velocities",
    "qdd": "joint accelerations",
    "tau": "joint torques/forces [N m or N]",
}


@dataclass(frozen=True)
class Output:
    """An output array: its name, shape (row-major; :data:`Dim` entries) and doc."""

    name: str
    shape: tuple[Dim, ...]
    doc: str = ""


@dataclass(frozen=True)
class Pinocchio:
    """A function's counterpart in Pinocchio (the tests and the bench compare with it).

    Attributes
    ----------
    python
        The ``pinocchio`` function: called as ``pin.<python>(model, data, *inputs)``, or,
        with ``tool_frame``, the frame call of the tool frame's kinematics.
    cpp
        The C++ bench loop's statement on state ``k`` (``s.q[k]``, ``s.qd[k]``, ...).
    value
        What the loop reads after it (its (0, 0) entry is summed; a ``Data`` member).
    out
        The output in kanegen's convention, when not ``value`` (C++ expression).
    frame
        ``pinocchio.ReferenceFrame`` of a tool-frame Jacobian (``WORLD``, ...).
    tool_frame
        Evaluated on the model with the tool frame added (:mod:`sim.kinematics`).
    convert
        From Pinocchio's output to ours: ``"mirror_upper"`` (its upper triangle is
        filled), ``"regressor_map"`` (its π, :func:`sim.bench.cases.pinocchio_map`),
        ``"linear_first"`` (the Python call's rows are [v; ω], or [l; k] of a momentum;
        ``out`` reorders the C++ loop's), or ``""``.
    zero_acceleration
        The Python call takes a = 0 (nv zeros) after the inputs (the C++ statement passes
        ``g_zero`` itself).
    data
        The ``Data`` member the Python call's output is read from instead of its return
        value (``"acom[0]"``); a returned ``Force``/``Motion`` is read as its 6-vector.
    note
        What the bench prints for the call (default ``pin.<python>``).
    constraint_rows
        Non-empty: evaluated with the robot's declared contacts
        (:attr:`codegen.robot.Robot.contacts`) as Pinocchio ``RigidConstraintModel`` objects
        (``CONTACT_3D`` / ``CONTACT_6D``, LOCAL), one flag per Pinocchio output (in order):
        whether its first axis runs over the stacked contacts (J, γ, λ and its derivatives:
        a 6d contact's halves are swapped into kanegen's order). The C++ statement uses the
        loop's ``g_contact_models`` and ``g_contact_datas`` (``initConstraintDynamics`` done
        once, outside the timed loop) and its ``out`` is in kanegen's rows already; the
        Python call is :mod:`sim.bench.contacts`' (by ``python``).
    baumgarte_kd
        Non-zero: the constraint models carry Pinocchio's Baumgarte corrector with this
        Kd and Kp = 0 (the C++ loop's ``g_corrected_models``), and the bench's
        ``correction`` input is what that corrector prescribes, −Kd J v.
    """

    python: str
    cpp: str
    value: str
    out: str = ""
    frame: str = ""
    tool_frame: bool = False
    convert: str = ""
    zero_acceleration: bool = False
    data: str = ""
    note: str = ""
    constraint_rows: tuple[bool, ...] = ()
    baumgarte_kd: float = 0.0

    @property
    def label(self) -> str:
        return self.note or f"pin.{self.python}"

    @property
    def constraints(self) -> bool:
        """Whether it is evaluated on the robot's contacts (``constraint_rows``)."""
        return bool(self.constraint_rows)


@dataclass(frozen=True)
class FunctionSpec:
    """One generated function ``name(*inputs[, p]) -> outputs``.

    Attributes
    ----------
    name
        The Python name (C: ``<robot>_<name>``).
    summary
        One line on what it returns (the program's doc adds the robot's terms).
    inputs
        Input names in order, ``p`` apart (see the module docstring).
    outputs
        The outputs in order (derivative functions have several).
    symbol
        Its column in ``kanegen generate``'s operations table (default ``name``).
    reference
        ``"module:function"`` of the numeric path's ``f(numeric_robot, *inputs)``
        (``f(robot, numeric_robot, *inputs)`` with ``reference_takes_robot``), or None.
    pinocchio
        Its Pinocchio counterpart, or None.
    terms
        The joint terms (:data:`FRICTION`, :data:`ARMATURE`) its output includes.
    model_output
        The :class:`~codegen.model.DynamicsModel` output it returns, if one (the bench's
        ``lambdify`` baseline evaluates that).
    differentiates
        (primal function, inputs) of a derivative function: what CasADi's AD of the
        primal's graph gives for comparison.
    bench
        Timed by ``kanegen bench`` (needs ``reference``).
    per_frame
        Also generated for every frame on request as ``<name>_<frame>``.
    """

    name: str
    summary: str
    inputs: tuple[str, ...]
    outputs: tuple[Output, ...]
    symbol: str = ""
    reference: str | None = None
    reference_takes_robot: bool = False
    pinocchio: Pinocchio | None = None
    terms: frozenset[str] = frozenset()
    model_output: str | None = None
    differentiates: tuple[str, tuple[str, ...]] | None = None
    bench: bool = False
    per_frame: bool = False

    @property
    def header(self) -> str:
        return self.symbol or self.name

    def output(self, k: int = 0, doc: str | None = None, **dims: int) -> Argument:
        """Output ``k`` as an :class:`Argument`, its named dimensions given by ``dims``
        (``n=`` the joints, and any other the shape names)."""
        out = self.outputs[k]
        return Argument(out.name, tuple(d if isinstance(d, int) else dims[d] for d in out.shape),
                        out.doc if doc is None else doc)


@dataclass(frozen=True)
class Inputs:
    """Input arguments bound to their symbols, by name (:func:`standard_inputs`)."""

    arguments: Mapping[str, tuple[Argument, tuple[sp.Symbol, ...]]]

    def plus(self, name: str, doc: str, symbols: Sequence[sp.Symbol]) -> Inputs:
        """These inputs and one more (a vector of ``len(symbols)``)."""
        return Inputs({**self.arguments, name: (Argument(name, (len(symbols),), doc),
                                                tuple(symbols))})

    def of(self, spec: FunctionSpec, with_p: bool = True) -> list:
        """``spec``'s inputs in order, then ``p`` when there is one and ``with_p``."""
        names = (*spec.inputs, "p") if with_p and "p" in self.arguments else spec.inputs
        return [self.arguments[k] for k in names]


def standard_inputs(q: Sequence[sp.Symbol], qd: Sequence[sp.Symbol],
                    qdd: Sequence[sp.Symbol] | None = None,
                    params: Sequence[sp.Symbol] = ()) -> Inputs:
    """q, qd, qdd, tau and, when there are runtime parameters, p: the inputs every family
    draws from, with the docs of :data:`STANDARD_DOCS`. ``qdd`` defaults to the symbols
    ``qdd1..`` of :func:`codegen.symbols.joint_symbols` (a model's), tau is ``tau1..``."""
    n = len(qd)   # the velocity's size (q has 7 - 6 = 1 more on a floating base)
    qdd = vector("qdd", n) if qdd is None else qdd
    symbols = {"q": q, "qd": qd, "qdd": qdd, "tau": vector("tau", n)}
    arguments = {k: (Argument(k, (len(v),), STANDARD_DOCS[k]), tuple(v))
                 for k, v in symbols.items()}
    if params:
        names = ", ".join(str(p) for p in params)
        arguments["p"] = (Argument("p", (len(params),), f"runtime parameters ({names})"),
                          tuple(params))
    return Inputs(arguments)


@dataclass(frozen=True)
class Family:
    """Functions one builder makes together (they share a derivation or a CSE).

    Attributes
    ----------
    name
        A short name (``"dynamics"``, ``"kinematics"``, ...).
    specs
        Its functions, in the order the builder returns them.
    build
        ``build(source) -> list[Program]``: the programs of the specs that apply to the
        robot (some only with friction, per-frame ones once per frame on request).
    source
        What ``build`` takes: ``"model"`` (the derived
        :class:`~codegen.model.DynamicsModel`) or ``"robot"`` (the
        :class:`~codegen.robot.Robot` alone: built in a worker during the derivation).
    opt_in
        ``""`` (always generated) or the option that asks for it (``"derivatives"``).
    floating, fixed
        Whether it is generated for a robot on a floating base, on a fixed one.
    when
        A further condition on the robot (``when(robot) -> bool``), or None: e.g. the
        task-space law asks for a serial arm of 3 joints or more with a tool frame.
    """

    name: str
    specs: tuple[FunctionSpec, ...]
    build: Callable[[Any], list] = field(compare=False)
    source: str = "model"
    opt_in: str = ""
    floating: bool = False
    fixed: bool = True
    when: Callable[[Any], bool] | None = field(default=None, compare=False)

    def applies(self, robot) -> bool:
        """Whether ``robot`` gets this family (not every one has a floating base's form,
        and ``when`` may ask more of it)."""
        kind = self.floating if robot.floating else self.fixed
        return kind and (self.when is None or self.when(robot))

    def programs(self, source) -> list:
        """``build(source)``, checked against the specs (:func:`check_program`)."""
        robot = source.robot if self.source == "model" else source
        built = self.build(source)
        for program in built:
            check_program(self, program, robot.nv, tuple(f.name for f in robot.frames))
        return built


def spec_of(family: Family, name: str, frames: Sequence[str] = ()) -> FunctionSpec:
    """The spec of the function ``name`` of ``family`` (``<spec>_<frame>`` included)."""
    exact = [spec for spec in family.specs if spec.name == name]
    framed = [spec for spec in family.specs if spec.per_frame
              and name in {f"{spec.name}_{frame}" for frame in frames}]
    if exact or framed:
        return (exact or framed)[0]
    raise ValueError(f"{family.name} built {name!r}, which none of its specs declares")


def check_program(family: Family, program, dof: int, frames: Sequence[str] = ()) -> None:
    """Raise ValueError unless ``program`` is what its spec declares: the inputs (``p``
    optional, last), the outputs' names and their shapes (``n`` = ``dof``, the velocity's
    size)."""
    spec = spec_of(family, program.name, frames)
    names = tuple(arg.name for arg, _ in program.inputs)
    if names not in (spec.inputs, (*spec.inputs, "p")):
        raise ValueError(f"{program.name}: inputs {names}, its spec declares {spec.inputs}")
    outputs = [program.output, *program.more_outputs]
    declared = [(o.name, len(o.shape)) for o in spec.outputs]
    if [(arg.name, len(arg.shape)) for arg, _ in outputs] != declared:
        raise ValueError(f"{program.name}: outputs {[a.name for a, _ in outputs]}, its spec "
                         f"declares {[o.name for o in spec.outputs]}")
    for (arg, _), out in zip(outputs, spec.outputs, strict=True):
        for size, dim in zip(arg.shape, out.shape, strict=True):
            expected = dof if dim == "n" else dim   # another name: the builder's to size
            if isinstance(expected, int) and size != expected:
                raise ValueError(f"{program.name}: {arg.name} has shape {arg.shape}, its "
                                 f"spec declares {out.shape}")
