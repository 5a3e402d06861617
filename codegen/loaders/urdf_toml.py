"""A TOML description that starts from a URDF file and adds or overrides drive terms and
link values (format in docs/guide/describing-a-robot.md)::

    name = "panda_friction"
    urdf = "panda.urdf"               # relative to this TOML file
    tip = "panda_hand_tcp"            # optional, as --tip (default: the whole tree)
    lock = ["panda_finger_joint1"]    # optional, as --lock
    joint_dynamics = false            # optional: ignore the URDF's <dynamics> (default true)
    floating = true                   # optional, as --floating: the root body floats

    [parameters]                      # as in the POE format; the URDF adds g
    m_payload = { value = 0.5, runtime = true, unit = "kg" }

    [joints.panda_joint1]             # per kept joint: the POE format's drive keys
    friction = { viscous = 0.1, coulomb = 0.3, smooth = 0.05, offset = 0.0 }
    armature = 0.1                    # or rotor_inertia = ..., gear_ratio = ...
    acceleration_limit = 15.0         # |qdd| bound; velocity_limit replaces <limit velocity>

    [links.panda_link7]               # per moving link: replace what the URDF gives
    mass = "3.0 + m_payload"          # the body's mass (with its rigid attachments)
    com = [0, 0, 0.1]                 # COM in the link's URDF frame
    inertia = [[...]]                 # about the COM, in the link's URDF frame axes

    [[frame]]                         # frames on request (codegen.loaders.frames)
    name = "flange"                   # functions forward_kinematics_flange, ...
    link = "panda_link8"              # a URDF link moving with a kept joint
    position = [0, 0, 0.05]           # optional offset in that link's URDF frame

    [[contact]]                       # floating bases: a contact on a frame on request
    frame = "flange"                  # (codegen.loaders.contacts)
    type = "6d"                       # or "point"

With ``floating = true`` (or a URDF with a floating root joint, see
:mod:`codegen.loaders.urdf`) the root link's name is a key of ``[links]`` too, replacing
the floating base body's values (COM in the root link's frame, the base frame).
A joint's ``friction`` replaces the URDF's ``<dynamics>`` of that joint. Names that are
not kept joints or moving links are errors naming the file, the key and the choices.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from codegen import validation as v
from codegen.loaders import contacts as contact_requests
from codegen.loaders import urdf
from codegen.loaders.frames import frame_rows
from codegen.loaders.toml_document import JOINT_TERM_KEYS, Document, join
from codegen.robot import Robot

KEYS = {"name", "description", "urdf", "tip", "lock", "joint_dynamics", "floating",
        "parameters", "joints", "links", "frame", "codegen", "contact"}


def is_urdf_toml(data: Mapping[str, Any]) -> bool:
    """Whether a parsed TOML document starts from a URDF file (it has ``urdf``)."""
    return "urdf" in data


def robot_from_urdf_toml(data: Mapping[str, Any], source: str) -> Robot:
    """The robot of a URDF-based TOML document read from ``source`` (see the module)."""
    doc = Document(source)
    spec = doc.table(data, "", {"name", "urdf"}, KEYS - {"name", "urdf"})
    name, description = doc.header(spec)
    path = spec["urdf"]
    if not isinstance(path, str) or not path:
        raise doc.error("urdf", f"expected a file name relative to this file, got "
                                f"{v.quote(path)}")
    urdf_path = Path(source).parent / path
    if not urdf_path.is_file():
        raise doc.error("urdf", f"no file {v.quote(path)} beside this file; give the URDF's "
                                "path relative to this file")
    tip = spec.get("tip")
    if tip is not None and not isinstance(tip, str):
        raise doc.error("tip", f"expected a link name, got {v.quote(tip)}")
    lock = spec.get("lock", [])
    if not isinstance(lock, list) or not all(isinstance(j, str) for j in lock):
        raise doc.error("lock", "expected a list of joint names")
    dynamics = spec.get("joint_dynamics", True)
    if not isinstance(dynamics, bool):
        raise doc.error("joint_dynamics", f"expected true or false, got {v.quote(dynamics)}")
    floating = spec.get("floating")
    if floating is not None and not isinstance(floating, bool):
        raise doc.error("floating", f"expected true or false, got {v.quote(floating)}")
    parameters = doc.parameters(spec.get("parameters", {}))
    if "g" in doc.symbols:
        raise doc.error("parameters.g", "the URDF robot has the runtime parameter g (gravity) "
                                        "already; rename this parameter")
    options = {"tip": tip, "name": name, "lock": lock, "description": description,
               "joint_dynamics": dynamics, "floating": floating,
               "frames": frame_rows(doc, spec["frame"]) if "frame" in spec else ()}
    plain = urdf.load_urdf(urdf_path, **options)
    bodies = {link.name for link in plain.links} | ({plain.base.name} if plain.floating
                                                     else set())
    links = _links(doc, spec.get("links", {}), bodies)
    robot = urdf.load_urdf(urdf_path, **options, links=links) if links else plain
    joints = _joints(doc, spec.get("joints", {}), robot)
    robot = replace(robot, joints=joints, parameters=robot.parameters + parameters,
                    source=source, depends=(str(urdf_path),))
    if "contact" not in spec:
        return robot
    return contact_requests.attach(robot, contact_requests.contact_rows(doc, spec["contact"]))


def _table_of_names(doc: Document, data: Any, key: str, known: set[str], kind: str) -> dict:
    if not isinstance(data, Mapping):
        raise doc.error(key, f"expected a table of [{key}.<{kind} name>] tables")
    for name in data:
        if name not in known:
            raise doc.error(join(key, name), f"the URDF robot has no moving {kind} "
                                             f"{v.quote(name)}; {kind}s: "
                                             f"{v.listing(sorted(known), 10)}")
    return dict(data)


def _links(doc: Document, data: Any, known: set[str]) -> dict[str, urdf.LinkValues]:
    values = {}
    for name, entry in _table_of_names(doc, data, "links", known, "link").items():
        key = join("links", name)
        spec = doc.table(entry, key, set(), {"mass", "com", "inertia"})
        mass = None
        if "mass" in spec:
            mass, m = doc.scalar(spec["mass"], f"{key}.mass", "mass")
            v.check_mass(doc.source, f"{key}.mass", m)
        com = doc.vector(spec["com"], f"{key}.com") if "com" in spec else None
        inertia = None
        if "inertia" in spec:
            inertia = doc.matrix(spec["inertia"], f"{key}.inertia")
            v.check_inertia(doc.source, f"{key}.inertia",
                            doc.evaluate(inertia, f"{key}.inertia", "inertia"))
        values[name] = urdf.LinkValues(mass, com, inertia)
    return values


def _joints(doc: Document, data: Any, robot: Robot) -> tuple:
    known = {j.name for j in robot.joints}
    table = _table_of_names(doc, data, "joints", known, "joint")
    joints = []
    for joint in robot.joints:
        if joint.name not in table:
            joints.append(joint)
            continue
        key = join("joints", joint.name)
        spec = doc.table(table[joint.name], key, set(), set(JOINT_TERM_KEYS))
        terms = doc.joint_terms(spec, key)
        if "friction" not in spec:
            terms["friction"] = joint.friction
        if "velocity_limit" not in spec:   # the URDF's <limit velocity>
            terms["velocity_limit"] = joint.velocity_limit
        joints.append(replace(joint, **terms))
    return tuple(joints)
