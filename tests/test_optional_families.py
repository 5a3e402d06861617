"""Only the dynamics family is required: an error in an optional family (here the base
parameters' rank test, the failure a real arm met) leaves that family out with one
warning, and every other function is generated."""

from __future__ import annotations

import json

import pytest

from codegen.emit import functions, generate, regressor_programs
from codegen.emit.pipeline import FamilySkipped
from codegen.loaders import load_robot


def test_a_failing_optional_family_is_left_out_with_one_warning(tmp_path, monkeypatch):
    def fail(robot, *args, **kwargs):
        raise ValueError(f"{robot.name}: the greedy column choice kept 6 columns, the rank "
                         "is 5 (tolerance 4.04e-14)")

    monkeypatch.setattr(regressor_programs, "base_parameters", fail)
    with pytest.warns(FamilySkipped) as caught:
        generate(load_robot("planar2"), tmp_path, backends=())
    assert len(caught) == 1
    message = str(caught[0].message)
    assert message.startswith("planar2: the regressors functions are left out of the package "
                              "(ValueError: planar2: the greedy column choice kept 6")
    functions = {f["name"] for f in json.loads(
        (tmp_path / "planar2" / "manifest.json").read_text())["functions"]}
    assert {"mass_matrix", "forward_dynamics", "fntsm_torque", "jacobian_world"} <= functions
    assert not functions & {"regressor", "base_regressor", "base_parameters"}


def test_an_error_in_the_dynamics_stops_the_generation(tmp_path, monkeypatch):
    def fail(*args):
        raise ValueError("broken dynamics")

    monkeypatch.setattr(functions, "solve", fail)   # forward dynamics' solve
    with pytest.raises(ValueError, match="broken dynamics"):
        generate(load_robot("planar2"), tmp_path, backends=())
    assert not (tmp_path / "planar2").exists()
