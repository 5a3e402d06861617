"""``kanegen show``: the PNG is written, and what it draws is the robot's kinematics.

The drawn joint points (read back from the figure's chain line) equal Pinocchio's joint
placements (its URDF parser for panda, the independently built model for planar2), the
drawn tool origin Pinocchio's tool frame; bad ``--q`` is one error line.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner
from tolerances import assert_close

from codegen.cli import main
from codegen.loaders import load_robot
from sim import show
from sim.kinematics import pinocchio_tool_model

PNG = b"\x89PNG\r\n\x1a\n"


def _chain(fig, tag: str) -> np.ndarray:
    for ax in fig.axes:
        for line in ax.get_lines():
            if line.get_gid() == f"chain-{tag}":
                return np.array(line.get_data_3d()).T
    raise AssertionError(f"no chain-{tag} line drawn")


def _pinocchio_points(name: str, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins (n, 3) and the tool origin from Pinocchio at ``q``."""
    if name == "panda":
        from test_kinematics import urdf_model

        model, frame = urdf_model(name)
    else:
        model, frame = pinocchio_tool_model(load_robot(name))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    points = np.array([data.oMi[i].translation for i in range(1, model.njoints)])
    return points, data.oMf[frame].translation


@pytest.mark.parametrize("name", ["planar2", "panda"])
def test_drawing_is_the_forward_kinematics(name, tmp_path, rng):
    robot = load_robot(name)
    q = rng.uniform(-2, 2, robot.dof)
    path, _ = show.show(robot, q, tmp_path / "sub" / f"{name}.png")
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000
    assert [p.name for p in path.parent.iterdir()] == [f"{name}.png"]   # no temporary left
    fig, _ = show.figure(robot, q)
    for tag, config in (("home", np.zeros(robot.dof)), ("q", q)):
        chain = _chain(fig, tag)
        points, tool = _pinocchio_points(name, config)
        assert_close(chain[0], np.zeros(3), 1e-12, "base")
        assert_close(chain[1:-1], points, 1e-9, f"{name} joint points at {tag}")
        assert_close(chain[-1], tool, 1e-9, f"{name} tool origin at {tag}")


@pytest.mark.parametrize(("q", "message"), [
    ("1,2,3", "has 3 values but planar2 has 2 joints"),
    ("1,nan", "nan is not a finite number"),
    ("1,x", "'x' is not a number"),
])
def test_bad_configuration_is_one_line(q, message, tmp_path):
    result = CliRunner().invoke(main, ["show", "planar2", "--q", q, "--out",
                                       str(tmp_path / "p.png")])
    assert result.exit_code != 0
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "'--q'" in lines[0], result.output
    assert not (tmp_path / "p.png").exists()


def test_cli_writes_the_png(tmp_path):
    out = tmp_path / "planar2.png"
    result = CliRunner().invoke(main, ["show", "planar2", "--q", "0.5,-1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes().startswith(PNG)


@pytest.mark.filterwarnings("ignore:.*dropped the subtrees")   # the chain ends at link5
def test_tip_and_frames_of_a_urdf(tmp_path, rng):
    """``show panda --tip panda_link5 --frame panda_link3``: a 5-joint chain whose drawn
    tool origin and frame are Pinocchio's frames of those URDF links."""
    from test_kinematics import urdf_model

    robot = load_robot("panda", tip="panda_link5", frames=["panda_link3"])
    assert robot.dof == 5
    model, _ = urdf_model("panda")
    q = np.zeros(model.nq)
    q[:5] = rng.uniform(-2, 2, 5)
    fig, (_, moved) = show.figure(robot, q[:5])
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    assert_close(_chain(fig, "q")[-1], data.oMf[model.getFrameId("panda_link5")].translation,
                 1e-9, "tip origin")
    assert_close(moved.frames["panda_link3"],
                 data.oMf[model.getFrameId("panda_link3")].homogeneous, 1e-9, "frame")
    out = tmp_path / "p.png"
    result = CliRunner().invoke(main, ["show", "panda", "--tip", "panda_link5", "--frame",
                                       "panda_link3", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes().startswith(PNG)


def test_tip_of_a_toml_is_one_line(tmp_path):
    result = CliRunner().invoke(main, ["show", "planar2", "--tip", "link2", "--out",
                                       str(tmp_path / "p.png")])
    assert result.exit_code != 0
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "apply to URDF files only" in lines[0], result.output


def test_a_tree_is_drawn_branch_by_branch(rng):
    """allegro_hand (four fingers on a palm): one polyline a finger, the tool's ending at
    the tool origin; every drawn joint point is Pinocchio's joint placement (its URDF
    parser, the same depth-first joint order), at home and at random q."""
    from codegen.loaders import shipped_path

    robot = load_robot("allegro_hand")
    model = pin.buildModelFromUrdf(str(shipped_path("allegro_hand")))
    data = model.createData()
    leaves = [j for j in range(robot.dof) if not robot.children(j)]
    q = rng.uniform(-1, 1, robot.dof)
    fig, _ = show.figure(robot, q)
    for tag, config in (("home", np.zeros(robot.dof)), ("q", q)):
        lines = {line.get_gid(): np.array(line.get_data_3d()).T
                 for ax in fig.axes for line in ax.get_lines()
                 if (line.get_gid() or "").startswith((f"chain-{tag}", f"branch-{tag}-"))}
        assert len(lines) == len(leaves) == 4
        pin.forwardKinematics(model, data, config)
        expected = {leaf: [data.oMi[j + 1].translation for j in robot.support(leaf)]
                    for leaf in leaves}
        drawn = [lines[f"chain-{tag}"][1:-1]] + [lines[f"branch-{tag}-{k}"][1:]
                                                 for k in range(len(leaves) - 1)]
        for polyline, leaf in zip(drawn, [leaves[-1], *leaves[:-1]], strict=True):
            assert_close(polyline, np.array(expected[leaf]), 1e-9, f"finger of {leaf} at {tag}")
            assert_close(lines[f"chain-{tag}"][0], np.zeros(3), 1e-12, "base")
