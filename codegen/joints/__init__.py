"""Joint kinds: one module per kind (:mod:`~codegen.joints.revolute`,
:mod:`~codegen.joints.prismatic`), the protocol in :mod:`~codegen.joints.base`, and
this registry, the one place that lists them.

:data:`KINDS` is in the order error messages name them. Adding a kind: a module with a
:class:`~codegen.joints.base.JointKind` and its entry here (docs/recipes/add-a-joint-type.md).
"""

from __future__ import annotations

from codegen.joints.base import JointKind
from codegen.joints.prismatic import PRISMATIC
from codegen.joints.revolute import REVOLUTE

__all__ = ["KINDS", "JointKind", "joint_kind", "kind_names", "urdf_kind", "urdf_limited",
           "urdf_types"]

#: Every kind, by description name, in the order error messages list them.
KINDS: dict[str, JointKind] = {kind.name: kind for kind in (REVOLUTE, PRISMATIC)}


def kind_names() -> tuple[str, ...]:
    """The description names (``type = "..."``) of every kind."""
    return tuple(KINDS)


def joint_kind(name: str) -> JointKind:
    """The kind a description's ``type`` names (a KeyError for an unknown name; the
    loaders check the name first, with a one-line error)."""
    return KINDS[name]


def urdf_types() -> tuple[str, ...]:
    """The URDF joint types imported as a moving joint, in registry order."""
    return tuple(t for kind in KINDS.values() for t in kind.urdf_types)


def urdf_kind(urdf_type: str) -> JointKind:
    """The kind a URDF ``<joint type>`` is imported as."""
    return next(kind for kind in KINDS.values() if urdf_type in kind.urdf_types)


def urdf_limited() -> frozenset[str]:
    """The URDF joint types whose ``<limit>`` bounds the range."""
    return frozenset(t for kind in KINDS.values() for t in kind.urdf_limited)
