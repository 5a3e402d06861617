"""Every generated function, by family, in output order: the one list of them.

The manifest, the C header and every backend list a robot's functions in this order
(so it is part of the output bytes): dynamics, passivity torque, control laws,
kinematics, (fixed-base serial arms of 3 joints or more with a tool) the task-space law,
(floating bases) the centre of mass and centroidal momentum, (floating bases
with contacts) the contacts, regressors, then the opt-in derivatives (with contacts:
theirs), then (floating bases) the configuration maps. Each family's specs and builder
are declared in its program module (:mod:`codegen.emit.function_spec` says what a spec
holds); the tables other modules need are derived here, from :data:`FAMILIES`. A family
that only one kind of base gets (``Family(floating=..., fixed=...)``) sits where the list
above names it; the others' order, and so a fixed-base robot's bytes, do not change.

Where a function's mathematics lives (one rule, as Pinocchio's one module per algorithm
family with its derivatives beside it): the derivation in ``codegen/<family>.py``
(SymPy only, no Program: :mod:`codegen.recursive`, :mod:`codegen.passivity`,
:mod:`codegen.control`, :mod:`codegen.task_control`, :mod:`codegen.kinematics`,
:mod:`codegen.centroidal`, :mod:`codegen.contacts`, :mod:`codegen.regressor`,
:mod:`codegen.derivative_recursion`, :mod:`codegen.ldlt`), its specs and program builder
in ``codegen/emit/<family>_programs.py`` (the dynamics and control laws: in
:mod:`codegen.emit.functions`).
"""

from __future__ import annotations

from codegen.emit.centroidal_programs import CENTROIDAL
from codegen.emit.configuration_programs import CONFIGURATION
from codegen.emit.contact_programs import CONTACT_DERIVATIVES, CONTACTS
from codegen.emit.derivative_programs import DERIVATIVES
from codegen.emit.function_spec import Family, FunctionSpec
from codegen.emit.functions import CONTROL, DYNAMICS
from codegen.emit.kinematics_programs import KINEMATICS
from codegen.emit.passivity_programs import PASSIVITY
from codegen.emit.regressor_programs import REGRESSORS
from codegen.emit.task_control_programs import TASK_CONTROL

#: The families in output order.
FAMILIES: tuple[Family, ...] = (DYNAMICS, PASSIVITY, CONTROL, KINEMATICS, TASK_CONTROL,
                                CENTROIDAL,
                                CONTACTS, REGRESSORS, DERIVATIVES, CONTACT_DERIVATIVES,
                                CONFIGURATION)
#: Every function's spec, in output order.
SPECS: tuple[FunctionSpec, ...] = tuple(s for family in FAMILIES for s in family.specs)
_BY_NAME = {s.name: s for s in SPECS}
if len(_BY_NAME) != len(SPECS):
    raise ValueError("two function specs share a name")


def spec(name: str) -> FunctionSpec:
    """The spec of the generated function ``name`` (KeyError if there is none)."""
    return _BY_NAME[name]


def family(name: str) -> Family:
    """The family named ``name``."""
    return next(f for f in FAMILIES if f.name == name)


def names(family_name: str | None = None) -> tuple[str, ...]:
    """The function names of one family, or of all, in output order."""
    return tuple(s.name for s in (family(family_name).specs if family_name else SPECS))
