"""Load a :class:`codegen.robot.Robot` from a POE TOML description (the format:
docs/guide/describing-a-robot.md).

A joint is mounted on the link of the previous joint (the first on the base), or on the
link its optional ``parent`` names: a link of an earlier joint, or :data:`BASE` for the
base. Joints are listed parents first, so the robot is a kinematic tree in the order
given (:attr:`Robot.parents`, empty when it is a serial chain).

An optional ``[base]`` table makes the base float (Pinocchio's free-flyer,
:attr:`Robot.base`)::

    [base]
    type = "floating"          # or "fixed", the default (no [base] table: fixed)

    [base.link]                # the floating base's link: a joint link's keys
    name = "trunk"
    mass = 10.0
    com = [0, 0, 0]            # COM in the base frame
    inertia = [[...]]          # about the COM, in the COM frame (rotation)
    rotation = [[...]]         # optional: COM-frame axes in the base frame

A joint's ``parent`` may then name the base link too (as :data:`BASE` does), and
``[[contact]]`` tables (``frame = "<a [[frame]]'s name>"``, ``type = "point"`` or ``"6d"``,
:mod:`codegen.loaders.contacts`) declare the contacts of the ``contacts`` functions.

Every error is a :class:`codegen.validation.RobotSpecError` whose message names the file,
the key (``joints[1].link.inertia``) and what to change. Physical checks (unit axes,
proper rotations, positive mass, symmetric positive definite inertia obeying the
triangle inequality, finite values in range) are made at the parameters' default values.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import sympy as sp

from codegen import validation as v
from codegen.loaders import contacts as contact_requests
from codegen.loaders.frames import attach, frame_rows
from codegen.loaders.toml_document import JOINT_TERM_KEYS, Document, read_toml
from codegen.robot import Joint, Robot

Matrix = sp.ImmutableMatrix
#: The name of the base in a joint's ``parent`` key.
BASE = "base"


def load_poe(path: str | Path) -> Robot:
    """Load a POE robot description from a TOML file."""
    path = Path(path)
    return robot_from_dict(read_toml(path), str(path))


def robot_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Robot:
    """Build a robot from an already parsed TOML document (used by tests and importers)."""
    doc = Document(source)
    spec = doc.table(data, "", {"name", "gravity", "joints"}, {"description", "parameters",
                                                               "tool", "frame", "codegen",
                                                               "base", "contact"})
    name, description = doc.header(spec)
    parameters = doc.parameters(spec.get("parameters", {}))
    joint_names: set[str] = set()
    link_names: set[str] = set()
    base = doc.base(spec["base"], link_names) if "base" in spec else None
    rows = doc.rows(spec["joints"])
    joints = tuple(_joint(doc, row, f"joints[{i}]", joint_names, link_names)
                   for i, row in enumerate(rows))
    # [[frame]] poses are given in the base frame at home, as [tool] is
    links = {j.link.name: (i, Matrix(sp.eye(4))) for i, j in enumerate(joints)}
    if base is not None:   # a frame on the floating base's link: link −1
        links[base.name] = (-1, Matrix(sp.eye(4)))
    frames = attach(doc.source, frame_rows(doc, spec["frame"]), links) \
        if "frame" in spec else ()
    robot = Robot(
        name=name,
        joints=joints,
        gravity=doc.gravity(spec["gravity"]),
        parameters=parameters,
        tool=doc.tool(spec["tool"]) if "tool" in spec else None,
        description=description,
        source=source,
        frames=frames,
        parents=_parents(doc, rows, joints, base.name if base is not None else BASE),
        base=base,
    )
    if "contact" not in spec:
        return robot
    return contact_requests.attach(robot, contact_requests.contact_rows(doc, spec["contact"]))


def _parents(doc: Document, rows: list, joints: tuple[Joint, ...],
             base: str = BASE) -> tuple[int, ...]:
    """λ(i) of each joint from its row's ``parent`` (default: the previous joint's link);
    ``()`` when the joints form a serial chain (λ(i) = i − 1). ``base``: the floating
    base link's name, which names the base as :data:`BASE` does."""
    moved_by = {joint.link.name: i for i, joint in enumerate(joints)}
    parents = []
    for i, (row, joint) in enumerate(zip(rows, joints, strict=True)):
        if "parent" not in row:
            parents.append(i - 1)
            continue
        key, link = f"joints[{i}].parent", row["parent"]
        where = f"joint {joint.name!r}"
        if not isinstance(link, str):
            raise doc.error(key, f"{where}: expected a link name, got {v.quote(link)}")
        if link == base:   # the floating base's link (its name is no joint's link)
            link = BASE
        k = moved_by.get(link)
        if k is None and link != BASE:
            earlier = [BASE, *(j.link.name for j in joints[:i])]
            raise doc.error(key, f"{where}: no link {v.quote(link)}; name the link of an "
                                 f"earlier joint or the base ({v.listing(earlier, 10)})")
        if k is not None and link == BASE:
            raise doc.error(key, f"{where}: {BASE!r} names both the base and the link of "
                                 f"joints[{k}]; rename that link")
        if k == i:
            raise doc.error(key, f"{where}: names the joint's own link {v.quote(link)}; name "
                                 f"the link it is mounted on (an earlier joint's, or {BASE!r})")
        if k is not None and k > i:
            raise doc.error(key, f"{where}: link {v.quote(link)} is moved by the later joint "
                                 f"joints[{k}] {joints[k].name!r}; list joints parents first "
                                 f"(move joints[{k}] before this one)")
        parents.append(-1 if k is None else k)
    return () if parents == list(range(-1, len(joints) - 1)) else tuple(parents)


def _joint(doc: Document, data: Any, key: str, joint_names: set[str],
           link_names: set[str]) -> Joint:
    spec = doc.table(data, key, {"name", "type", "axis", "link"},
                     {"point", "limits", "parent", *JOINT_TERM_KEYS})
    name, kind = doc.joint_header(spec, key, joint_names)
    axis = doc.unit_vector(spec["axis"], f"{key}.axis")
    if kind.has_point:
        if "point" not in spec:
            raise doc.error(f"{key}.point", f"missing key point ({kind.point})")
        point = doc.vector(spec["point"], f"{key}.point")
    else:
        if "point" in spec:
            raise doc.error(f"{key}.point", f"a {kind.name} joint has no point; remove it")
        point = None
    limits = doc.limits(spec.get("limits"), f"{key}.limits")
    return Joint(name, kind.name, axis, point, doc.link(spec["link"], f"{key}.link", link_names),
                 limits, **doc.joint_terms(spec, key))
