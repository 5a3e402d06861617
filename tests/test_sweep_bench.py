"""``kanegen sweep --bench`` end to end on a tiny study (local engine only): every figure
is there and the report names the goals. No timing is asserted."""

from __future__ import annotations

import math

from sim.sweep.bench import bench, report
from sim.sweep.study import parse_study

STUDY = {"name": "b", "robot": "planar2", "seed": 2, "samples": 20, "duration": 0.05,
         "dt": 1e-4, "parameters": {"m1": {"spread": 0.2}},
         "initial": {"offset": {"spread": 1.0}}}


def test_bench_reports_the_three_rates_and_the_ratios():
    study = parse_study(STUDY, "b.toml")
    result = bench(study, engines=("local",), rounds=1)
    assert result["runs"] == 40 and result["chunks"] == math.ceil(40 / result["chunk"])
    for key in ("single", "batched", "local", "single_cpu_per_run", "batched_cpu_per_run",
                "local_cpu_per_run", "local_first_chunk"):
        assert math.isfinite(result[key]) and result[key] > 0, key
    assert math.isclose(result["local_over_cores_single"],
                        result["local"] / (result["cpus"] * result["single"]))
    lines = report(result)
    assert len(lines) == 4 and "goal >= 0.8" in lines[3] and "ray" not in result
