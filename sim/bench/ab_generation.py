"""A/B of generation time between source trees, interleaved in one sitting.

    python -m sim.bench.ab_generation stages ROBOT ROUNDS TREE...   # Python stages, CPU s
    python -m sim.bench.ab_generation units ROUNDS FOLDER...        # compile CPU s per unit
    python -m sim.bench.ab_generation whole ROBOT ROUNDS TREE...    # `kanegen generate`, wall

stages: ``codegen.emit.pipeline.generate`` (CasADi on, no compile) in a fresh process per
tree with ``time.perf_counter = time.process_time``, so the stage seconds are CPU
seconds. units: each translation unit of the C extension of a generated package folder
compiled alone with the build's command, CPU from ``getrusage(RUSAGE_CHILDREN)``, the
best of the rounds. whole: ``python -m codegen.cli generate ROBOT`` into a fresh
``KANEGEN_CACHE`` and folder: wall seconds, CPU seconds of it and its compilers, and its
stage row. ROBOT is a shipped name or a TOML path; TREE a checkout (its PYTHONPATH).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

STAGES = r'''
import sys, time, tempfile
from pathlib import Path
time.perf_counter = time.process_time
from codegen.loaders import load_robot
from codegen.emit.pipeline import generate
rep = generate(load_robot(sys.argv[1]), Path(tempfile.mkdtemp()), backends=("casadi",))
print(" ".join(f"{k} {v:.2f}" for k, v in rep.seconds.items()),
      f"total {sum(rep.seconds.values()):.2f}")
'''
FLAGS = ("-O3 -march=native -ffp-contract=fast -fPIC -std=c99 -Wall -Wextra "
         "-fvisibility=hidden").split()


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def stages(robot: str, rounds: int, trees: list[str]) -> None:
    for r in range(rounds):
        for tree in trees:
            p = subprocess.run([sys.executable, "-c", STAGES, robot], capture_output=True,
                               text=True, cwd=tree, env=dict(os.environ, PYTHONPATH=tree))
            print(f"{tree} round {r}: {p.stdout.strip() or p.stderr[-300:]}", flush=True)


def units(rounds: int, folders: list[str]) -> None:
    import numpy

    includes = [f"-I{d}" for d in (sysconfig.get_paths()["include"], numpy.get_include())]
    best: dict[tuple[str, str], float] = {}
    for _ in range(rounds):
        for folder in folders:
            name = json.loads((Path(folder) / "manifest.json").read_text())["robot"]
            for unit in [f"{name}_python.c", f"{name}.c",
                         *sorted(p.name for p in Path(folder).glob(f"{name}_part_*.c")),
                         *sorted(p.name for p in Path(folder).glob(f"{name}_simd_*.c"))]:
                before = _children_cpu()
                subprocess.run(["gcc", *FLAGS, f"-I{folder}", *includes, "-c",
                                str(Path(folder) / unit), "-o", os.devnull], check=True)
                seconds = _children_cpu() - before
                best[(folder, unit)] = min(best.get((folder, unit), float("inf")), seconds)
    for folder in folders:
        row = {u: t for (f, u), t in best.items() if f == folder}
        print(folder, " ".join(f"{u} {t:.2f}" for u, t in row.items()),
              f"total {sum(row.values()):.2f}")


def whole(robot: str, rounds: int, trees: list[str]) -> None:
    name = Path(robot).stem
    for r in range(rounds):
        for tree in trees:
            cache, out = tempfile.mkdtemp(), tempfile.mkdtemp()
            env = dict(os.environ, KANEGEN_CACHE=cache, PYTHONPATH=tree, COLUMNS="200")
            before, start = _children_cpu(), time.perf_counter()
            p = subprocess.run([sys.executable, "-m", "codegen.cli", "generate", robot,
                                "--out", out], env=env, capture_output=True, text=True,
                               cwd=tree)
            wall, cpu = time.perf_counter() - start, _children_cpu() - before
            row = [line for line in p.stdout.splitlines() if name in line and "│" in line]
            print(f"{tree} round {r}: wall {wall:.2f} s, CPU {cpu:.2f} s | "
                  f"{row[0] if row else p.stderr[-300:]}", flush=True)
            subprocess.run(["rm", "-rf", cache, out], check=False)


if __name__ == "__main__":
    mode, *rest = sys.argv[1:]
    if mode == "units":
        units(int(rest[0]), rest[1:])
    else:
        {"stages": stages, "whole": whole}[mode](rest[0], int(rest[1]), rest[2:])
