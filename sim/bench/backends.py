"""The backends called from Python, each giving a callable per function and mode.

A backend's :meth:`Backend.callable` returns ``f(*state_inputs)`` for ``python-call``
(one state: 1-D arrays) or ``python-batch`` (a leading batch axis), the runtime
parameters at their defaults bound or omitted (the generated functions default to
them); :meth:`Backend.output` turns what ``f`` returns into an array of the output's
shape. :class:`Unavailable` says why a backend cannot run a function.
"""

from __future__ import annotations

import functools
from typing import ClassVar

import numpy as np
import sympy as sp

from codegen.emit import function_set
from codegen.emit.functions import FORWARD_DYNAMICS
from codegen.robot import Robot
from sim.bench.cases import Case, Function, numeric_function, pinocchio_call

#: Expanding the symbolic expressions is affordable up to this many joints.
LAMBDIFY_EXPANDED_MAX_DOF = 3


def flat_outputs(value) -> np.ndarray:
    """One output as a float array; a tuple of several as their row-major concatenation."""
    if isinstance(value, tuple):
        return np.concatenate([np.ravel(np.array(v, dtype=float)) for v in value])
    return np.array(value, dtype=float)


class Unavailable(Exception):
    """This backend cannot evaluate this function here (the message says why)."""


class Backend:
    """Base class: a name, its Python modes, a callable per function."""

    name: ClassVar[str]
    modes: ClassVar[tuple[str, ...]] = ("python-call",)
    #: Whether ``out=`` is accepted; batches are then timed into a preallocated array.
    takes_out: ClassVar[bool] = False
    #: Whether its values are checked against the numeric path (baselines compute nothing).
    checked: ClassVar[bool] = True

    def callable(self, case: Case, function: Function, mode: str):
        raise NotImplementedError

    def output(self, case: Case, function: Function, value) -> np.ndarray:
        """``value`` as an array of the output's shape (several outputs: a tuple,
        concatenated row-major)."""
        return flat_outputs(value).reshape(function.output_shape)

    def note(self, case: Case, function: Function) -> str:
        return ""


class JinjaC(Backend):
    """The Jinja-templated C behind the FASTCALL extension (``generated.<robot>``).

    Batch modes (the simd helper's block): ``python-batch`` is the scalar code on one
    thread (the package built with ``simd=False``: a C loop over the states, as before
    SIMD lanes); ``python-batch-simd`` the default build's SIMD lanes on one thread;
    ``python-batch-threads`` the lanes on every CPU available (``threads=None``).
    """

    name = "jinja-c"
    modes = ("python-call", "python-batch", "python-batch-simd", "python-batch-threads",
             "c-loop")
    takes_out = True

    def module(self, case: Case):
        if case.package.c is None:
            raise Unavailable("no working C compiler: the package fell back to numpy")
        return case.package.c

    def scalar_module(self, case: Case):
        """The package's extension built without SIMD lanes (cached)."""
        self.module(case)
        if "scalar_c" not in case.package._cache:
            from sim.loader import build_extension, imported_extension

            case.package._cache["scalar_c"] = build_extension(
                case.package.folder, imported_extension(case.package.manifest), simd=False)
        return case.package._cache["scalar_c"]

    def callable(self, case, function, mode):
        if mode == "python-batch":
            return functools.partial(getattr(self.scalar_module(case), function.name),
                                     threads=1)
        fn = getattr(self.module(case), function.name)
        if mode == "python-batch-simd":
            return functools.partial(fn, threads=1)
        return fn


class CasadiC(JinjaC):
    """CasADi's generated C, behind the same extension wrapper (no SIMD variants)."""

    name = "casadi-c"
    modes = ("python-call", "python-batch", "c-loop")

    def callable(self, case, function, mode):
        fn = getattr(self.module(case), function.name)
        return functools.partial(fn, threads=1) if mode == "python-batch" else fn

    def module(self, case: Case):
        from sim import toolchain

        try:
            return case.package.casadi_c
        except (toolchain.BuildError, FileNotFoundError) as exc:
            raise Unavailable(f"CasADi C did not build: {str(exc).splitlines()[0]}") from None


class CasadiVM(Backend):
    """The serialized ``casadi.Function`` evaluated by CasADi's virtual machine."""

    name = "casadi-vm"

    def callable(self, case, function, mode):
        try:
            fn = case.package.casadi_functions[function.name]
        except (OSError, RuntimeError, KeyError) as exc:
            raise Unavailable(f"no CasADi Function: {exc}") from None
        if "p" not in function.inputs:
            return fn
        p = case.p
        return lambda *args: fn(*args, p)


class Numpy(Backend):
    """The generated numpy module (``PACKAGE.numpy``)."""

    name = "numpy"
    modes = ("python-call", "python-batch")
    takes_out = True

    def callable(self, case, function, mode):
        return getattr(case.package.numpy, function.name)


class Numeric(Backend):
    """:mod:`sim.numeric`, the reference."""

    name = "numeric"

    def callable(self, case, function, mode):
        ref = numeric_function(function.name, case.robot)
        return functools.partial(ref, case.numeric_robot)


class Lambdify(Backend):
    """``sympy.lambdify``: the naive baseline."""

    name = "lambdify"

    def note(self, case, function):
        how = ("expanded expressions" if case.dof <= LAMBDIFY_EXPANDED_MAX_DOF
               else "DynamicsModel.lambdify, straight-line (expanding is too large)")
        solve = ("; M and h lambdified, np.linalg.solve"
                 if function.name == FORWARD_DYNAMICS.name else "")
        return how + solve

    def callable(self, case, function, mode):
        if case.robot.floating:
            raise Unavailable("Kane's symbolic model is a fixed base's (a floating base is "
                              "derived recursively only)")
        output = function_set.spec(function.name).model_output
        solved = function.name == FORWARD_DYNAMICS.name   # M and h lambdified, then solved
        if output is None and not solved:
            raise Unavailable(f"the symbolic model has no {function.name}")
        model = _model(case.robot)
        # every group is an argument (the straight-line program may use any of them);
        # the ones a function does not take are zeros
        groups = ("q", "qd", "qdd", "p") if model.params else ("q", "qd", "qdd")
        zeros = np.zeros(case.dof)
        fixed = {"p": case.p}
        taken = [a for a in function.state_inputs if a in groups]

        def arguments(args) -> list:
            given = dict(zip(taken, args, strict=False))
            return [given.get(g, fixed.get(g, zeros)) for g in groups]

        if solved:
            f = _lambdified(case, ("M", "h"), groups)

            def call(*args):
                mass, h = f(*arguments(args))
                return np.linalg.solve(np.array(mass, dtype=float),
                                       args[2] - np.array(h, dtype=float).ravel())
            return call
        f = _lambdified(case, (output,), groups)
        return lambda *args: f(*arguments(args))[0]


@functools.cache
def _model(robot: Robot):
    """The Kane model of the case's own description ``robot`` (never a shipped robot
    looked up by name) with its joints' friction and armature (as generated)."""
    from codegen.joint_terms import with_joint_terms
    from codegen.kane import derive

    return with_joint_terms(derive(robot))


@functools.cache
def _lambdified_for(robot: Robot, outputs: tuple[str, ...], groups: tuple[str, ...]):
    model = _model(robot)
    args = [list(model.inputs[g]) for g in groups]
    if robot.dof <= LAMBDIFY_EXPANDED_MAX_DOF:
        exprs = [model.expanded(model.output(o)) for o in outputs]
        return sp.lambdify(args, exprs, modules="numpy")
    return model.lambdify(list(outputs), list(groups))


def _lambdified(case: Case, outputs, groups):
    return _lambdified_for(case.robot, tuple(outputs), tuple(groups))


class Pinocchio(Backend):
    """Pinocchio from Python on the model :mod:`sim.pinocchio_model` builds."""

    name = "pinocchio"

    def callable(self, case, function, mode):
        counterpart = function_set.spec(function.name).pinocchio
        if counterpart is None:
            raise Unavailable("no Pinocchio counterpart")
        if counterpart.tool_frame:
            return _pinocchio_kinematics(case, counterpart)
        lacks = case.pinocchio_lacks(function.name, armature_known=True)
        if lacks:
            raise Unavailable(lacks)
        try:
            import pinocchio as pin
        except ImportError as exc:
            raise Unavailable(f"pinocchio is not installed ({exc})") from None
        if counterpart.constraints:
            from sim.bench.contacts import python_call

            return python_call(case.pinocchio_contacts, counterpart)
        model = case.pinocchio_model
        if counterpart.zero_acceleration or counterpart.data:
            return pinocchio_call(model, model.createData(), counterpart)
        return functools.partial(getattr(pin, counterpart.python), model, model.createData())

    def output(self, case, function, value):
        counterpart = function_set.spec(function.name).pinocchio
        if counterpart.constraints:
            from sim.bench.contacts import ours

            return ours(case.pinocchio_contacts.kinds, counterpart, value).reshape(
                function.output_shape)
        value = np.array(getattr(value, "vector", value), dtype=float)   # a Force: its 6
        value = case.pinocchio_output(function.name, value).reshape(function.output_shape)
        if function_set.spec(function.name).pinocchio.convert == "linear_first":
            value = np.concatenate([value[3:], value[:3]])   # Pinocchio's [v; w] as [w; v]
        return value

    def note(self, case, function):
        counterpart = function_set.spec(function.name).pinocchio
        return counterpart.label if counterpart is not None else "pin.-"


def _pinocchio_kinematics(case: Case, counterpart):
    """The tool frame's call of ``counterpart`` (a frame placement, Jacobian or classical
    acceleration) on the model with the tool frame (:mod:`sim.kinematics`)."""
    try:
        import pinocchio as pin
    except ImportError as exc:
        raise Unavailable(f"pinocchio is not installed ({exc})") from None
    model, frame = case.pinocchio_tool_model
    data = model.createData()
    if counterpart.python == "updateFramePlacement":
        def pose(q):
            pin.forwardKinematics(model, data, q)
            return pin.updateFramePlacement(model, data, frame).homogeneous
        return pose
    reference = getattr(pin.ReferenceFrame, counterpart.frame)
    if counterpart.python == "getFrameClassicalAcceleration":
        zero = np.zeros(model.nv)

        def bias(q, qd):
            pin.forwardKinematics(model, data, q, qd, zero)
            return pin.getFrameClassicalAcceleration(model, data, frame, reference).vector
        return bias
    return lambda q: pin.computeFrameJacobian(model, data, q, frame, reference)


class TrivialExtension(Backend):
    """The call-overhead baseline of :mod:`sim.bench.baseline` (not the function's values)."""

    name = "trivial-ext"
    checked = False

    def callable(self, case, function, mode):
        from sim import toolchain
        from sim.bench.baseline import trivial_module

        try:
            return getattr(trivial_module(case), function.name)
        except toolchain.CompilerUnavailable as exc:
            raise Unavailable(f"no C compiler: {str(exc).splitlines()[0]}") from None

    def note(self, case, function):
        return "baseline: same arrays in, same output shape out, no computation"


#: Backends in table order; ``pinocchio-cpp`` (a C++ loop only) is in :mod:`sim.bench.cpp`.
PYTHON_BACKENDS: dict[str, Backend] = {b.name: b for b in (
    JinjaC(), CasadiC(), CasadiVM(), Numpy(), Numeric(), Lambdify(), Pinocchio(),
    TrivialExtension())}
