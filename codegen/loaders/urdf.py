"""Load a :class:`codegen.robot.Robot` from a URDF file: the whole tree, or the chain to a tip.

Parsed by :mod:`codegen.loaders.urdf_xml` (standard library, incremental, bounded);
only ``<link>`` and ``<joint>`` elements are read (visuals, collisions, materials,
transmissions and Gazebo tags are ignored). Every error is a :class:`URDFError` (a
:class:`~codegen.validation.RobotSpecError`) whose message names the file, the joint or
link, and the fix; lists of names in errors are cut to a few.

How the URDF tree becomes a POE tree or chain (home configuration q = 0):

- Joints ``revolute``, ``continuous`` (revolute without limits) and ``prismatic``
  move; ``fixed`` joints, and joints named in ``lock`` (held at 0, as
  ``pin.buildReducedModel`` does), are rigid. Each moving link and every link hanging
  from it through rigid joints, on every branch, form one rigid body: their inertias
  are combined
  (masses added, combined COM, each inertia rotated into the moving link's frame
  and shifted to the combined COM by the parallel-axis theorem). A link without
  ``<inertial>`` is massless and an inertia may be singular (a point mass), as the URDF
  specification and Pinocchio's parser have it; a moving body of total mass 0 (the
  virtual links of a spherical joint written as three revolute ones) is kept with a
  :class:`URDFWarning` (M is singular unless a massive link moves with its joint).
- Without ``tip`` every moving joint is kept, in the depth-first order of Pinocchio's
  URDF parser (from the root link, the child joints of a link by name:
  :mod:`codegen.loaders.urdf_graph`), with :attr:`Robot.parents` λ (λ(i): the joint
  moving the body joint i is mounted on, −1 for the root's); a tree with one leaf body
  is the chain to it, ``parents`` empty, its tool frame that leaf's frame. With ``tip``
  the robot is the chain of moving joints from the root link to ``tip``: subtrees
  entered through a moving joint off that path are dropped with a :class:`URDFWarning`;
  their inertia does not count. ``planar`` joints, ``floating`` joints but the one
  below (a floating root joint), kept ``<mimic>`` joints, several roots, closed loops (a
  link with two parents, a cycle) and links not reached from the root are errors.
- Floating base (``floating=True``, ``--floating``; :attr:`Robot.base`, Pinocchio's
  free-flyer root joint, what ``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())``
  builds): the root link and every link rigidly attached to it (fixed or locked joints)
  form the base body, whose combined mass, COM and inertia (about the COM, root link
  axes) become the base link, given in the root link's frame, which is the base frame;
  the joints are those of the fixed base. A URDF whose root link is massless (no
  ``<inertial>``, or mass 0) or named ``world`` and whose one joint is a ``floating``
  joint to a child link is loaded floating (``floating`` None, the default, or True),
  that child the root: its frame is the base frame, the floating joint's ``<origin>``
  is dropped (the configuration's base pose is the child link's pose in the world);
  ``floating=False`` on such a file is an error. A floating robot whose base body and
  moving links are all massless is an error; a massless base is allowed (the joints'
  links carry mass). ``links`` may replace the base body's values too (by the root's
  name). The tool frame keeps moving with the joints; a frame on request may also be
  one of the base body's links (the root, or one fixed to it: an IMU, ``base_link``),
  a :class:`~codegen.robot.Frame` of link −1.
- Joint i: axis (normalized; zero is an error) and point = the joint frame's
  origin, in the base (root link) frame at home. Link i: COM frame at the
  combined COM with the orientation of the moving link's URDF frame, inertia about
  the COM in that frame. The tool frame is the ``tip`` link's frame at home (a tree
  without ``tip`` has none). A frame on request of a link rigidly attached to a moving
  link (through fixed or locked joints) moves with that link's joint.
- Rotations from ``rpy``: URDF's fixed-axis convention R = Rz(yaw) Ry(pitch) Rx(roll).
  Angles within ``angle_tolerance`` (default 1e-9 rad) of a multiple of π/2 are
  taken as exact (URDFs often write π/2 as ``1.57079632679``), and matrix entries
  within 1e-15 of 0 or ±1 are snapped, so the derivation keeps exact zeros.
  Numbers become SymPy numbers through :func:`codegen.expressions.number`.
- Joint limits are kept when lower < upper, both within ±1e4 (URDFs write
  "unlimited" as huge numbers or as lower = upper = 0); they document, never constrain.
- ``<dynamics damping friction>`` of a kept joint becomes its viscous and Coulomb
  friction coefficients (τ_f = damping q̇ + friction sgn(q̇)); with
  ``joint_dynamics=False`` they are ignored (the shipped panda.urdf's 0.003 is a
  simulator placeholder, not an identified value: see ``panda_friction.toml``).
- ``links`` replaces the mass, COM (in the link's URDF frame, as ``<inertial><origin>``)
  or inertia (about the COM, in the link's URDF frame axes) of a moving link's combined
  body by expressions, e.g. of runtime parameters (:class:`LinkValues`).
- Gravity is [0, 0, -g] with g = 9.81 m/s² a runtime parameter.
"""

from __future__ import annotations

import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp

from codegen import portable
from codegen import validation as v
from codegen.expressions import number
from codegen.joints import urdf_kind
from codegen.loaders.frames import FrameRequest, attach
from codegen.loaders.urdf_chain import ChainBuilder, URDFWarning, combined_body, snap_pose
from codegen.loaders.urdf_graph import root_link
from codegen.loaders.urdf_xml import (
    Parser,
    Tree,
    URDFError,
    UrdfJoint,
    rpy_matrix,
)
from codegen.robot import Joint, JointFriction, Link, Matrix, Parameter, Robot

__all__ = ["URDFError", "URDFWarning", "load_urdf", "robot_from_urdf", "rpy_matrix",
           "strip_urdf"]


@dataclass(frozen=True)
class LinkValues:
    """Values replacing those a moving link's body gets from the URDF (None: keep).

    ``com`` is in the link's URDF frame (as ``<inertial><origin xyz>``), ``inertia`` about
    the COM in that frame's axes; both 3×1 / 3×3 SymPy matrices.
    """

    mass: sp.Expr | None = None
    com: Matrix | None = None
    inertia: Matrix | None = None


def _matrix(values: np.ndarray) -> Matrix:
    return Matrix(values.shape[0], values.shape[1] if values.ndim > 1 else 1,
                  [number(float(v)) for v in values.ravel()])


def _robot_name(tree: Tree, name: str | None) -> str:
    if name is None:
        derived = re.sub(r"[^a-z0-9_]", "_", tree.name.lower())
        fix = "pass name=<[a-z][a-z0-9_]*> (--name NAME)"
        return v.check_robot_name(tree.source, f"robot name {v.quote(tree.name)}", derived, fix)
    return v.check_robot_name(tree.source, "name", name)


def _check_moves_mass(builder: ChainBuilder, kept, parents: tuple[int, ...],
                      moved: list[float]) -> None:
    """Every joint moves some mass: its body or one beyond it (else M has a zero row and
    column), an error; a massless body with mass beyond it is kept with one
    :class:`URDFWarning` (the virtual links of a three-axis shoulder)."""
    beyond = list(moved)
    for i in range(len(kept) - 1, -1, -1):   # depth-first order: children after parents
        if parents[i] >= 0:
            beyond[parents[i]] += beyond[i]
    for joint, own, total in zip(kept, moved, beyond, strict=True):
        where = f"link {joint.child!r} (moved by joint {joint.name!r})"
        if total == 0:
            raise builder.error(where, "has total mass 0 (no <inertial>, or mass 0), and so "
                                       "has everything it carries: the joint moves no mass "
                                       "(M is singular); give the link an <inertial> with a "
                                       "positive mass, or lock the joint")
        if own == 0:
            warnings.warn(f"{builder.tree.source}: {where} is massless (no <inertial>, or "
                          "mass 0): kept, as the URDF specification has it; the joint moves "
                          "the mass carried beyond it", URDFWarning, stacklevel=4)


def robot_from_urdf(
    text: str | bytes,
    source: str = "<urdf>",
    *,
    tip: str | None = None,
    name: str | None = None,
    lock: Iterable[str] = (),
    description: str = "",
    angle_tolerance: float = v.ANGLE_TOLERANCE,
    joint_dynamics: bool = True,
    links: Mapping[str, LinkValues] | None = None,
    frames: Iterable[FrameRequest] = (),
    floating: bool | None = None,
) -> Robot:
    """The tree of a URDF document, or its chain root → ``tip`` (see the module docstring).

    Parameters
    ----------
    text
        The URDF XML; bytes are decoded as their XML declaration says (default UTF-8).
    source
        File name for error messages and :attr:`Robot.source`.
    tip
        The chain's last link (also the tool frame); default: the whole tree (the chain to
        the one leaf body when there is one).
    name
        The robot's name; default: the URDF ``<robot name>``, lower-cased.
    lock
        Moving joints to hold at 0 and treat as fixed (their links' inertia counts).
    angle_tolerance
        ``rpy`` angles this close to a multiple of π/2 are taken as exact (0 disables).
    joint_dynamics
        Read ``<dynamics damping friction>`` as viscous and Coulomb friction.
    links
        Replacement values of moving links by link name (names not kept are ignored;
        :mod:`codegen.loaders.urdf_toml` checks them first).
    frames
        Frames on request (:mod:`codegen.loaders.frames`): each request's offset is in its
        link's URDF frame, which must move with a kept joint (or, on a floating base,
        belong to the base body).
    floating
        True: the root body is a floating base (:attr:`Robot.base`, see the module
        docstring); False: a fixed base; None (the default): floating exactly when the
        root link is a massless (or ``world``) link whose one joint is ``floating``.
    """
    try:
        return _robot(text, source, tip, name, lock, description, angle_tolerance,
                      joint_dynamics, links or {}, tuple(frames), floating)
    except URDFError:
        raise
    except v.RobotSpecError as exc:  # a shared check: the same message, the URDF type
        raise URDFError(str(exc)) from None


def _friction(joint: UrdfJoint) -> JointFriction | None:
    if joint.damping == 0 and joint.friction == 0:
        return None
    return JointFriction(number(joint.damping), number(joint.friction))


def _link(home: np.ndarray, name: str, mass: float, com: np.ndarray, inertia: np.ndarray,
          values: LinkValues | None) -> Link:
    """Link ``name`` at ``home`` (its URDF frame at home), with ``values`` replacing."""
    rotation = _matrix(home[:3, :3])
    values = values or LinkValues()
    com_base = _matrix(v.snap(portable.matmul(home[:3, :3], com) + home[:3, 3]))
    if values.com is not None:
        com_base = Matrix(rotation * values.com + _matrix(home[:3, 3]))
    return Link(
        name=name,
        mass=values.mass if values.mass is not None else number(mass),
        com=com_base,
        rotation=rotation,
        inertia=values.inertia if values.inertia is not None else _matrix(inertia),
    )


def _robot(text: str | bytes, source: str, tip: str | None, name: str | None,
           lock: Iterable[str], description: str, angle_tolerance: float,
           joint_dynamics: bool, links: Mapping[str, LinkValues],
           frames: tuple[FrameRequest, ...] = (), floating: bool | None = None) -> Robot:
    description = v.check_text(source, "description", description)
    tree = Parser(source, angle_tolerance).tree(text)
    rerooted = _without_floating_root(tree, lock)
    if rerooted is not None:
        if floating is False:
            joint = tree.children[root_link(tree)][0]
            raise URDFError(f"{source}: joint {joint.name!r}: is the floating joint of the "
                            f"massless root {joint.parent!r}: the base floats; load it with "
                            "floating=True (or the default), or make the joint fixed")
        tree, floating = rerooted, True
    builder = ChainBuilder(tree, lock)
    kept, parents, tip = builder.moving_joints(tip)
    robot_name = _robot_name(tree, name)
    homes: dict[str, np.ndarray] = {}
    moving: dict[str, tuple[int, Matrix]] = {}   # link -> (joint index, URDF frame at home)
    for link, pose in builder.rigid_members(builder.root()):
        homes[link] = pose
        if floating:   # the base body's links: frames of link −1
            moving[link] = (-1, _matrix(pose))
    joints = []
    moved: list[float] = []   # each joint's own body's mass (1 where the caller gives it)
    for index, joint in enumerate(kept):   # parents first: homes[joint.parent] is known
        home = snap_pose(portable.matmul(homes[joint.parent], joint.transform))
        for link, pose in builder.rigid_members(joint.child):
            homes[link] = snap_pose(portable.matmul(home, pose))
            moving[link] = (index, _matrix(homes[link]))
        norm = portable.norm(joint.axis)
        if norm < 1e-12:
            raise builder.error(f"joint {joint.name!r} <axis>", "is zero; give a direction")
        axis = v.snap(portable.matmul(home[:3, :3], joint.axis / norm))
        mass, com, inertia = combined_body(builder, joint.child, joint.name)
        moved.append(1.0 if joint.child in links else mass)
        link = _link(home, joint.child, mass, com, inertia, links.get(joint.child))
        kind = urdf_kind(joint.type)
        joints.append(Joint(
            name=joint.name,
            type=kind.name,
            axis=_matrix(axis),
            point=_matrix(home[:3, 3]) if kind.has_point else None,
            link=link,
            limits=joint.limits,
            velocity_limit=joint.velocity,
            friction=_friction(joint) if joint_dynamics else None,
        ))
    base = None
    if floating:
        root = builder.root()
        where = f"link {root!r} (the floating base's body)"
        mass, com, inertia = combined_body(builder, root, "", where)
        if mass == 0 and sum(moved) == 0:
            raise builder.error(where, "the floating robot has total mass 0 (no <inertial>, "
                                       "or mass 0, on every link): its dynamics are "
                                       "singular; give the links their <inertial>, or load "
                                       "it on a fixed base (no --floating)")
        base = _link(np.eye(4), root, mass, com, inertia, links.get(root))
    _check_moves_mass(builder, kept, parents, moved)
    is_chain = parents == tuple(range(-1, len(kept) - 1))
    shape = f"chain to {tip}" if tip is not None else f"tree of {len(kept)} joints"
    shape += ", floating base" if floating else ""
    offtree = (f" moving with a chain joint (root to {tip}, locked joints rigid)"
               if tip is not None else " moving with a joint (locked joints rigid)")
    if floating:
        offtree = offtree.replace("moving with", "on the floating base or moving with")
    g = Parameter("g", 9.81, runtime=True, unit="m/s^2", doc="gravitational acceleration "
                                                                 "magnitude")
    return Robot(
        name=robot_name,
        joints=tuple(joints),
        gravity=Matrix([0, 0, -g.symbol]),
        parameters=(g,),
        tool=_matrix(homes[tip]) if tip is not None else None,
        frames=attach(source, frames, moving, offtree),
        description=description or f"{tree.name} from URDF, {shape}",  # checked text
        source=source,
        parents=() if is_chain else parents,
        base=base,
    )


def _without_floating_root(tree: Tree, lock: Iterable[str]) -> Tree | None:
    """``tree`` without its root link and the joint below it when the root is massless
    (no ``<inertial>`` or mass 0) or named ``world`` and its one joint is a floating
    joint (not locked): the child link is then the root; None for any other tree."""
    root = root_link(tree)
    below = tree.children.get(root, [])
    inertial = tree.links[root].inertial
    massless = inertial is None or inertial.mass == 0 or root == "world"
    if len(below) != 1 or below[0].type != "floating" or below[0].name in set(lock) \
            or not massless:
        return None
    joint = below[0]
    parent = {link: j for link, j in tree.parent.items() if link != joint.child}
    children = {link: js for link, js in tree.children.items() if link != root}
    return Tree(tree.source, tree.name, {k: link for k, link in tree.links.items() if k != root},
                {k: j for k, j in tree.joints.items() if k != joint.name}, parent, children)


def load_urdf(path: str | Path, **options) -> Robot:
    """Load the tree (or chain) of a URDF file; ``options`` as in :func:`robot_from_urdf`."""
    path = Path(path)
    try:
        data = v.read_bytes(path, "urdf")
    except v.RobotSpecError as exc:
        raise URDFError(str(exc)) from None
    return robot_from_urdf(data, str(path), **options)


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
