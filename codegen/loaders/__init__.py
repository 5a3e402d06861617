"""Robot descriptions → :class:`codegen.robot.Robot`: the shipped robots and one ``load_robot``.

Formats, one module each, all checked by :mod:`codegen.validation`:

- POE TOML (:mod:`codegen.loaders.poe_toml`), the format of docs/guide/describing-a-robot.md;
- DH TOML (:mod:`codegen.loaders.dh`), a TOML file with ``convention = ...``;
- URDF (:mod:`codegen.loaders.urdf`), the whole tree or the chain root → tip;
- URDF-based TOML (:mod:`codegen.loaders.urdf_toml`), a TOML file with ``urdf = ...``
  adding friction, armature and link values (e.g. runtime payload parameters).

:data:`SHIPPED` is the one table of the robots shipped in ``codegen/robots/``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from codegen import validation as v
from codegen.loaders import contacts as contact_requests
from codegen.loaders import dh, urdf, urdf_toml
from codegen.loaders.poe_toml import robot_from_dict
from codegen.loaders.toml_document import read_toml
from codegen.robot import Robot
from codegen.validation import RobotSpecError, SpecError

__all__ = ["CODEGEN_KEYS", "SHIPPED", "RobotSpecError", "Shipped", "SpecError", "codegen_options",
           "load_robot", "robot_from_dict", "shipped_path", "shipped_robots"]


@dataclass(frozen=True)
class Shipped:
    """A robot shipped in ``codegen/robots/``; ``tip``, ``lock``, ``description``,
    ``frames`` and ``contacts`` are the options its URDF file is loaded with (TOML files
    carry their own)."""

    file: str
    tip: str | None = None
    lock: tuple[str, ...] = ()
    description: str = ""
    joint_dynamics: bool = True
    derivatives: bool = False  # generate the derivative functions (issue 14)
    frames: tuple[str, ...] = ()  # frames on request, as --frame (NAME=LINK)
    floating: bool = False  # the root body is a floating base, as --floating
    contacts: tuple[tuple[str, str], ...] = ()  # (frame, "point" | "6d"), as --contact


#: Shipped robots described by URDF, with the options their files are loaded with
#: (stripped copies of example-robot-data's files, see their headers).
_URDF_ROBOTS = {
    "panda": Shipped(
        "panda.urdf",
        tip="panda_hand_tcp",
        lock=("panda_finger_joint1", "panda_finger_joint2"),
        description="Franka Emika Panda, 7 arm joints, fingers locked closed "
                    "(example-robot-data 6.0 panda.urdf)",
        joint_dynamics=False,  # its damping 0.003 is a simulator placeholder
        derivatives=True,  # examples/panda_min_effort.py needs them
    ),
    "panda_calibrated": Shipped(
        "panda_calibrated.urdf",
        tip="panda_hand_tcp",
        lock=("panda_finger_joint1", "panda_finger_joint2"),
        description="Panda with every joint origin's angles moved by up to 3 mrad, as a "
                    "calibration does (synthetic, sim.bench.synthetic)",
        joint_dynamics=False,  # panda.urdf's placeholder damping, as for panda
    ),
    "allegro_hand": Shipped(
        "allegro_hand.urdf",
        description="Wonik Allegro right hand, a fixed-base tree of 16 joints: four 4-joint "
                    "fingers on the palm (example-robot-data 6.0 allegro_right_hand.urdf)",
        joint_dynamics=False,  # one damping 0.7 on every joint: a simulator setting
        derivatives=True,
        frames=("index_tip=link_3.0_tip", "middle_tip=link_7.0_tip", "ring_tip=link_11.0_tip",
                "thumb_tip=link_15.0_tip"),
    ),
    "baxter": Shipped(
        "baxter.urdf",
        lock=("l_gripper_l_finger_joint", "l_gripper_r_finger_joint",
              "r_gripper_l_finger_joint", "r_gripper_r_finger_joint"),
        description="Rethink Baxter, a fixed-base tree of 15 joints: head pan and two 7-joint "
                    "arms on the torso, gripper fingers locked (example-robot-data 6.0 "
                    "baxter.urdf)",
        joint_dynamics=False,  # Gazebo's damping and friction settings
        derivatives=True,
        frames=("left_gripper", "right_gripper"),
    ),
    "solo12": Shipped(
        "solo12.urdf",
        description="ODRI Solo 12, a quadruped of 12 joints on a floating base "
                    "(example-robot-data 6.0 solo12.urdf): nq = 19, nv = 18",
        joint_dynamics=False,
        derivatives=True,
        floating=True,
        frames=("FL_FOOT", "FR_FOOT", "HL_FOOT", "HR_FOOT"),
        contacts=(("FL_FOOT", "point"), ("FR_FOOT", "point"), ("HL_FOOT", "point"),
                  ("HR_FOOT", "point")),
    ),
    "talos_reduced": Shipped(
        "talos_reduced.urdf",
        description="PAL Robotics TALOS humanoid, reduced model: 32 joints (2 legs of 6, "
                    "torso 2, 2 arms of 7 with a gripper joint, head 2) on a floating base "
                    "(example-robot-data 6.0 talos_reduced.urdf): nq = 39, nv = 38",
        joint_dynamics=False,  # Gazebo's damping and friction settings
        floating=True,
        frames=("left_sole_link", "right_sole_link", "gripper_left_base_link",
                "gripper_right_base_link"),
        contacts=(("left_sole_link", "6d"), ("right_sole_link", "6d")),
    ),
    "ur5": Shipped(
        "ur5.urdf",
        tip="tool0",
        description="Universal Robots UR5, 6-DOF (example-robot-data 6.0 ur5_robot.urdf)",
    ),
}
_FOLDER = resources.files("codegen") / "robots"
#: The shipped robots by name: every TOML file of ``codegen/robots/`` (POE or DH, named
#: after the file) and the URDF robots above.
SHIPPED = dict(sorted({
    **{p.name.removesuffix(".toml"): Shipped(p.name) for p in _FOLDER.iterdir()
       if p.name.endswith(".toml")},
    **_URDF_ROBOTS,
}.items()))


def shipped_robots() -> list[str]:
    """Names of the shipped robots, sorted."""
    return sorted(SHIPPED)


def shipped_path(name: str) -> Path:
    """Path of a shipped robot's description file."""
    if name not in SHIPPED:
        raise RobotSpecError(f"no shipped robot {v.quote(name)}; shipped: "
                             f"{', '.join(shipped_robots())}; or give a .toml or .urdf file")
    return Path(str(_FOLDER / SHIPPED[name].file))


def _path_of(name_or_path: str | Path) -> Path:
    """A shipped robot's file for its name, else the path itself."""
    path = Path(name_or_path)
    if not path.suffix and (str(name_or_path) in SHIPPED or not path.exists()):
        return shipped_path(str(name_or_path))
    return path


def _shipped_urdf(path: Path) -> tuple[str, Shipped] | None:
    """(name, entry) of the shipped URDF robot whose file ``path`` is, or None."""
    resolved = path.resolve()
    for name, spec in SHIPPED.items():
        if spec.file.endswith(".urdf") and shipped_path(name).resolve() == resolved:
            return name, spec
    return None


def _shipped_options(path: Path) -> dict:
    """The URDF options a shipped file is loaded with (``{}`` for any other file)."""
    found = _shipped_urdf(path)
    if found is None:
        return {}
    name, spec = found
    return {"tip": spec.tip, "name": name, "lock": spec.lock,
            "description": spec.description, "joint_dynamics": spec.joint_dynamics,
            **({"floating": True} if spec.floating else {})}


def load_robot(name_or_path: str | Path, *, tip: str | None = None, name: str | None = None,
               lock: Iterable[str] = (), frames: Iterable[str] = (),
               floating: bool | None = None, contacts: Iterable[str] = ()) -> Robot:
    """Load a shipped robot by name (``"planar2"``, ``"ur5"``) or a description file:
    ``.urdf`` (options ``tip``, ``name``, ``lock``, ``floating`` as in
    :func:`urdf.robot_from_urdf`;
    a shipped URDF's own are the defaults; ``frames``: URDF links whose frames'
    kinematics are generated too, as ``--frame``; ``contacts``: ``FRAME[=point|6d]`` as
    ``--contact``; a shipped URDF's frames and contacts are the default when neither is
    given), otherwise TOML, DH when it has ``convention``.

    Raises
    ------
    RobotSpecError
        With a one-line message naming the file, the key and the fix.
    """
    path = _path_of(name_or_path)
    if path.suffix.lower() == ".urdf":
        options = _shipped_options(path) or {"tip": tip, "name": name, "lock": tuple(lock)}
        given = {"tip": tip, "name": name, "lock": tuple(lock) or None,   # over a shipped one's
                 "floating": floating}
        options.update({k: value for k, value in given.items() if value is not None})
        found = _shipped_urdf(path)
        frames, contacts = tuple(frames), tuple(contacts)
        if found and not frames and not contacts:   # a shipped robot's, together
            frames = found[1].frames
            contacts = tuple(f"{frame}={kind}" for frame, kind in found[1].contacts
                             if options.get("floating"))   # not with floating=False
        wanted = contact_requests.cli_requests(str(path), contacts)
        requests = contact_requests.frame_requests(str(path), frames, wanted)
        robot = urdf.load_urdf(path, **options, frames=requests)
        return contact_requests.attach(robot, wanted)
    if tip is not None or name is not None or tuple(lock):
        raise v.error(str(path), None, "tip, name and lock apply to URDF files only")
    if floating is not None:
        raise v.error(str(path), "floating", "applies to URDF files only; add [base] with "
                                             "type = \"floating\" and a [base.link] table to "
                                             "the TOML file (or floating = true to a "
                                             "URDF-based one)")
    if tuple(frames):
        raise v.error(str(path), "--frame", "applies to URDF files only; add a [[frame]] "
                                            "table to the TOML file instead")
    if tuple(contacts):
        raise v.error(str(path), "--contact", "applies to URDF files only; add a "
                                              "[[contact]] table to the TOML file instead")
    data = read_toml(path)
    if dh.is_dh(data):
        return dh.robot_from_dh_dict(data, str(path))
    if urdf_toml.is_urdf_toml(data):
        return urdf_toml.robot_from_urdf_toml(data, str(path))
    return robot_from_dict(data, str(path))


#: Keys of a TOML description's optional ``[codegen]`` table (generation options).
CODEGEN_KEYS = {"derivatives"}


def codegen_options(name_or_path: str | Path) -> dict[str, bool]:
    """The generation options of a description: ``{"derivatives": bool}``.

    A shipped URDF robot takes them from :data:`SHIPPED`; a TOML file from its optional
    ``[codegen]`` table (``derivatives = true`` generates the derivative functions);
    any other file has the defaults (``False``).

    Raises
    ------
    RobotSpecError
        A ``[codegen]`` that is not a table, an unknown key, or a value not a boolean.
    """
    path = _path_of(name_or_path)
    if path.suffix.lower() == ".urdf":
        found = _shipped_urdf(path)
        return {"derivatives": found is not None and found[1].derivatives}
    table = read_toml(path).get("codegen", {})
    source = str(path)
    if not isinstance(table, dict):
        raise v.error(source, "codegen", "expected a table, e.g. [codegen] with "
                                         "derivatives = true")
    for key in table:
        if key not in CODEGEN_KEYS:
            raise v.error(source, f"codegen.{key}", "unknown key; allowed keys here: "
                                                     f"{', '.join(sorted(CODEGEN_KEYS))}")
    value = table.get("derivatives", False)
    if not isinstance(value, bool):
        raise v.error(source, "codegen.derivatives",
                      f"expected true or false, got {v.quote(value)}")
    return {"derivatives": value}
