"""The floating robots' functions from Python against Pinocchio's Python calls.

``python -m sim.bench.floating [--robot solo12] [--rounds 7] [--calls 20000]``

For each function the generated package's compiled call on one state (``generated/<robot>``,
its C under the FASTCALL entry point) and Pinocchio's call on its URDF model with a
``JointModelFreeFlyer`` root are timed in interleaved rounds (ours, then Pinocchio's, on
the same states); the table gives each side's median ns per call and the median of the
per-round ratios with its range, under the CPU and load of :func:`sim.bench.host.header`.
Both sides include the Python call (about 60–140 ns); ``kanegen bench --robot solo12``
times the C loops too (ours against Pinocchio's C++ loop on a free-flyer model).
"""

from __future__ import annotations

import argparse
import importlib
import statistics
import time
from collections.abc import Callable

import numpy as np

from sim.bench import host

#: (our function, Pinocchio's call on (model, data, q, v, a, tau), its label).
CASES: tuple[tuple[str, Callable, str], ...] = (
    ("mass_matrix", lambda pin, m, d, q, v, a, t: pin.crba(m, d, q), "crba"),
    ("coriolis_matrix", lambda pin, m, d, q, v, a, t: pin.computeCoriolisMatrix(m, d, q, v),
     "computeCoriolisMatrix"),
    ("gravity", lambda pin, m, d, q, v, a, t: pin.computeGeneralizedGravity(m, d, q),
     "computeGeneralizedGravity"),
    ("nonlinear_effects", lambda pin, m, d, q, v, a, t: pin.nonLinearEffects(m, d, q, v),
     "nonLinearEffects"),
    ("inverse_dynamics", lambda pin, m, d, q, v, a, t: pin.rnea(m, d, q, v, a), "rnea"),
    ("forward_dynamics", lambda pin, m, d, q, v, a, t: pin.aba(m, d, q, v, t), "aba"),
    ("integrate", lambda pin, m, d, q, v, a, t: pin.integrate(m, q, v), "integrate"),
)
#: Our inputs per function, from (q, v, a, tau).
INPUTS = {"mass_matrix": "q", "coriolis_matrix": "qv", "gravity": "q",
          "nonlinear_effects": "qv", "inverse_dynamics": "qva", "forward_dynamics": "qvt",
          "integrate": "qv"}


def _per_call(run: Callable[[], None], calls: int) -> float:
    start = time.perf_counter_ns()
    run()
    return (time.perf_counter_ns() - start) / calls


def bench(robot: str = "solo12", rounds: int = 7, calls: int = 20000, states: int = 64
          ) -> list[dict]:
    """Rows ``{function, pinocchio, ours_ns, pinocchio_ns, ratio, low, high}``."""
    import pinocchio as pin

    from codegen.loaders import load_robot, shipped_path

    pkg = importlib.import_module(f"generated.{robot}")
    model = pin.buildModelFromUrdf(str(shipped_path(robot)), pin.JointModelFreeFlyer())
    data = model.createData()
    described = load_robot(robot)
    assert (model.nq, model.nv) == (described.nq, described.nv)
    rng = np.random.default_rng(0)
    qs = [pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
          for _ in range(states)]
    vs, accs, taus = (list(rng.uniform(-1, 1, size=(states, model.nv))) for _ in range(3))
    rows = []
    for name, call, label in CASES:
        ours_fn = getattr(pkg, name)
        picks = {"q": qs, "v": vs, "a": accs, "t": taus}
        args = [tuple(picks[k][i] for k in INPUTS[name]) for i in range(states)]
        full = [(qs[i], vs[i], accs[i], taus[i]) for i in range(states)]
        reps = range(calls // states)

        def ours(args=args, fn=ours_fn, reps=reps) -> None:
            for _ in reps:
                for a in args:
                    fn(*a)

        def theirs(full=full, call=call, reps=reps) -> None:
            for _ in reps:
                for q, v, a, t in full:
                    call(pin, model, data, q, v, a, t)

        ours(), theirs()   # warm
        mine, ref = [], []
        for _ in range(rounds):
            mine.append(_per_call(ours, len(reps) * states))
            ref.append(_per_call(theirs, len(reps) * states))
        ratios = [a / b for a, b in zip(mine, ref, strict=True)]
        rows.append({"function": name, "pinocchio": label,
                     "ours_ns": statistics.median(mine), "pinocchio_ns": statistics.median(ref),
                     "ratio": statistics.median(ratios), "low": min(ratios),
                     "high": max(ratios)})
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| function | Pinocchio | ours ns | Pinocchio ns | ratio (median, range) |",
             "|---|---|---:|---:|---|"]
    lines += [f"| {r['function']} | pin.{r['pinocchio']} | {r['ours_ns']:.0f} | "
              f"{r['pinocchio_ns']:.0f} | {r['ratio']:.2f} ({r['low']:.2f}–{r['high']:.2f}) |"
              for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="solo12")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--calls", type=int, default=20000)
    args = parser.parse_args(argv)
    print(host.header())
    print(f"{args.robot}: generated C from Python / Pinocchio from Python, "
          f"{args.rounds} interleaved rounds of {args.calls} calls")
    print(table(bench(args.robot, args.rounds, args.calls)))


if __name__ == "__main__":
    main()
