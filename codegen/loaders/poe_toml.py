"""Load a :class:`codegen.robot.Robot` from a POE TOML description (the format:
docs/guide/describing-a-robot.md).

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

from codegen.loaders.frames import attach, frame_rows
from codegen.loaders.toml_document import JOINT_TERM_KEYS, Document, read_toml
from codegen.robot import Joint, Robot

Matrix = sp.ImmutableMatrix


def load_poe(path: str | Path) -> Robot:
    """Load a POE robot description from a TOML file."""
    path = Path(path)
    return robot_from_dict(read_toml(path), str(path))


def robot_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Robot:
    """Build a robot from an already parsed TOML document (used by tests and importers)."""
    doc = Document(source)
    spec = doc.table(data, "", {"name", "gravity", "joints"}, {"description", "parameters",
                                                               "tool", "frame", "codegen"})
    name, description = doc.header(spec)
    parameters = doc.parameters(spec.get("parameters", {}))
    joint_names: set[str] = set()
    link_names: set[str] = set()
    joints = tuple(_joint(doc, row, f"joints[{i}]", joint_names, link_names)
                   for i, row in enumerate(doc.rows(spec["joints"])))
    # [[frame]] poses are given in the base frame at home, as [tool] is
    links = {j.link.name: (i, Matrix(sp.eye(4))) for i, j in enumerate(joints)}
    frames = attach(doc.source, frame_rows(doc, spec["frame"]), links) \
        if "frame" in spec else ()
    return Robot(
        name=name,
        joints=joints,
        gravity=doc.gravity(spec["gravity"]),
        parameters=parameters,
        tool=doc.tool(spec["tool"]) if "tool" in spec else None,
        description=description,
        source=source,
        frames=frames,
    )


def _joint(doc: Document, data: Any, key: str, joint_names: set[str],
           link_names: set[str]) -> Joint:
    spec = doc.table(data, key, {"name", "type", "axis", "link"},
                     {"point", "limits", *JOINT_TERM_KEYS})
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
