"""The bench's statistic on synthetic rounds, and the machine its header names.

No timings: the median of per-round ratios and its spread are checked on rounds built
by hand, and the header's CPU model and vector width against /proc/cpuinfo read here.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from sim.bench import host, rounds
from sim.bench.c_loop import LoopResult


def _loop(wall: list[float], cpu: list[float]) -> dict[str, LoopResult]:
    return {"tau": LoopResult(tuple(wall), 1, np.zeros(1), tuple(cpu))}


def test_the_ratio_is_the_median_of_the_per_round_ratios_with_min_max_and_quartiles():
    stat = rounds.ratio_stat(rounds.per_round_ratios([50, 30, 80, 20, 100], [100, 100, 100,
                                                                             100, 100]))
    assert stat.median == 0.5 and stat.low == 0.2 and stat.high == 1.0 and stat.rounds == 5
    assert stat.q1 == pytest.approx(0.3) and stat.q3 == pytest.approx(0.8)
    assert stat.spread() == pytest.approx((1.0 - 0.2) / 0.5)
    assert stat.format() == "0.50 (0.20–1.00)"
    small = rounds.ratio_stat([0.0031, 0.0042, 0.12])
    assert small.format() == "0.0042 (0.0031–0.12)"
    even = rounds.ratio_stat([0.1, 0.4, 0.2, 0.3])
    assert even.median == pytest.approx(0.25) and even.q1 == pytest.approx(0.175)


def test_one_disturbed_round_leaves_the_median_ratio():
    # another process takes the core during ours in round 2: the ratio of the means moves
    # to 0.35, the median of per-round ratios stays at 0.25 and the spread shows it
    ours, reference = [10, 30, 10, 11, 9], [40, 40, 40, 44, 36]
    stat = rounds.ratio_stat(rounds.per_round_ratios(ours, reference))
    assert np.mean(ours) / np.mean(reference) == pytest.approx(0.35)
    assert stat.median == 0.25 and stat.high == 0.75


def test_rounds_pair_ours_and_the_reference_round_by_round():
    with pytest.raises(ValueError, match="2 rounds of ours against 3"):
        rounds.per_round_ratios([1, 2], [1, 2, 3])
    with pytest.raises(ValueError, match="no rounds"):
        rounds.ratio_stat([])


def test_interleave_alternates_the_order_and_keeps_the_rounds():
    calls = []
    runs = {"ours": lambda: calls.append("ours") or len(calls),
            "ref": lambda: calls.append("ref") or len(calls)}
    out = rounds.interleave(runs, 3)
    assert calls == ["ours", "ref", "ref", "ours", "ours", "ref"]
    assert out == {"ours": [1, 4, 5], "ref": [2, 3, 6]}


def test_loop_ratio_takes_each_rounds_least_disturbed_repeat_by_each_clock():
    ours = [_loop([12, 10], [9, 8]), _loop([30, 20], [10, 12])]
    ref = [_loop([40, 50], [32, 36]), _loop([40, 60], [40, 41])]
    cpu = rounds.loop_ratio(ours, ref, "tau")
    assert (cpu.low, cpu.high) == (0.25, 0.25)         # 8/32, 10/40
    wall = rounds.loop_ratio(ours, ref, "tau", "wall")
    assert (wall.low, wall.high) == (0.25, 0.5)        # 10/40, 20/40


def test_pass_ratios_pair_the_c_loops_of_each_pass_with_the_reference():
    def rec(backend, wall, cpu, mode="c-loop"):
        return SimpleNamespace(robot="arm", function="tau", backend=backend, mode=mode,
                               batch=1, median_ns=wall, cpu_ns=cpu)
    passes = [[rec("jinja-c", 10, 5), rec("pinocchio-cpp", 20, 10), rec("jinja-c", 1, 1,
                                                                         "python-call")],
              [rec("jinja-c", 30, 6), rec("pinocchio-cpp", 30, 10)],
              [rec("jinja-c", 10, 7), rec("pinocchio-cpp", None, None)]]   # no time: left out
    stat = rounds.pass_ratios(passes)
    assert set(stat) == {("arm", "tau", "jinja-c")}
    cpu, wall = stat["arm", "tau", "jinja-c"]["cpu"], stat["arm", "tau", "jinja-c"]["wall"]
    assert cpu.rounds == 2 and cpu.median == pytest.approx(0.55)
    assert (wall.low, wall.high) == (0.5, 1.0)


@pytest.mark.parametrize(("flags", "width"), [
    ("fpu sse2 avx avx2 fma avx512f avx512dq", "AVX-512"),
    ("fpu sse2 avx avx2 fma", "AVX2"),
    ("fp asimd evtstrm aes", "NEON"),
    ("fpu sse2", None)])
def test_the_vector_width_of_cpuinfo_flags(flags, width):
    assert host.width_from_flags(flags) == width


def test_the_vector_width_of_compiler_macros():
    assert host.width_from_macros("#define __AVX2__ 1\n#define __SSE2__ 1\n") == "AVX2"
    assert host.width_from_macros("#define __ARM_NEON 1\n") == "NEON"
    assert host.width_from_macros("#define __SSE2__ 1\n") == "scalar"


def _cpuinfo(key: str) -> str | None:
    for line in Path("/proc/cpuinfo").read_text(errors="replace").splitlines():
        if line.startswith(key):
            return line.split(":", 1)[1].strip()
    return None


@pytest.mark.skipif(not Path("/proc/cpuinfo").is_file(), reason="no /proc/cpuinfo")
def test_the_header_names_the_cpu_and_a_vector_width_consistent_with_cpuinfo():
    machine = host.host()
    model = _cpuinfo("model name")
    if model is not None:
        assert machine.cpu == model
    flags = set((_cpuinfo("flags") or _cpuinfo("Features") or "").split())
    expected = ("AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags
                else "NEON" if "asimd" in flags else "scalar")
    assert machine.vector_width == expected
    assert machine.cpus == os.cpu_count()
    assert len(machine.load) == 3 and all(x >= 0 for x in machine.load)
    line = host.header()
    assert line.startswith(f"CPU: {machine.cpu} ({expected}, ") and "load " in line


def _record(backend: str, median: float, cpu: float, mode: str = "c-loop"):
    from sim.bench.runner import Record

    return Record("arm", "tau", backend, mode, 1, median, median, median, 3, True, 0.0,
                  cpu_ns=cpu)


def test_the_passes_give_the_merged_c_loop_record_its_ratio_and_the_summary_uses_it():
    from sim.bench import report
    from sim.bench.runner import Result, merge_records, with_pinocchio_ratios

    passes = [[_record("jinja-c", w, c), _record("pinocchio-cpp", 100.0, 100.0),
               _record("jinja-c", 2 * w, 2 * c, "python-call"),
               _record("pinocchio", 100.0, 100.0, "python-call")]
              for w, c in ((30.0, 20.0), (90.0, 25.0), (40.0, 30.0))]
    records = with_pinocchio_ratios(merge_records(passes), passes)
    ours = next(r for r in records if (r.backend, r.mode) == ("jinja-c", "c-loop"))
    assert ours.cpu_ns == 25.0 and ours.pinocchio_ratio["cpu"]["median"] == 0.25
    assert ours.pinocchio_ratio["wall"]["median"] == 0.4
    assert ours.as_dict()["pinocchio_ratio"]["cpu"]["rounds"] == 3
    pin = next(r for r in records if r.backend == "pinocchio-cpp")
    assert pin.pinocchio_ratio is None and "pinocchio_ratio" not in pin.as_dict()
    (row,) = report.summary_rows(Result(records))
    assert row[6] == "0.25 (0.20–0.30)"        # not the ratio of the medians, 40 / 100
    assert row[9] == "0.50 (0.40–0.60)"        # the calls from Python against pin's


def test_the_derivative_table_shows_the_cpu_and_wall_ratios_of_the_rounds():
    from sim.bench import derivatives

    stat = {"cpu": rounds.ratio_stat([0.4, 0.5, 0.6]).as_dict(),
            "wall": rounds.ratio_stat([0.3, 0.9, 1.2]).as_dict()}
    row = {"operations": {"jinja-c": 10}, "ns": {"jinja-c": 100.0, "pinocchio-cpp": 150.0},
           "cpu_ns": {}, "error": {"pinocchio-cpp": 0.0}, "pinocchio_ratio": stat}
    text = derivatives.table("arm", {"inverse_dynamics_derivatives": row})
    cells = [c.strip() for c in text.splitlines()[2].split("|")[1:-1]]
    assert cells[6] == "0.50 (0.40–0.60)" and cells[-1] == "0.90 (0.30–1.20)"


def test_the_derivative_bench_prints_and_stores_the_machine(monkeypatch, tmp_path, capsys):
    import json

    from sim.bench import derivatives

    row = {"operations": {"jinja-c": 10}, "ns": {"jinja-c": 100.0}, "cpu_ns": {"jinja-c": 90.0},
           "error": {}}
    seen = {}
    monkeypatch.setattr(derivatives, "run", lambda robot, *a, **kw: seen.update(kw) or {
        "inverse_dynamics_derivatives": row})
    out = tmp_path / "d.json"
    derivatives.main(["--robot", "arm", "--rounds", "3", "--json", str(out)])
    document = json.loads(out.read_text())
    assert seen["rounds"] == 3 and document["rounds"] == 3
    assert document["rows"]["inverse_dynamics_derivatives"] == row
    machine = document["host"]
    assert machine["vector_width"] == host.vector_width() and len(machine["load"]) == 3
    assert capsys.readouterr().out.startswith(f"CPU: {machine['cpu']} "
                                              f"({machine['vector_width']}, ")


def test_whole_benchmark_rounds_pool_their_passes_for_the_ratio():
    from sim.bench.runner import Result, merge_records, merge_rounds, with_pinocchio_ratios

    def round_of(cpus):
        passes = [[_record("jinja-c", 50.0, c), _record("pinocchio-cpp", 100.0, 100.0)]
                  for c in cpus]
        return Result(with_pinocchio_ratios(merge_records(passes), passes), passes=passes)

    merged = merge_rounds([round_of([10.0, 20.0]), round_of([30.0, 40.0, 50.0])])
    ours = next(r for r in merged.records if r.backend == "jinja-c")
    assert ours.pinocchio_ratio["cpu"]["rounds"] == 5
    assert ours.pinocchio_ratio["cpu"]["median"] == 0.3
