"""Denavit-Hartenberg tables → the POE description of :mod:`codegen.robot`.

A DH robot is a TOML file like the POE format (docs/guide/describing-a-robot.md) with
``convention = "standard"`` or ``"modified"`` and, per joint, the DH row instead of
an axis and a point::

    [[joints]]
    name = "joint1"
    type = "revolute"          # or "prismatic"
    a = 0                      # link length [m]
    alpha = "pi/2"             # link twist [rad]
    d = 0                      # link offset [m]; the offset of qᵢ if prismatic
    theta = 0                  # joint angle offset [rad], optional (default 0)
    limits = [-2.8, 2.8]       # optional, documentation only
    friction = { viscous = 0.1, coulomb = 0.2 }   # optional, as in the POE format
    armature = 0.05            # optional (or rotor_inertia = ..., gear_ratio = ...)

    [joints.link]
    name = "link1"
    mass = 1.0
    com = [0, 0, 0]            # COM in DH link frame i
    inertia = [[...]]          # about the COM, in DH link frame i (or in `rotation`)
    rotation = [[...]]         # optional: COM-frame axes in DH frame i (default identity)

The joint variable adds to θᵢ (revolute) or dᵢ (prismatic); q = 0 is the home
configuration of the POE description.

- ``standard`` (Denavit-Hartenberg; Spong, Corke's ``DHLink``):
  ⁱ⁻¹Tᵢ = Rz(θᵢ) Tz(dᵢ) Tx(aᵢ) Rx(αᵢ); joint i moves about/along z of frame i-1.
- ``modified`` (Craig; Corke's ``RevoluteMDH``): ⁱ⁻¹Tᵢ = Rx(αᵢ₋₁) Tx(aᵢ₋₁) Rz(θᵢ) Tz(dᵢ);
  row i holds Craig's αᵢ₋₁, aᵢ₋₁, θᵢ, dᵢ; joint i moves about/along z of frame i.

Conversion: ⁰Tᵢ(0) = ⁰T₁(0)⋯ⁱ⁻¹Tᵢ(0). Joint i's axis is the z-axis of its DH frame
at home, its point that frame's origin (base frame = DH frame 0). Link i's COM frame
is DH frame i (times ``rotation``) moved to the COM, so the inertia is used as given.
An optional ``[tool]`` (position, rotation) is expressed in the last DH frame; the
tool frame is ⁰Tₙ(0) times it; a ``[[frame]]`` row's offset is expressed in its link's
DH frame i (:mod:`codegen.loaders.frames`). Computed with SymPy, exactly: ``alpha = "pi/2"``
gives exact zeros; numbers within 1e-15 of 0 or ±1 are snapped.

An optional ``[base]`` table with ``type = "floating"`` and a ``[base.link]`` table makes
the base float, as in the POE format (:mod:`codegen.loaders.poe_toml`); that link is
given in the base frame (DH frame 0).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import sympy as sp

from codegen import validation as v
from codegen.loaders.frames import attach, frame_rows
from codegen.loaders.toml_document import JOINT_TERM_KEYS, Document, read_toml
from codegen.robot import Joint, Link, Matrix, Robot

CONVENTIONS = ("standard", "modified")


def is_dh(data: Mapping[str, Any]) -> bool:
    """Whether a parsed TOML document is a DH description (it has ``convention``)."""
    return "convention" in data


def load_dh(path: str | Path) -> Robot:
    """Load a DH robot description from a TOML file."""
    path = Path(path)
    return robot_from_dh_dict(read_toml(path), str(path))


def robot_from_dh_dict(data: Mapping[str, Any], source: str = "<dict>") -> Robot:
    """Build a robot from a parsed DH document (see the module docstring)."""
    doc = Document(source)
    spec = doc.table(data, "", {"name", "gravity", "joints", "convention"},
                     {"description", "parameters", "tool", "frame", "codegen", "base"})
    name, description = doc.header(spec)
    convention = spec["convention"]
    if convention not in CONVENTIONS:
        raise doc.error("convention", f"{v.quote(convention)} is not 'standard' or 'modified' "
                                      "(Craig)")
    parameters = doc.parameters(spec.get("parameters", {}))
    frame = Matrix(sp.eye(4))  # DH frame i-1 at home, in the base frame
    joints = []
    joint_names: set[str] = set()
    link_names: set[str] = set()
    base = doc.base(spec["base"], link_names) if "base" in spec else None
    dh_frames: dict[str, tuple[int, Matrix]] = {}   # link name -> (index, its DH frame)
    for i, row in enumerate(doc.rows(spec["joints"])):
        key = f"joints[{i}]"
        row = doc.table(row, key, {"name", "type", "a", "alpha", "d", "link"},
                        {"theta", "limits", *JOINT_TERM_KEYS})
        joint_name, kind = doc.joint_header(row, key, joint_names)
        a, alpha, d = (doc.scalar(row[k], f"{key}.{k}", KINDS[k])[0] for k in ("a", "alpha", "d"))
        theta = doc.scalar(row.get("theta", 0), f"{key}.theta", "angle")[0]
        child = Matrix((frame * dh_transform(convention, a, alpha, d, theta)).applyfunc(_clean))
        moving = frame if convention == "standard" else child
        axis = Matrix(moving[:3, 2])
        point = Matrix(moving[:3, 3]) if kind.has_point else None
        link = _dh_link(doc, row["link"], f"{key}.link", child, link_names)
        joints.append(Joint(joint_name, kind.name, axis, point, link,
                            doc.limits(row.get("limits"), f"{key}.limits"),
                            **doc.joint_terms(row, key)))
        dh_frames[link.name] = (i, child)
        frame = child
    tool = frame * doc.tool(spec["tool"]) if "tool" in spec else frame
    return Robot(
        name=name,
        joints=tuple(joints),
        gravity=doc.gravity(spec["gravity"]),
        parameters=parameters,
        tool=Matrix(tool.applyfunc(_clean)),
        description=description,
        source=source,
        frames=attach(doc.source, frame_rows(doc, spec["frame"]), dh_frames)
        if "frame" in spec else (),
        base=base,
    )


KINDS = {"a": "length", "alpha": "angle", "d": "length"}


def _clean(expr: sp.Expr) -> sp.Expr:
    expr = sp.expand(expr)
    if expr.is_Number:
        for exact in (0, 1, -1):
            if abs(float(expr) - exact) < v.SNAP:
                return sp.Integer(exact)
    return expr


def _rot_z(angle: sp.Expr) -> Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])


def _rot_x(angle: sp.Expr) -> Matrix:
    c, s = sp.cos(angle), sp.sin(angle)
    return Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _translate(x: sp.Expr, y: sp.Expr, z: sp.Expr) -> Matrix:
    return Matrix([[1, 0, 0, x], [0, 1, 0, y], [0, 0, 1, z], [0, 0, 0, 1]])


def dh_transform(convention: str, a: sp.Expr, alpha: sp.Expr, d: sp.Expr,
                 theta: sp.Expr) -> Matrix:
    """ⁱ⁻¹Tᵢ of one DH row (``a``, ``alpha`` are aᵢ₋₁, αᵢ₋₁ in the modified convention)."""
    if convention == "standard":
        product = _rot_z(theta) * _translate(0, 0, d) * _translate(a, 0, 0) * _rot_x(alpha)
    else:
        product = _rot_x(alpha) * _translate(a, 0, 0) * _rot_z(theta) * _translate(0, 0, d)
    return Matrix(product.applyfunc(_clean))


def _dh_link(doc: Document, data: Any, key: str, frame: Matrix, seen: set[str]) -> Link:
    """A link given in its DH frame, moved to the base frame at home by ``frame``."""
    link = doc.link(data, key, seen)
    rotation = frame[:3, :3]
    return replace(
        link,
        com=Matrix((frame[:3, 3] + rotation * link.com).applyfunc(_clean)),
        rotation=Matrix((rotation * link.rotation).applyfunc(_clean)),
    )
