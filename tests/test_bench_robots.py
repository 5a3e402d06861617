"""``kanegen bench --robot FILE`` and ``--urdf FILE --tip T``: which robots, loaded how."""

from __future__ import annotations

import click
import pytest
from click.testing import CliRunner

from codegen.cli import main
from codegen.cli.bench import bench_robots
from codegen.loaders import shipped_path


def test_shipped_names_stay_names():
    assert bench_robots(("panda", "general7"), None, None) == (["panda", "general7"], {})


def test_description_files_are_loaded_by_robot_name(tmp_path):
    toml = tmp_path / "arm.toml"
    toml.write_text(shipped_path("planar2").read_text().replace('name = "planar2"',
                                                                'name = "arm"'))
    urdf = shipped_path("ur5")
    names, robots = bench_robots((str(toml),), urdf, "tool0")
    assert names == ["arm", "ur5"]
    assert robots["arm"].dof == 2 and robots["ur5"].dof == 6


def test_unknown_robot_and_duplicate_names_are_one_line_errors(tmp_path):
    with pytest.raises(click.BadParameter, match="neither a shipped robot"):
        bench_robots(("no_such_robot",), None, None)
    path = str(shipped_path("planar2"))
    with pytest.raises(click.BadParameter, match="already benchmarked"):
        bench_robots((path, path), None, None)


def test_tip_needs_urdf():
    result = CliRunner().invoke(main, ["bench", "--tip", "tool0"])
    assert result.exit_code == 2 and "--tip needs --urdf" in result.output
    assert "Traceback" not in result.output
