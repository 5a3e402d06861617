"""A/B of one-state calls from Python of two builds of a package's extension, interleaved.

``python -m sim.bench.ab_calls OLD.so NEW.so [--function NAME ...] [--repeats R]``: loads
both compiled extensions (e.g. main's and a branch's ``_panda_c*.so`` from
``~/.cache/kanegen``) into one process, checks that every function gives bitwise the same
outputs on the first state, then times each function of both builds in turn, repeat after
repeat (so that load changes hit both alike), cycling over 256 random states of its inputs
(all of size ``dof``, as ``forward_dynamics(_derivatives)`` and
``inverse_dynamics(_derivatives)``). Prints the minimum ns per call of each and the ratio.
"""

from __future__ import annotations

import argparse
import importlib.util
import timeit
from pathlib import Path

import numpy as np

from codegen.emit import function_set
from codegen.emit.functions import FORWARD_DYNAMICS

DEFAULT = (*function_set.names("derivatives"), FORWARD_DYNAMICS.name)


def load(path: Path):
    """The extension module at ``path`` (its module name from the file name)."""
    spec = importlib.util.spec_from_file_location(path.name.split(".")[0], path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _as_tuple(result) -> tuple:
    return result if isinstance(result, tuple) else (result,)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--function", action="append", dest="functions")
    parser.add_argument("--repeats", type=int, default=41)
    parser.add_argument("--dof", type=int, default=7)
    args = parser.parse_args()
    old, new = load(args.old), load(args.new)
    rng = np.random.default_rng(0)
    states = [tuple(rng.uniform(-1, 1, args.dof) for _ in range(3)) for _ in range(256)]
    for name in args.functions or DEFAULT:
        fo, fn = getattr(old, name), getattr(new, name)
        for a, b in zip(_as_tuple(fo(*states[0])), _as_tuple(fn(*states[0])), strict=True):
            if not np.array_equal(a, b):
                raise SystemExit(f"{name}: the two builds differ")
        samples: dict[str, list[float]] = {"old": [], "new": []}
        for _ in range(args.repeats):
            for key, f in (("old", fo), ("new", fn)):
                seconds = timeit.timeit(lambda f=f: [f(a, b, c) for a, b, c in states], number=4)
                samples[key].append(seconds / (4 * len(states)) * 1e9)
        o, n = min(samples["old"]), min(samples["new"])
        print(f"{name:30s} old {o:6.0f} ns  new {n:6.0f} ns  new/old {n / o:.3f}")


if __name__ == "__main__":
    main()
