"""Tests of sim/paper.py and `kanegen paper`: the outputs, and what the simulation shows
about FNTSM against NTSM (the claims docs/paper.md makes)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from click.testing import CliRunner

from sim.paper import JOINTS, PAPER_TABLE, PaperScenario, parse_switching, run_paper


def test_cli_writes_table_figures_and_json(sim, tmp_path):
    from codegen.cli import main

    out = tmp_path / "paper"
    result = CliRunner().invoke(main, [
        "paper", "--duration", "0.5", "--initial-offset", "2", "--sweep-offsets", "0.5,5",
        "--sweep-duration", "1", "--out", str(out), "--json", str(tmp_path / "r.json")])
    assert result.exit_code == 0, result.output
    for text in ("Table 1", "joint2", "joint3", "NTSM", "FNTSM", "2.011", "0.525", "RK4 steps"):
        assert text in result.output
    for name in ("fig3_tracking", "fig4_error", "fig5_torque", "sweep_settling"):
        assert (out / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads((tmp_path / "r.json").read_text())
    assert set(data["results"]) == {"ntsm", "fntsm"}
    for law in ("ntsm", "fntsm"):
        assert set(data["results"][law]) == set(JOINTS)
        for joint in JOINTS:
            entry = data["results"][law][joint]
            assert set(entry) == {"l2", "max", "settling"}
            assert entry["max"] == pytest.approx(2.0, rel=0.05)      # the initial offset, °
            assert 0 < entry["l2"] <= entry["max"]
            assert entry["settling"] is None or entry["settling"] >= 0
    scenario = data["scenario"]
    assert scenario["initial_offset"] == 2.0 and scenario["duration"] == 0.5
    assert scenario["dt"] == 1e-4 and scenario["switching"] == "sign"
    assert data["paper"] == json.loads(json.dumps(PAPER_TABLE))
    assert data["sweep"]["offsets"] == [0.5, 5.0]
    assert set(data["sweep"]["settling"]["fntsm"]) == set(JOINTS)
    assert data["timing"]["steps"] == 5000


def test_cli_rejects_bad_switching(sim):
    from codegen.cli import main

    result = CliRunner().invoke(main, ["paper", "--switching", "sat", "--no-sweep"])
    assert result.exit_code != 0 and "boundary-layer width" in result.output


def test_parse_switching():
    assert parse_switching("sign") == ("sign", 0.0)
    assert parse_switching("sat:0.5") == ("sat", 0.5)
    assert parse_switching("mass-scaled") == ("mass-scaled", 0.0)
    for bad in ("sat:0", "sat:x", "sign:1", "bang"):
        with pytest.raises(ValueError):
            parse_switching(bad)


# ---------------------------------------------------------------------------
# What the simulation shows
# ---------------------------------------------------------------------------


def test_at_zero_initial_error_the_laws_are_indistinguishable(sim):
    """Started on the reference, the errors stay at the chattering floor of the sampled
    sgn(s) (≈ 0.002° / 0.006° at dt = 1e-4), where β|E1|^{r−1} ≪ 1: FNTSM equals NTSM.
    The paper's Table 1 errors (≤ 0.04°) are in this regime, so its FNTSM gains there
    cannot come from the β sig(E1)^r term."""
    result = run_paper(PaperScenario(initial_offset=0.0, duration=5.0, band=0.01), sim)
    for joint in JOINTS:
        ntsm, fntsm = result.results["ntsm"][joint], result.results["fntsm"][joint]
        assert fntsm["l2"] == pytest.approx(ntsm["l2"], rel=0.02)
        assert fntsm["max"] == pytest.approx(ntsm["max"], rel=0.02)
        assert ntsm["max"] < 0.01


def test_far_from_equilibrium_fntsm_settles_faster(sim):
    """From a 2° offset FNTSM brings both joints into 0.1° within 12 s; NTSM is still
    above 0.5° (its sliding motion Ė1 = −(E1/c)^{3/5} is slow with c = 55 in degrees)."""
    result = run_paper(PaperScenario(initial_offset=2.0, duration=12.0, band=0.1), sim)
    for joint, i in zip(JOINTS, range(2), strict=True):
        assert result.results["fntsm"][joint]["settling"] is not None
        assert result.results["fntsm"][joint]["settling"] < 11.0
        assert result.results["ntsm"][joint]["settling"] is None
        assert abs(result.trajectories["ntsm"].degrees().error[-1, i]) > 0.5
        assert result.results["fntsm"][joint]["l2"] < 0.5 * result.results["ntsm"][joint]["l2"]


def test_very_far_from_equilibrium_fntsm_stalls_with_sign_switching(sim):
    """From 10°, FNTSM's joint 2 stalls in the reaching phase: the gain 1 + rβ|E1|^{r−1}
    of u (6601 at E1 = 10°) balances K sgn(s) at a tiny velocity error, so s barely
    moves. NTSM keeps converging; mass-scaled switching (M K sgn(s)) removes the stall."""
    base = PaperScenario(initial_offset=10.0, duration=10.0, band=0.1)
    result = run_paper(base, sim)
    error = {law: np.abs(tr.degrees().error[-1]) for law, tr in result.trajectories.items()}
    assert error["fntsm"][0] > 9.5
    assert error["ntsm"][0] < 8.0
    assert error["fntsm"][1] < 1.0                      # joint 3 (smaller inertia) is fine
    scaled = run_paper(dataclasses.replace(base, switching="mass-scaled"), sim)
    assert scaled.results["fntsm"]["joint2"]["settling"] is not None
    assert abs(scaled.trajectories["fntsm"].degrees().error[-1, 0]) < 0.1
