"""The generated code's derivation of a robot's dynamics, whatever its base.

:func:`derive` is :func:`codegen.recursive.derive` for a fixed base and
:func:`codegen.floating_base.derive` for a floating one (which builds on the first); the
pipeline, the command line and the tools call it. :func:`codegen.kane.derive` stays the
fixed base's reference.
"""

from __future__ import annotations

from codegen import floating_base, recursive
from codegen.model import DynamicsModel
from codegen.robot import Robot


def derive(robot: Robot) -> DynamicsModel:
    """M, C, G, h and τ of ``robot`` (nv × nv and nv; inputs q (nq), qd, qdd (nv))."""
    return (floating_base.derive if robot.floating else recursive.derive)(robot)
