"""Kinematics of frames on request (``--frame LINK`` for a URDF, ``[[frame]]`` in a TOML)
against Pinocchio, built independently: pose, the three Jacobians and J̇q̇ to 1e-9.

A URDF robot (panda, Pinocchio's own URDF parser) with two extra frames, one a chain link
and one a link rigidly attached by a fixed joint; a POE TOML robot (puma560) and a DH one
with one ``[[frame]]`` each, against :func:`sim.pinocchio_model.pinocchio_model` with the
frame added on its joint. Then the generated functions' names and every bad input: one
line naming the file, the key and the fix.
"""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import sympy as sp
from test_kinematics import pinocchio_reference, urdf_model
from tolerances import assert_close

from codegen.emit.kinematics_programs import kinematics_programs
from codegen.kinematics import FRAMES, frame_kinematics
from codegen.loaders import load_robot, shipped_path
from codegen.loaders.dh import robot_from_dh_dict
from codegen.loaders.poe_toml import robot_from_dict
from codegen.loaders.toml_document import read_toml
from codegen.loaders.urdf_toml import robot_from_urdf_toml
from codegen.robot import Robot
from codegen.symbols import joint_symbols, trig_definitions
from codegen.validation import RobotSpecError
from sim.pinocchio_model import add_robot_frames, pinocchio_model

ROOT = Path(__file__).resolve().parents[1]


def evaluate(robot: Robot, frame, q, qd):
    """(pose, {frame: J}, J̇q̇) of ``frame`` (a :class:`codegen.robot.Frame`) from SymPy."""
    n = robot.dof
    qs, qds, _ = joint_symbols(n)
    kin = frame_kinematics(robot, qs, qds, link=frame.link, home=frame.home)
    definitions = [*trig_definitions(robot.resolved(), qs), *kin.definitions]
    params = [p.symbol for p in robot.runtime_parameters]
    outputs = [list(kin.pose), *(list(kin.jacobians[f]) for f in FRAMES), list(kin.bias)]
    f = sp.lambdify([list(qs), list(qds), params], outputs, modules="numpy",
                    cse=lambda e: (definitions, e))
    values = [np.array(v, dtype=float) for v in
              f(q, qd, [p.value for p in robot.runtime_parameters])]
    jac = {name: values[1 + k].reshape(6, n) for k, name in enumerate(FRAMES)}
    return values[0].reshape(4, 4), jac, values[-1]


def check(robot: Robot, model, frame_ids: dict[str, int], rng) -> None:
    assert {f.name for f in robot.frames} == set(frame_ids)
    for frame in robot.frames:
        for _ in range(3):
            q, qd = rng.uniform(-np.pi, np.pi, size=(2, robot.dof))
            pose, jac, bias = evaluate(robot, frame, q, qd)
            ref_pose, ref_jac, ref_bias = pinocchio_reference(model, frame_ids[frame.name],
                                                              q, qd)
            assert_close(pose, ref_pose, 1e-9, f"{frame.name} pose")
            for name in FRAMES:
                assert_close(jac[name], ref_jac[name], 1e-9, f"{frame.name} J {name}")
            assert_close(bias, ref_bias, 1e-9, f"{frame.name} Jdot qd")


def with_pinocchio_frames(robot: Robot):
    """Pinocchio's model of ``robot`` with each of its frames added on its joint."""
    model = pinocchio_model(robot)
    return model, add_robot_frames(model, robot)


def test_urdf_frames_agree_with_pinocchio(rng):
    robot = load_robot("panda", frames=["panda_link4", "panda_hand"])
    assert [(f.name, f.link) for f in robot.frames] == [("panda_link4", 3), ("panda_hand", 6)]
    model, _ = urdf_model("panda")
    check(robot, model, {f.name: model.getFrameId(f.name) for f in robot.frames}, rng)


def poe_with_frame() -> Robot:
    data = copy.deepcopy(read_toml(shipped_path("puma560")))
    link = data["joints"][2]["link"]["name"]
    data["frame"] = [{"name": "elbow", "link": link, "position": [0.1, -0.05, 0.3],
                      "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}]
    return robot_from_dict(data, "<puma560 with a frame>")


def test_poe_toml_frame_agrees_with_pinocchio(rng):
    robot = poe_with_frame()
    assert [(f.name, f.link) for f in robot.frames] == [("elbow", 2)]
    check(robot, *with_pinocchio_frames(robot), rng)


def test_dh_frame_is_in_its_link_dh_frame(rng):
    data = copy.deepcopy(read_toml(shipped_path("puma560_dh")))
    link = data["joints"][3]["link"]["name"]
    data["frame"] = [{"name": "wrist", "link": link, "position": [0.0, 0.02, 0.05]}]
    robot = robot_from_dh_dict(data, "<puma560_dh with a frame>")
    check(robot, *with_pinocchio_frames(robot), rng)
    # the offset is in DH frame 4: with no offset the frame is DH frame 4 itself
    data["frame"][0].pop("position")
    bare = robot_from_dh_dict(data, "<dh>").frames[0]
    assert_close(np.array(robot.frames[0].home.evalf(17), dtype=float)[:3, 3],
                 np.array((bare.home * sp.Matrix([0, 0.02, 0.05, 1])).evalf(17),
                          dtype=float)[:3, 0], 1e-15, "offset in the DH frame")


def test_generated_function_names():
    robot = poe_with_frame()
    q, qd, _ = joint_symbols(robot.dof)   # kinematics_programs reads these of a model
    model = SimpleNamespace(robot=robot, q=q, qd=qd, params=tuple(
        p.symbol for p in robot.runtime_parameters))
    names = [p.name for p in kinematics_programs(model)]
    assert names[5:] == ["forward_kinematics_elbow", "jacobian_world_elbow",
                         "jacobian_local_elbow", "jacobian_local_world_aligned_elbow",
                         "jacobian_dot_qd_elbow"]
    assert len(set(names)) == len(names) == 10


URDF_TOML = """name = "panda_frames"
urdf = "{urdf}"
tip = "panda_hand_tcp"
lock = ["panda_finger_joint1", "panda_finger_joint2"]
{frames}
"""


def urdf_toml(tmp_path: Path, frames: str) -> Robot:
    path = tmp_path / "robot.toml"
    path.write_text(URDF_TOML.format(urdf=shipped_path("panda"), frames=frames))
    return robot_from_urdf_toml(read_toml(path), str(path))


def test_urdf_toml_frame_offset_is_in_the_link_frame(tmp_path):
    robot = urdf_toml(tmp_path, '[[frame]]\nname = "flange"\nlink = "panda_link7"\n'
                                'position = [0, 0, 0.107]\n')
    (flange,) = robot.frames
    link8 = load_robot("panda", frames=["panda_link8"]).frames[0]   # 0.107 along z7
    assert flange.link == link8.link == 6
    assert_close(np.array(flange.home.evalf(17), dtype=float),
                 np.array(link8.home.evalf(17), dtype=float), 1e-12, "flange = link8")


BAD_POE = [
    ({"name": "elbow", "link": "nolink"}, "frame[0].link: no link 'nolink'; links:"),
    ({"name": "tool", "link": "L"}, "frame[0].name: frame name 'tool' is reserved"),
    ({"name": "world_aligned_x", "link": "L"}, "frame[0].name: frame name 'world_aligned_x' "
                                               "is reserved"),
    ({"name": "a-b", "link": "L"}, "frame[0].name: frame name 'a-b' is not a letter"),
    ({"name": "elbow"}, "frame[0]"),
]


@pytest.mark.parametrize(("row", "expect"), BAD_POE)
def test_bad_poe_frames(row, expect):
    data = copy.deepcopy(read_toml(shipped_path("puma560")))
    link = data["joints"][2]["link"]["name"]
    row = {k: (link if v == "L" else v) for k, v in row.items()}
    data["frame"] = [row]
    with pytest.raises(RobotSpecError) as info:
        robot_from_dict(data, "robot.toml")
    assert str(info.value).startswith("robot.toml: ")
    assert expect in str(info.value)
    assert "\n" not in str(info.value)


def test_duplicate_frame_names(tmp_path):
    with pytest.raises(RobotSpecError, match=r"robot\.toml: frame\[1\]\.name: duplicate "
                                             r"frame name 'f'; give each frame its own name"):
        urdf_toml(tmp_path, '[[frame]]\nname = "f"\nlink = "panda_link3"\n'
                            '[[frame]]\nname = "f"\nlink = "panda_link4"\n')


def test_frame_count_is_bounded_before_any_work(tmp_path):
    """More than MAX_FRAMES frames (a TOML's rows, or --frame options) is one line; each
    frame costs five functions, linear in time (0.28 s of compile a frame here)."""
    from codegen.validation import MAX_FRAMES

    data = copy.deepcopy(read_toml(shipped_path("puma560")))
    link = data["joints"][2]["link"]["name"]
    data["frame"] = [{"name": f"f{k}", "link": link} for k in range(MAX_FRAMES + 1)]
    with pytest.raises(RobotSpecError, match=rf"robot\.toml: frame: {MAX_FRAMES + 1} frames "
                                             rf"asked for; at most {MAX_FRAMES} are generated"):
        robot_from_dict(data, "robot.toml")
    data["frame"] = data["frame"][:3]
    assert len(robot_from_dict(data, "robot.toml").frames) == 3
    argv = [a for k in range(MAX_FRAMES + 1) for a in ("--frame", f"f{k}=forearm_link")]
    result = run("generate", "--urdf", str(shipped_path("ur5")), *argv, "--out", str(tmp_path),
                 "--no-compile", "--no-casadi")
    assert result.returncode != 0
    (line,) = result.stderr.strip().splitlines()
    assert f"--frame: {MAX_FRAMES + 1} frames asked for" in line
    assert not any(tmp_path.iterdir())


def test_urdf_toml_unknown_and_base_links(tmp_path):
    for link in ("panda_link0", "nolink"):
        with pytest.raises(RobotSpecError, match=rf"robot\.toml: frame\[0\]\.link: no link "
                                                 rf"'{link}' moving with a chain joint"):
            urdf_toml(tmp_path, f'[[frame]]\nname = "f"\nlink = "{link}"\n')


def run(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "codegen.cli", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=300,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


@pytest.mark.parametrize(("argv", "expect"), [
    (["--urdf", "URDF", "--frame", "nolink"], "--frame nolink: no link 'nolink' moving with"),
    (["--urdf", "URDF", "--frame", "forearm_link", "--frame", "forearm_link"],
     "--frame forearm_link: duplicate frame name 'forearm_link'"),
    (["planar2", "--frame", "link1"], "--frame need --urdf FILE"),
])
def test_cli_frame_errors(tmp_path, argv, expect):
    argv = [str(shipped_path("ur5")) if a == "URDF" else a for a in argv]
    result = run("generate", *argv, "--out", str(tmp_path), "--no-compile", "--no-casadi")
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 or "Usage" in result.stderr, result.stderr
    assert expect in result.stderr, result.stderr
    assert not any(tmp_path.iterdir())


PLANAR2_FRAME = """
[[frame]]
name = "elbow"
link = "link1"
position = [0.1, 0.02, 0.0]
rotation = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
"""


def test_generated_package_frame_functions_agree_with_pinocchio(tmp_path, rng):
    """planar2 with one [[frame]], generated: C, numpy and CasADi VM against Pinocchio."""
    from generation import import_generated

    from codegen.emit import generate

    text = shipped_path("planar2").read_text().replace('name = "planar2"',
                                                       'name = "planar2_frame"')
    path = tmp_path / "planar2_frame.toml"
    path.write_text(text + PLANAR2_FRAME)
    robot = load_robot(path)
    generate(robot, tmp_path / "out", backends=("casadi",))
    pkg = import_generated(tmp_path / "out", "planar2_frame")
    model, ids = with_pinocchio_frames(robot)
    casadi_vm = pkg.PACKAGE.casadi_functions
    man = pkg.PACKAGE.manifest
    for _ in range(2):
        q, qd = rng.uniform(-np.pi, np.pi, size=(2, robot.dof))
        ref_pose, ref_jac, ref_bias = pinocchio_reference(model, ids["elbow"], q, qd)
        refs = {"forward_kinematics_elbow": ref_pose, "jacobian_dot_qd_elbow": ref_bias,
                **{f"jacobian_{f}_elbow": ref_jac[f] for f in FRAMES}}
        for fname, ref in refs.items():
            args = [q] + ([qd] if fname.startswith("jacobian_dot_qd") else [])
            takes_p = "p" in man.function(fname).input_names
            vm_args = args + ([np.array(man.param_defaults)] if takes_p else [])
            values = {"c": getattr(pkg, fname)(*args),
                      "numpy": getattr(pkg.PACKAGE.numpy, fname)(*args),
                      "casadi": np.array(casadi_vm[fname](*vm_args)).reshape(ref.shape)}
            for backend, value in values.items():
                assert_close(value, ref, 1e-9, f"{fname} {backend}")


def test_a_frame_of_a_link_whose_name_is_no_identifier_is_named_on_the_command_line():
    """``--frame NAME=LINK`` names the frame; a bare link name that is no identifier is one
    line that shows the syntax."""
    from codegen.loaders.frames import cli_requests

    (named,) = cli_requests("hand.urdf", ["index_tip=link_3.0_tip"])
    assert (named.name, named.link, named.key) == ("index_tip", "link_3.0_tip",
                                                   "--frame index_tip=link_3.0_tip")
    with pytest.raises(RobotSpecError) as info:
        cli_requests("hand.urdf", ["link_3.0_tip"])
    assert str(info.value) == (
        "hand.urdf: --frame link_3.0_tip: frame name 'link_3.0_tip' is not a letter followed "
        "by up to 63 letters, digits or _; name the frame: --frame NAME=link_3.0_tip")
    with pytest.raises(RobotSpecError, match="frame name '3tip' is not a letter"):
        cli_requests("hand.urdf", ["3tip=link_3.0_tip"])
