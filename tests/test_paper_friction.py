"""``kanegen paper --friction`` (issue 13): NTSM/FNTSM on planar2 with joint friction the
controller models or not. The physics docs/paper.md ("Unmodelled friction") states:
modelled friction changes nothing; unmodelled friction within the switching gain K is
rejected (sliding mode kept), beyond it the error leaves the band; the frictionless case
is planar2's run."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sim.paper import JOINTS, PaperScenario, run_paper
from sim.paper_friction import CASES, FRICTION_PARAMETERS, friction_study
from sim.simulate import PAPER_LAWS

ON_REFERENCE = PaperScenario(initial_offset=0.0, duration=3.0)


@pytest.fixture(scope="module")
def friction_sim():
    from sim import toolchain
    from sim.paper_friction import ROBOT
    from sim.simulate import Simulator

    try:
        return Simulator(ROBOT)
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(f"no C compiler: {exc}")


@pytest.fixture(scope="module")
def study(friction_sim):
    return friction_study(ON_REFERENCE, 1.0, friction_sim)


def steady(study, case, law):
    return np.array([study["results"][case][law][j]["steady"] for j in JOINTS])


def test_modelled_friction_changes_nothing_and_unmodelled_friction_is_felt(study):
    for law in PAPER_LAWS:
        none, compensated = steady(study, "none", law), steady(study, "compensated", law)
        uncompensated = steady(study, "uncompensated", law)
        assert np.all(none < 0.01) and np.all(compensated < 0.01), (law, none, compensated)
        assert np.all(uncompensated > 50 * compensated), (law, uncompensated)
        for joint in JOINTS:
            assert study["results"]["uncompensated"][law][joint]["settling"] is None
            assert study["results"]["compensated"][law][joint]["settling"] == 0.0


def test_friction_below_the_switching_gain_is_rejected(friction_sim):
    """At half the friction (peak τ_f ≈ 9.4 N m < K = 10 N m on joint2) the sliding mode
    holds without compensation; the error stays below the 0.1° band."""
    half = friction_study(ON_REFERENCE, 0.5, friction_sim)
    for law in PAPER_LAWS:
        assert np.all(steady(half, "uncompensated", law) < 0.02)


def test_no_friction_case_is_the_paper_run(friction_sim, sim, study):
    paper = run_paper(ON_REFERENCE, sim).results
    for law in PAPER_LAWS:
        for joint in JOINTS:
            ours = study["results"]["none"][law][joint]
            for metric in ("l2", "max"):
                assert ours[metric] == pytest.approx(paper[law][joint][metric], rel=1e-6)


def test_scale_zero_is_no_friction_and_values_are_reported(friction_sim):
    zero = friction_study(ON_REFERENCE, 0.0, friction_sim)
    assert zero["friction"] == dict.fromkeys(FRICTION_PARAMETERS, 0.0)
    assert zero["results"]["uncompensated"] == zero["results"]["none"]
    assert set(zero["cases"]) == set(CASES)
    with pytest.raises(ValueError, match="scale"):
        friction_study(ON_REFERENCE, -1.0, friction_sim)


def test_cli_prints_the_friction_table_and_json(friction_sim, tmp_path):
    from codegen.cli import main

    result = CliRunner().invoke(main, [
        "paper", "--duration", "0.3", "--no-sweep", "--friction", "--friction-scale", "2",
        "--out", str(tmp_path), "--json", str(tmp_path / "r.json")])
    assert result.exit_code == 0, result.output
    for text in ("Joint friction on planar2_friction", "uncompensated", "compensated",
                 "Fc1 21.2"):
        assert text in result.output
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["friction"]["scale"] == 2.0
    assert set(data["friction"]["results"]) == set(CASES)


def test_cli_refuses_a_negative_scale(tmp_path):
    from codegen.cli import main

    result = CliRunner().invoke(main, ["paper", "--friction", "--friction-scale", "-1",
                                       "--out", str(tmp_path)])
    assert result.exit_code != 0 and "--friction-scale" in result.output
