"""The identified robot as a POE TOML description that ``kanegen generate`` takes.

Same kinematics as the description identified (joint axes and points, home frames,
gravity and tool, evaluated to numbers), the identified inertials (per link: mass, COM
frame with the parameter frame's orientation, inertia about the COM), friction (viscous,
Coulomb with the description's smoothing ε, offset) and armature, and the joints' limits.
Needs a physically consistent π (mass > 0, COM inertia positive definite): the SDP's.
The file is written atomically and loaded back as a check.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.escape import toml_comment, toml_string
from codegen.robot import Robot
from sim.atomic import atomic_write
from sim.identification.model import IdentificationModel


def _num(x: float) -> str:
    return repr(float(x)) if float(x) != 0 else "0.0"


def _vec(v) -> str:
    return "[" + ", ".join(_num(x) for x in np.ravel(v)) + "]"


def _mat(m) -> str:
    return "[" + ", ".join(_vec(row) for row in np.asarray(m)) + "]"


def _limit_lines(joint) -> list[str]:
    lines = []
    if joint.limits is not None:
        lines.append(f"limits = {_vec(joint.limits)}")
    if joint.velocity_limit is not None:
        lines.append(f"velocity_limit = {_num(joint.velocity_limit)}")
    if joint.acceleration_limit is not None:
        lines.append(f"acceleration_limit = {_num(joint.acceleration_limit)}")
    return lines


def description_text(model: IdentificationModel, robot: Robot, pi: np.ndarray, name: str,
                     note: str = "") -> str:
    """The TOML text of ``robot``'s kinematics with the parameters ``pi``."""
    numeric = model.numeric
    out = [f"# Identified by kanegen identify from {toml_comment(str(robot.source))}.", *(
        f"# {toml_comment(line)}" for line in note.splitlines()),
        f"name = {toml_string(name)}",
        "description = " + toml_string(f"{robot.name} with identified inertial parameters, "
                                       "friction and armature"),
        f"gravity = {_vec(numeric.gravity)}", ""]
    terms = model.joint_terms(pi)
    for i, ((mass, pose, inertia), joint) in enumerate(
            zip(model.links_of(pi), robot.joints, strict=True)):
        out += ["[[joints]]", f"name = {toml_string(joint.name)}", f'type = "{joint.type}"']
        out += [f"{key} = {_vec(value)}" for key, value
                in joint.kind.description_geometry(numeric.screws[i]).items()]
        out += _limit_lines(joint)
        viscous, coulomb, offset, armature = terms[i]
        eps = numeric.friction[i, 2] if numeric.friction is not None else 0.0
        if viscous or coulomb or offset:
            parts = [f"viscous = {_num(max(viscous, 0.0))}",
                     f"coulomb = {_num(max(coulomb, 0.0))}", f"offset = {_num(offset)}"]
            if eps > 0:
                parts.append(f"smooth = {_num(eps)}")
            out.append("friction = { " + ", ".join(parts) + " }")
        if armature > 0:
            out.append(f"armature = {_num(armature)}")
        sym = 0.5 * (inertia + inertia.T)
        out += ["", "[joints.link]", f"name = {toml_string(joint.link.name)}",
                f"mass = {_num(mass)}",
                f"com = {_vec(pose[:3, 3])}", f"rotation = {_mat(pose[:3, :3])}",
                f"inertia = {_mat(sym)}", ""]
    if numeric.tool is not None:
        out += ["[tool]", f"position = {_vec(numeric.tool[:3, 3])}",
                f"rotation = {_mat(numeric.tool[:3, :3])}", ""]
    return "\n".join(out)


def write_description(path: str | Path, text: str) -> Robot:
    """Write ``text`` atomically to ``path`` and load it back (a RobotSpecError if the
    description is not valid)."""
    from codegen.loaders.poe_toml import load_poe

    loaded = []

    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")
        loaded.append(load_poe(tmp))

    atomic_write(path, write, suffix=".toml")
    return loaded[0]
