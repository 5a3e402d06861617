"""The closed-loop controller cost bench (:mod:`sim.bench.control_cost`): every law of the
kernel runs and gets a row beside FNTSM's (no timing is asserted), and ``kanegen bench
--controllers`` appends the table."""

from __future__ import annotations

import re

from click.testing import CliRunner

from codegen.cli import main
from sim.bench import control_cost
from sim.simulate import LAWS

ADAPTIVE_ROWS = ("adaptive_fntsm (π̂ held)", "adaptive_fntsm")


def test_every_law_gets_a_row_beside_fntsms():
    rows = control_cost.measure("qianjiang3", steps=200, rounds=2)
    assert [r.law for r in rows] == [*LAWS, *ADAPTIVE_ROWS, "task_fntsm"]
    assert all(r.ns > 0 for r in rows)
    assert dict((r.law, r.ratio) for r in rows)["fntsm"] == "1.00 (1.00–1.00)"
    table = control_cost.table("qianjiang3", rows)
    assert table.count("\n") == len(rows) + 1 and "| task_fntsm |" in table


def test_an_arm_without_a_tool_has_no_task_row():
    rows = control_cost.measure("planar2", steps=100, rounds=1)
    assert [r.law for r in rows] == [*LAWS, *ADAPTIVE_ROWS]


def test_kanegen_bench_appends_the_controllers_table(tmp_path):
    out = tmp_path / "bench.md"
    result = CliRunner().invoke(main, [
        "bench", "--robot", "planar2", "--function", "gravity", "--backend", "jinja-c",
        "--quick", "--controllers", "--markdown", str(out)])
    assert result.exit_code == 0, result.output
    text = out.read_text()
    assert "### planar2: closed-loop controllers" in text
    assert re.search(r"\| adaptive_fntsm \| \d+ \| \d", text)
