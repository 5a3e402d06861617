"""Parse a URDF document into its links and joints (numbers checked, nothing combined yet).

Parsed with the standard library's incremental :class:`xml.etree.ElementTree.XMLPullParser`
from bytes, so the XML declaration's encoding is honoured (a Latin-1 URDF that says so
loads); documents with a DTD or entities are refused, and parsing stops after
:data:`MAX_ELEMENTS` links or joints, so a huge file fails fast with bounded memory.
Only ``<link>`` and ``<joint>`` elements are read. Every error is a :class:`URDFError`
naming the file and the element (``joint 'j2' <axis>``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from codegen import portable
from codegen import validation as v
from codegen.joints import urdf_limited, urdf_types

#: Every joint type of the URDF specification.
URDF_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
#: The types imported as a moving joint (a kind of :mod:`codegen.joints`), and the others.
MOVING = urdf_types()
UNSUPPORTED = tuple(t for t in URDF_TYPES if t not in MOVING and t != "fixed")
#: The moving types whose ``<limit>`` bounds the range.
LIMITED = urdf_limited()
MAX_ELEMENTS = 2_000  # links and joints together
_CHUNK = 1 << 16


class URDFError(v.RobotSpecError):
    """A URDF file cannot be turned into a robot; the message names the element."""


@dataclass
class Inertial:
    mass: float
    xyz: np.ndarray
    rotation: np.ndarray
    inertia: np.ndarray


@dataclass
class UrdfLink:
    name: str
    inertial: Inertial | None


@dataclass
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    rotation: np.ndarray
    xyz: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float] | None
    mimic: bool
    damping: float = 0.0    # <dynamics damping>: viscous coefficient
    friction: float = 0.0   # <dynamics friction>: Coulomb coefficient
    velocity: float | None = None   # <limit velocity>: |qd| bound (None: none or <= 0)

    @property
    def transform(self) -> np.ndarray:
        return pose(self.rotation, self.xyz)


@dataclass
class Tree:
    source: str
    name: str
    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]
    parent: dict[str, UrdfJoint] = field(default_factory=dict)
    children: dict[str, list[UrdfJoint]] = field(default_factory=dict)


def rpy_matrix(rpy: Sequence[float], angle_tolerance: float = v.ANGLE_TOLERANCE) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll), with exact entries at multiples of π/2."""
    (cr, sr), (cp, sp_), (cy, sy) = (v.cos_sin(a, angle_tolerance) for a in rpy)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp_], [0.0, 1.0, 0.0], [-sp_, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return v.snap(portable.chain(rz, ry, rx))


def pose(rotation: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = rotation, xyz
    return g


def parse_xml(data: bytes | str, source: str) -> ET.Element:
    """The root element of a URDF document, read incrementally (see the module docstring)."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    if b"<!DOCTYPE" in raw or b"<!ENTITY" in raw:
        raise URDFError(f"{source}: invalid XML: a DTD or entity declaration; URDF needs "
                        "neither, remove it")
    parser = ET.XMLPullParser(events=("start",))
    count, root = 0, None
    try:
        for offset in range(0, max(len(raw), 1), _CHUNK):
            parser.feed(raw[offset: offset + _CHUNK])
            for _, element in parser.read_events():
                root = element if root is None else root
                if element.tag in ("link", "joint"):
                    count += 1
                    if count > MAX_ELEMENTS:
                        raise URDFError(f"{source}: robot: more than {MAX_ELEMENTS} links and "
                                        "joints; a robot for code generation has far "
                                        "fewer, strip the file")
        parser.close()
        for _, element in parser.read_events():
            root = element if root is None else root
    except ET.ParseError as exc:
        raise URDFError(f"{source}: invalid XML: {exc}; is the file UTF-8, or does its XML "
                        "declaration name its encoding?") from None
    except (RecursionError, MemoryError):
        raise URDFError(f"{source}: invalid XML: nested too deeply or too large") from None
    if root is None:
        raise URDFError(f"{source}: invalid XML: no element; give a <robot> document")
    return root


class Parser:
    """Reads the ``<link>`` and ``<joint>`` elements of one document."""

    def __init__(self, source: str, angle_tolerance: float):
        self.source = source
        self.angle_tolerance = angle_tolerance

    def error(self, where: str, message: str) -> URDFError:
        return URDFError(f"{self.source}: {where}: {message}")

    def floats(self, element: ET.Element | None, attribute: str, where: str, count: int,
               default: Sequence[float], kind: str | None = "value") -> np.ndarray:
        if element is None or element.get(attribute) is None:
            return np.array(default, dtype=float)
        text = element.get(attribute, "")
        try:
            values = [float(x) for x in text.split()] if len(text) < 1000 else []
        except ValueError:
            raise self.error(where, f"{attribute}={v.quote(text)} is not {count} numbers; "
                                    "write decimal numbers") from None
        if len(values) != count or not all(math.isfinite(x) for x in values):
            raise self.error(where, f"{attribute}={v.quote(text)}: expected {count} finite "
                                    "numbers")
        if kind is None:
            return np.array(values)
        return v.check_numbers(self.source, f"{where} {attribute}", np.array(values), kind)

    def scalar(self, element: ET.Element, attribute: str, where: str,
               default: float | None = None, kind: str | None = "value") -> float:
        if element.get(attribute) is None:
            if default is None:
                raise self.error(where, f"missing attribute {attribute}; add it")
            return default
        return float(self.floats(element, attribute, where, 1, (), kind)[0])

    def origin(self, parent: ET.Element, where: str) -> tuple[np.ndarray, np.ndarray]:
        element = parent.find("origin")
        xyz = self.floats(element, "xyz", f"{where} <origin>", 3, (0, 0, 0), "length")
        rpy = self.floats(element, "rpy", f"{where} <origin>", 3, (0, 0, 0), "angle")
        return rpy_matrix(rpy, self.angle_tolerance), v.snap(xyz)

    def name(self, element: ET.Element, kind: str, index: int) -> str:
        name = element.get("name")
        if not name:
            raise self.error(f"{kind} #{index + 1}", f"<{kind}> without a name attribute")
        return v.check_text(self.source, f"{kind} #{index + 1} name", name,
                            limit=v.MAX_LABEL, multiline=False)

    def tree(self, data: bytes | str) -> Tree:
        root = parse_xml(data, self.source)
        if root.tag != "robot":
            raise self.error("root element", f"expected <robot>, got <{v.quote(root.tag)}>")
        robot_name = v.check_text(self.source, "robot name", root.get("name", ""),
                                  limit=v.MAX_LABEL, multiline=False)
        links: dict[str, UrdfLink] = {}
        for i, element in enumerate(root.findall("link")):
            name = self.name(element, "link", i)
            if name in links:
                raise self.error(f"link {name!r}", "defined twice; link names must be unique")
            links[name] = UrdfLink(name, self.inertial(element, f"link {name!r}"))
        if not links:
            raise self.error("robot", "no <link> elements")
        joints: dict[str, UrdfJoint] = {}
        for i, element in enumerate(root.findall("joint")):
            name = self.name(element, "joint", i)
            if name in joints:
                raise self.error(f"joint {name!r}", "defined twice; joint names must be unique")
            joints[name] = self.joint(element, name, links)
        tree = Tree(self.source, robot_name, links, joints)
        for joint in joints.values():
            if joint.child in tree.parent:
                other = tree.parent[joint.child].name
                raise self.error(
                    f"link {joint.child!r}",
                    f"has two parents (joints {other!r} and {joint.name!r}): closed kinematic "
                    "loops are not supported; remove one of the joints")
            tree.parent[joint.child] = joint
            tree.children.setdefault(joint.parent, []).append(joint)
        return tree

    def inertial(self, link: ET.Element, where: str) -> Inertial | None:
        element = link.find("inertial")
        if element is None:
            return None
        where = f"{where} <inertial>"
        mass_element = element.find("mass")
        if mass_element is None:
            raise self.error(where, "missing <mass value=...>; add it")
        mass = self.scalar(mass_element, "value", f"{where} <mass>", kind="mass")
        if mass < 0:
            raise self.error(f"{where} <mass>", f"mass {mass:g} is negative; give a mass ≥ 0")
        rotation, xyz = self.origin(element, where)
        tensor = element.find("inertia")
        if tensor is None:
            raise self.error(where, "missing <inertia ixx=... iyy=... izz=...>; add it")
        value = {k: self.scalar(tensor, k, f"{where} <inertia>", 0.0, "inertia")
                 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        inertia = np.array([[value["ixx"], value["ixy"], value["ixz"]],
                            [value["ixy"], value["iyy"], value["iyz"]],
                            [value["ixz"], value["iyz"], value["izz"]]])
        return Inertial(mass, xyz, rotation, inertia)

    def joint(self, element: ET.Element, name: str, links: dict[str, UrdfLink]) -> UrdfJoint:
        where = f"joint {name!r}"
        kind = element.get("type")
        if kind not in URDF_TYPES:
            raise self.error(where, f"type {v.quote(kind)} is not a URDF joint type (revolute, "
                                    "continuous, prismatic, fixed)")
        ends = []
        for tag in ("parent", "child"):
            end = element.find(tag)
            link = end.get("link") if end is not None else None
            if not link:
                raise self.error(where, f"missing <{tag} link=...>; add it")
            if link not in links:
                raise self.error(where, f"{tag} link {v.quote(link)} is not defined; add "
                                        f"<link name={v.quote(link)}> or fix the name")
            ends.append(link)
        if ends[0] == ends[1]:
            raise self.error(where, f"link {ends[0]!r} is both parent and child")
        rotation, xyz = self.origin(element, where)
        axis = self.floats(element.find("axis"), "xyz", f"{where} <axis>", 3, (1, 0, 0))
        limits = velocity = None
        limit = element.find("limit")
        if kind in LIMITED and limit is not None:
            lower = self.scalar(limit, "lower", f"{where} <limit>", 0.0, None)
            upper = self.scalar(limit, "upper", f"{where} <limit>", 0.0, None)
            bound = v.LIMITS["limit"]  # beyond it, as URDFs write "unlimited": no limits
            limits = (lower, upper) if -bound <= lower < upper <= bound else None
            speed = self.scalar(limit, "velocity", f"{where} <limit>", 0.0)
            velocity = speed if 0 < speed <= v.LIMITS["velocity"] else None   # else unlimited
        dynamics = element.find("dynamics")
        coefficients = [0.0, 0.0]
        if dynamics is not None:
            for i, attribute in enumerate(("damping", "friction")):
                value = self.scalar(dynamics, attribute, f"{where} <dynamics>", 0.0, "friction")
                v.check_nonnegative(self.source, f"{where} <dynamics> {attribute}", value,
                                    "friction", f"the {attribute} coefficient")
                coefficients[i] = value
        return UrdfJoint(name, kind, ends[0], ends[1], rotation, xyz, axis, limits,
                         element.find("mimic") is not None, *coefficients, velocity)
