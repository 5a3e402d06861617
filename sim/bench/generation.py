"""Generation cost of a robot, as ``kanegen generate`` pays it: derive, cse, emit, casadi
(``codegen.emit.generate`` into a temporary folder, the regressor family in a worker)
and compile (into a temporary cache: the build that overlaps the numpy and CasADi
stages, then what is left of it after them), in seconds; their sum is the wall time."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from codegen.loaders import load_robot

STAGES = ("derive", "cse", "emit", "casadi", "compile")


def generation_cost(name: str, robot=None) -> dict[str, float]:
    """Seconds per stage generating shipped robot ``name`` (or the description ``robot``)."""
    from codegen.emit import generate
    from sim import toolchain
    from sim.loader import imported_extension, read_manifest

    with tempfile.TemporaryDirectory(prefix="kanegen-bench-gen-") as tmp:
        cache = Path(tmp) / "cache"

        def build_c(folder: Path):
            extension = imported_extension(read_manifest(folder))
            return toolchain.ensure_built(folder, extension.module, extension.sources,
                                      cache_dir=cache)

        robot = robot if robot is not None else load_robot(name)
        report = generate(robot, Path(tmp) / "out", backends=("casadi",), build=build_c,
                          parallel=True)
        seconds = dict(report.seconds)
        start = time.perf_counter()
        try:
            build_c(report.folder)   # the overlapped build, from the cache
            seconds["compile"] = seconds.get("compile", 0.0) + time.perf_counter() - start
        except toolchain.BuildError:
            seconds["compile"] = float("nan")
    return {s: float(seconds.get(s, float("nan"))) for s in STAGES}
