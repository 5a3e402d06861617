"""Load a :class:`codegen.robot.Robot` from a URDF file: the serial chain root → tip.

Parsed with the standard library's :mod:`xml.etree.ElementTree`; only ``<link>`` and
``<joint>`` elements are read (visuals, collisions, materials, transmissions and
Gazebo tags are ignored). Every error is a :class:`URDFError` (a
:class:`~codegen.robot_toml.RobotSpecError`) whose message names the file, the
joint or link, and the fix.

How the URDF tree becomes a POE chain (home configuration q = 0):

- Joints ``revolute``, ``continuous`` (revolute without limits) and ``prismatic``
  move; ``fixed`` joints, and joints named in ``lock`` (held at 0, as
  ``pin.buildReducedModel`` does), are rigid. Each moving link and every link hanging
  from it through rigid joints form one rigid body: their inertias are combined
  (masses added, combined COM, each inertia rotated into the moving link's frame
  and shifted to the combined COM by the parallel-axis theorem). A link without
  ``<inertial>`` that is rigidly attached is massless; the moving link itself must
  have one, and the body's total mass must be positive.
- The chain is the path of moving joints from the root link to ``tip`` (default:
  the one leaf body). Subtrees entered through a moving joint off that path are
  dropped with a :class:`URDFWarning`; their inertia does not count. ``floating``
  and ``planar`` joints, ``<mimic>`` on the chain, closed loops (a link with two
  parents) are errors.
- Joint i: axis (normalized; zero is an error) and point = the joint frame's
  origin, in the base (root link) frame at home. Link i: COM frame at the
  combined COM with the orientation of the moving link's URDF frame, inertia about
  the COM in that frame. The tool frame is the ``tip`` link's frame at home.
- Rotations from ``rpy``: URDF's fixed-axis convention R = Rz(yaw) Ry(pitch) Rx(roll).
  Angles within ``angle_tolerance`` (default 1e-9 rad) of a multiple of π/2 are
  taken as exact (URDFs often write π/2 as ``1.57079632679``), and matrix entries
  within 1e-15 of 0 or ±1 are snapped, so the derivation keeps exact zeros.
  Numbers become SymPy numbers through :func:`codegen.expressions.number`.
- Gravity is [0, 0, -g] with g = 9.81 m/s² a runtime parameter.
"""

from __future__ import annotations

import math
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from codegen.expressions import number
from codegen.robot import Joint, Link, Matrix, Parameter, Robot
from codegen.robot_toml import TOLERANCE, RobotSpecError

SNAP = 1e-15
ANGLE_TOLERANCE = 1e-9
MOVING = ("revolute", "continuous", "prismatic")
UNSUPPORTED = ("floating", "planar")
_ROBOT_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")


class URDFError(RobotSpecError):
    """A URDF file cannot be turned into a serial robot; the message names the element."""


class URDFWarning(UserWarning):
    """Part of a URDF tree was dropped (off the root → tip chain)."""


@dataclass(frozen=True)
class ShippedURDF:
    """A shipped robot described by a URDF file in ``codegen/robots/``."""

    file: str
    tip: str | None = None
    lock: tuple[str, ...] = ()
    description: str = ""


#: Robots shipped as URDF (stripped copies of example-robot-data's files, see their headers).
SHIPPED_URDF = {
    "panda": ShippedURDF(
        "panda.urdf",
        tip="panda_hand_tcp",
        lock=("panda_finger_joint1", "panda_finger_joint2"),
        description="Franka Emika Panda, 7 arm joints, fingers locked closed "
                    "(example-robot-data 6.0 panda.urdf)",
    ),
    "ur5": ShippedURDF(
        "ur5.urdf",
        tip="tool0",
        description="Universal Robots UR5, 6-DOF (example-robot-data 6.0 ur5_robot.urdf)",
    ),
}


# --------------------------------------------------------------------------- parsing
@dataclass
class _Inertial:
    mass: float
    xyz: np.ndarray
    rotation: np.ndarray
    inertia: np.ndarray


@dataclass
class _Link:
    name: str
    inertial: _Inertial | None


@dataclass
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    rotation: np.ndarray
    xyz: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float] | None
    mimic: bool

    @property
    def transform(self) -> np.ndarray:
        return _pose(self.rotation, self.xyz)


@dataclass
class _Tree:
    source: str
    name: str
    links: dict[str, _Link]
    joints: dict[str, _Joint]
    parent: dict[str, _Joint] = field(default_factory=dict)
    children: dict[str, list[_Joint]] = field(default_factory=dict)


def snap(values: np.ndarray, tolerance: float = SNAP) -> np.ndarray:
    """``values`` with entries within ``tolerance`` of 0 or ±1 set exactly to 0 or ±1."""
    out = np.array(values, dtype=float)
    out[np.abs(out) < tolerance] = 0.0
    for one in (1.0, -1.0):
        out[np.abs(out - one) < tolerance] = one
    return out


def _cos_sin(angle: float, tolerance: float) -> tuple[float, float]:
    quarter = round(angle / (math.pi / 2))
    if abs(angle - quarter * math.pi / 2) <= tolerance:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[quarter % 4]
    return math.cos(angle), math.sin(angle)


def rpy_matrix(rpy: Sequence[float], angle_tolerance: float = ANGLE_TOLERANCE) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll), with exact entries at multiples of π/2."""
    (cr, sr), (cp, sp_), (cy, sy) = (_cos_sin(a, angle_tolerance) for a in rpy)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp_], [0.0, 1.0, 0.0], [-sp_, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return snap(rz @ ry @ rx)


def _pose(rotation: np.ndarray, xyz: np.ndarray) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = rotation, xyz
    return g


class _Parser:
    def __init__(self, source: str, angle_tolerance: float):
        self.source = source
        self.angle_tolerance = angle_tolerance

    def error(self, where: str, message: str) -> URDFError:
        return URDFError(f"{self.source}: {where}: {message}")

    def floats(self, element: ET.Element | None, attribute: str, where: str, count: int,
               default: Sequence[float]) -> np.ndarray:
        if element is None or element.get(attribute) is None:
            return np.array(default, dtype=float)
        text = element.get(attribute, "")
        try:
            values = [float(v) for v in text.split()]
        except ValueError:
            raise self.error(where, f"{attribute}={text!r} is not {count} numbers") from None
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise self.error(where, f"{attribute}={text!r}: expected {count} finite numbers")
        return np.array(values)

    def scalar(self, element: ET.Element, attribute: str, where: str,
               default: float | None = None) -> float:
        if element.get(attribute) is None:
            if default is None:
                raise self.error(where, f"missing attribute {attribute}; add it")
            return default
        return float(self.floats(element, attribute, where, 1, ())[0])

    def origin(self, parent: ET.Element, where: str) -> tuple[np.ndarray, np.ndarray]:
        element = parent.find("origin")
        xyz = self.floats(element, "xyz", f"{where} <origin>", 3, (0, 0, 0))
        rpy = self.floats(element, "rpy", f"{where} <origin>", 3, (0, 0, 0))
        return rpy_matrix(rpy, self.angle_tolerance), snap(xyz)

    def name(self, element: ET.Element, kind: str, index: int) -> str:
        name = element.get("name")
        if not name:
            raise self.error(f"{kind} #{index + 1}", f"<{kind}> without a name attribute")
        return name

    def tree(self, text: str) -> _Tree:
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise URDFError(f"{self.source}: invalid XML: {exc}") from None
        if root.tag != "robot":
            raise self.error("root element", f"expected <robot>, got <{root.tag}>")
        links: dict[str, _Link] = {}
        for i, element in enumerate(root.findall("link")):
            name = self.name(element, "link", i)
            if name in links:
                raise self.error(f"link {name!r}", "defined twice; link names must be unique")
            links[name] = _Link(name, self.inertial(element, f"link {name!r}"))
        if not links:
            raise self.error("robot", "no <link> elements")
        joints: dict[str, _Joint] = {}
        for i, element in enumerate(root.findall("joint")):
            name = self.name(element, "joint", i)
            if name in joints:
                raise self.error(f"joint {name!r}", "defined twice; joint names must be unique")
            joints[name] = self.joint(element, name, links)
        tree = _Tree(self.source, root.get("name", ""), links, joints)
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

    def inertial(self, link: ET.Element, where: str) -> _Inertial | None:
        element = link.find("inertial")
        if element is None:
            return None
        where = f"{where} <inertial>"
        mass_element = element.find("mass")
        if mass_element is None:
            raise self.error(where, "missing <mass value=...>; add it")
        mass = self.scalar(mass_element, "value", f"{where} <mass>")
        if mass < 0:
            raise self.error(f"{where} <mass>", f"mass {mass:g} is negative; give a mass ≥ 0")
        rotation, xyz = self.origin(element, where)
        tensor = element.find("inertia")
        if tensor is None:
            raise self.error(where, "missing <inertia ixx=... iyy=... izz=...>; add it")
        value = {k: self.scalar(tensor, k, f"{where} <inertia>", 0.0)
                 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        inertia = np.array([[value["ixx"], value["ixy"], value["ixz"]],
                            [value["ixy"], value["iyy"], value["iyz"]],
                            [value["ixz"], value["iyz"], value["izz"]]])
        return _Inertial(mass, xyz, rotation, inertia)

    def joint(self, element: ET.Element, name: str, links: dict[str, _Link]) -> _Joint:
        where = f"joint {name!r}"
        kind = element.get("type")
        if kind not in (*MOVING, "fixed", *UNSUPPORTED):
            raise self.error(where, f"type {kind!r} is not a URDF joint type")
        ends = []
        for tag in ("parent", "child"):
            end = element.find(tag)
            link = end.get("link") if end is not None else None
            if not link:
                raise self.error(where, f"missing <{tag} link=...>; add it")
            if link not in links:
                raise self.error(where, f"{tag} link {link!r} is not defined; add <link "
                                        f"name={link!r}> or fix the name")
            ends.append(link)
        if ends[0] == ends[1]:
            raise self.error(where, f"link {ends[0]!r} is both parent and child")
        rotation, xyz = self.origin(element, where)
        axis = self.floats(element.find("axis"), "xyz", f"{where} <axis>", 3, (1, 0, 0))
        limits = None
        limit = element.find("limit")
        if kind in ("revolute", "prismatic") and limit is not None:
            lower = self.scalar(limit, "lower", f"{where} <limit>", 0.0)
            upper = self.scalar(limit, "upper", f"{where} <limit>", 0.0)
            limits = (lower, upper) if lower < upper else None
        return _Joint(name, kind, ends[0], ends[1], rotation, xyz, axis, limits,
                      element.find("mimic") is not None)


# --------------------------------------------------------------------------- the chain
class _Builder:
    def __init__(self, tree: _Tree, lock: Iterable[str]):
        self.tree = tree
        self.lock = set(lock)
        unknown = sorted(self.lock - tree.joints.keys())
        if unknown:
            raise self.error(f"joint {unknown[0]!r}", "cannot be locked: no such joint; "
                             f"joints: {', '.join(sorted(tree.joints))}")

    def error(self, where: str, message: str) -> URDFError:
        return URDFError(f"{self.tree.source}: {where}: {message}")

    def rigid(self, joint: _Joint) -> bool:
        return joint.type == "fixed" or joint.name in self.lock

    def root(self) -> str:
        roots = [n for n in self.tree.links if n not in self.tree.parent]
        if len(roots) != 1:
            if not roots:
                raise self.error("robot", "no root link (every link has a parent): the joints "
                                          "form a closed loop")
            raise self.error("robot", f"several root links {', '.join(roots)}: a robot is one "
                                      "tree; connect them with joints")
        root = roots[0]
        reached, stack = {root}, [root]
        while stack:
            for joint in self.tree.children.get(stack.pop(), []):
                reached.add(joint.child)
                stack.append(joint.child)
        loose = sorted(self.tree.links.keys() - reached)
        if loose:
            raise self.error(f"link {loose[0]!r}", "is not connected to the root link "
                                                   f"{root!r} (the joints form a closed loop)")
        return root

    def body_of(self, link: str) -> str:
        """The moving link (or the root) that ``link`` is rigidly attached to."""
        while link in self.tree.parent and self.rigid(self.tree.parent[link]):
            link = self.tree.parent[link].parent
        return link

    def rigid_members(self, body: str) -> list[tuple[str, np.ndarray]]:
        """The links rigidly attached to ``body`` (itself first), with poses in its frame."""
        members, stack = [], [(body, np.eye(4))]
        while stack:
            link, pose = stack.pop()
            members.append((link, pose))
            for joint in sorted(self.tree.children.get(link, []), key=lambda j: j.name,
                                reverse=True):
                if self.rigid(joint):
                    stack.append((joint.child, _snap_pose(pose @ joint.transform)))
        return members

    def leaf_bodies(self, root: str) -> list[str]:
        bodies = {self.body_of(n) for n in self.tree.links}
        moving_parents = {self.body_of(j.parent) for j in self.tree.joints.values()
                          if not self.rigid(j)}
        return sorted(b for b in bodies if b not in moving_parents and b != root)

    def chain(self, tip: str | None) -> tuple[list[_Joint], str]:
        root = self.root()
        if tip is None:
            leaves = self.leaf_bodies(root)
            if len(leaves) != 1:
                found = ", ".join(leaves) or "none"
                raise self.error("tip", f"the tree has {len(leaves)} leaf bodies ({found}); "
                                        "choose the chain's end with tip=<link> (--tip LINK)")
            tip = leaves[0]
        if tip not in self.tree.links:
            raise self.error(f"tip {tip!r}", "is not a link of the tree; links: "
                                             f"{', '.join(sorted(self.tree.links))}")
        path, link = [], tip
        while link in self.tree.parent:
            joint = self.tree.parent[link]
            if not self.rigid(joint):
                path.append(joint)
            link = joint.parent
        path.reverse()
        if not path:
            raise self.error(f"tip {tip!r}", f"no moving joint between the root {root!r} and "
                                             "the tip; choose another tip")
        for joint in path:
            where = f"joint {joint.name!r}"
            if joint.type in UNSUPPORTED:
                raise self.error(where, f"{joint.type} joints are not supported (one degree of "
                                        "freedom per joint); lock it or make it fixed")
            if joint.mimic:
                raise self.error(where, "<mimic> joints are not supported; remove the mimic "
                                        "tag or lock the joint")
        self.warn_dropped(path)
        return path, tip

    def warn_dropped(self, path: list[_Joint]) -> None:
        kept = {self.body_of(path[0].parent)} | {j.child for j in path}
        on_path = {j.name for j in path}
        dropped = sorted(j.name for j in self.tree.joints.values()
                         if not self.rigid(j) and j.name not in on_path
                         and self.body_of(j.parent) in kept)
        if dropped:
            warnings.warn(
                f"{self.tree.source}: dropped the subtrees of joints {', '.join(dropped)} "
                "(off the chain root → tip); their inertia does not count. Lock them to keep "
                "their mass.", URDFWarning, stacklevel=4)


def _snap_pose(g: np.ndarray) -> np.ndarray:
    out = g.copy()
    out[:3, :3] = snap(g[:3, :3])
    out[:3, 3] = snap(g[:3, 3])
    return out


def _combine(builder: _Builder, body: str, joint: str) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of a moving link and its rigid attachments,
    all in the moving link's frame."""
    tree = builder.tree
    where = f"link {body!r} (moved by joint {joint!r})"
    if tree.links[body].inertial is None:
        raise builder.error(where, "has no <inertial>; give its mass and inertia")
    parts = []
    for name, pose in builder.rigid_members(body):
        inertial = tree.links[name].inertial
        if inertial is None or inertial.mass == 0:
            continue
        rotation = snap(pose[:3, :3] @ inertial.rotation)
        com = snap(pose[:3, :3] @ inertial.xyz + pose[:3, 3])
        parts.append((inertial.mass, com, rotation @ inertial.inertia @ rotation.T))
    if not parts:
        members = [n for n, _ in builder.rigid_members(body)]
        raise builder.error(where, f"has total mass 0 (with its rigidly attached links "
                                   f"{', '.join(members)}); a moving link needs a positive mass")
    if len(parts) == 1:
        mass, com, inertia = parts[0]
    else:
        mass = sum(m for m, _, _ in parts)
        com = sum(m * c for m, c, _ in parts) / mass
        inertia = np.zeros((3, 3))
        for m, c, tensor in parts:
            d = c - com
            inertia += tensor + m * (d @ d * np.eye(3) - np.outer(d, d))
    inertia = (inertia + inertia.T) / 2
    scale = max(np.abs(inertia).max(), 1e-300)
    inertia[np.abs(inertia) < SNAP * scale] = 0.0
    _check_inertia(builder, where, inertia)
    return mass, snap(com), inertia


def _check_inertia(builder: _Builder, where: str, inertia: np.ndarray) -> None:
    moments = np.linalg.eigvalsh(inertia)
    scale = max(np.abs(inertia).max(), 1e-300)
    if moments[0] <= 0:
        raise builder.error(where, f"inertia about the COM is not positive definite (principal "
                                   f"moments {moments}); fix <inertia>")
    if moments[2] > moments[0] + moments[1] + TOLERANCE * scale:
        raise builder.error(where, f"inertia violates the triangle inequality (principal "
                                   f"moments {moments}); no rigid body has it; fix <inertia>")


def _matrix(values: np.ndarray) -> Matrix:
    return Matrix(values.shape[0], values.shape[1] if values.ndim > 1 else 1,
                  [number(float(v)) for v in values.ravel()])


def _robot_name(tree: _Tree, name: str | None) -> str:
    if name is None:
        name = re.sub(r"[^a-z0-9_]", "_", tree.name.lower())
        if not _ROBOT_NAME.match(name):
            raise URDFError(f"{tree.source}: robot name {tree.name!r} does not make a valid "
                            "robot name; pass name=<[a-z][a-z0-9_]*> (--name NAME)")
    elif not _ROBOT_NAME.match(name):
        raise URDFError(f"{tree.source}: name {name!r} is not a valid robot name; use "
                        "[a-z][a-z0-9_]*")
    return name


def robot_from_urdf(
    text: str,
    source: str = "<urdf>",
    *,
    tip: str | None = None,
    name: str | None = None,
    lock: Iterable[str] = (),
    description: str = "",
    angle_tolerance: float = ANGLE_TOLERANCE,
) -> Robot:
    """The serial chain root → ``tip`` of a URDF document (see the module docstring).

    Parameters
    ----------
    text
        The URDF XML.
    source
        File name for error messages and :attr:`Robot.source`.
    tip
        The chain's last link (also the tool frame); default: the one leaf body.
    name
        The robot's name; default: the URDF ``<robot name>``, lower-cased.
    lock
        Moving joints to hold at 0 and treat as fixed (their links' inertia counts).
    angle_tolerance
        ``rpy`` angles this close to a multiple of π/2 are taken as exact (0 disables).
    """
    tree = _Parser(source, angle_tolerance).tree(text)
    builder = _Builder(tree, lock)
    path, tip = builder.chain(tip)
    robot_name = _robot_name(tree, name)
    homes: dict[str, np.ndarray] = {}
    base_body = builder.body_of(path[0].parent)
    for link, pose in builder.rigid_members(base_body):
        homes[link] = pose
    joints = []
    for joint in path:
        home = _snap_pose(homes[joint.parent] @ joint.transform)
        for link, pose in builder.rigid_members(joint.child):
            homes[link] = _snap_pose(home @ pose)
        norm = float(np.linalg.norm(joint.axis))
        if norm < 1e-12:
            raise builder.error(f"joint {joint.name!r} <axis>", "is zero; give a direction")
        axis = snap(home[:3, :3] @ (joint.axis / norm))
        mass, com, inertia = _combine(builder, joint.child, joint.name)
        link = Link(
            name=joint.child,
            mass=number(mass),
            com=_matrix(snap(home[:3, :3] @ com + home[:3, 3])),
            rotation=_matrix(home[:3, :3]),
            inertia=_matrix(inertia),
        )
        revolute = joint.type != "prismatic"
        joints.append(Joint(
            name=joint.name,
            type="revolute" if revolute else "prismatic",
            axis=_matrix(axis),
            point=_matrix(home[:3, 3]) if revolute else None,
            link=link,
            limits=joint.limits,
        ))
    g = Parameter("g", 9.81, runtime=True, unit="m/s^2", doc="gravitational acceleration "
                                                                 "magnitude")
    return Robot(
        name=robot_name,
        joints=tuple(joints),
        gravity=Matrix([0, 0, -g.symbol]),
        parameters=(g,),
        tool=_matrix(homes[tip]),
        description=description or f"{tree.name} from URDF, chain to {tip}",
        source=source,
    )


def load_urdf(path: str | Path, **options) -> Robot:
    """Load the chain of a URDF file; ``options`` as in :func:`robot_from_urdf`."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise URDFError(f"{path}: file not found") from None
    return robot_from_urdf(text, str(path), **options)


def strip_urdf(text: str, origin: str = "") -> str:
    """The dynamics of a URDF document only: its ``<link>`` (name, ``<inertial>``) and
    ``<joint>`` elements, without visuals, collisions, meshes, materials or plugins.

    ``origin`` (e.g. the upstream file and its sha256) goes into a leading comment.
    The shipped ``codegen/robots/*.urdf`` files are made by this function.
    """
    robot = ET.fromstring(text)
    kept = ET.Element("robot", dict(robot.attrib))
    for element in robot:
        if element.tag == "link":
            link = ET.SubElement(kept, "link", dict(element.attrib))
            link.extend(element.findall("inertial"))
        elif element.tag == "joint":
            kept.append(element)
    ET.indent(kept, space="  ")
    header = f"<!-- {origin.replace('--', '- -')} -->\n" if origin else ""
    body = ET.tostring(kept, encoding="unicode")
    return f'<?xml version="1.0" encoding="utf-8"?>\n{header}{body}\n'


def shipped_urdf_path(name: str) -> Path:
    from importlib import resources

    return Path(str(resources.files("codegen") / "robots" / SHIPPED_URDF[name].file))


def shipped_options(path: str | Path) -> dict:
    """The options of :func:`robot_from_urdf` a shipped URDF file is loaded with
    (``{}`` for any other file)."""
    path = Path(path).resolve()
    for name, spec in SHIPPED_URDF.items():
        if shipped_urdf_path(name).resolve() == path:
            return {"tip": spec.tip, "name": name, "lock": spec.lock,
                    "description": spec.description}
    return {}


def load_shipped_urdf(name: str) -> Robot:
    """A robot of :data:`SHIPPED_URDF` by name."""
    path = shipped_urdf_path(name)
    return load_urdf(path, **shipped_options(path))
