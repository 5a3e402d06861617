"""Benchmark of the derivative functions: kanegen's C against Pinocchio and CasADi's AD.

Rows, for one robot (``python -m sim.bench.derivatives --robot panda``):

- ``jinja-c``: the generated C in the C timing loop (``sim/bench/templates/bench_loop.c.j2``);
- ``casadi-ad-c``: CasADi's AD of our own graph (``casadi.jacobian`` of the SX of
  ``inverse_dynamics`` / ``forward_dynamics``), compiled to C by
  ``casadi.CodeGenerator`` and timed in the same loop behind the same adapter;
- ``pinocchio-cpp``: ``computeRNEADerivatives`` / ``computeABADerivatives`` in the C++
  loop (``sim/bench/templates/pinocchio_loop.cpp.j2``);
- ``python-call``: one state per call from Python, ours and Pinocchio's Python binding.

and the compositions a user calls (not generated: :data:`COMPOSED`): ``linearize``,
``rk4_step`` and ``rk4_step_jacobian`` in the C loop (``<robot>_linearize`` and
``<robot>_rk4_step(_jacobian)`` of ``kg_rk4.h``: forward_dynamics_derivatives' blocks
copied, four calls of forward_dynamics (+ forward_dynamics_derivatives) and the chain
rule) and from Python (:mod:`sim.rk4`, which calls the same C through the extension; the
numpy compositions over the compiled functions are printed under the table). Their
operation counts are those of the generated functions they call plus the composition's
own arithmetic (:func:`composed_operations`).

Every row is checked first against the generated function's first output (relative
1e-9, as :func:`sim.bench.cases.max_error`); the operation counts are those of the
printed code (ours) and CasADi's computing instructions (AD). ns per call is the
minimum over the repeats (:data:`STAT`), by the wall clock (``ns``) and by the thread's
CPU time (``cpu_ns``, the C loops). Ours and Pinocchio's C++ loop run interleaved in
rounds (:mod:`sim.bench.rounds`); the ratio ours / Pinocchio is the median of the
per-round CPU-time ratios with its min–max (``pinocchio_ratio``: ``cpu`` and ``wall``).
The header and the JSON name the machine (:mod:`sim.bench.host`).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib
import json
import tempfile
from pathlib import Path
from types import SimpleNamespace

import casadi
import numpy as np

from codegen.emit import function_set
from codegen.emit.backends.casadi.generator import (
    CODEGEN_OPTIONS,
    adapter_function,
    render_adapter,
)
from codegen.emit.context import Context
from codegen.loaders import load_robot
from codegen.manifest import Argument, Function
from codegen.templating import runtime_text
from sim.atomic import atomic_write_text
from sim.bench import cases, host
from sim.bench.c_loop import run_c_loop
from sim.bench.rounds import RatioStat, interleave, loop_ratio
from sim.bench.timing import time_call

#: The derivative functions (the opt-in family), in output order.
SPECS = function_set.family("derivatives").specs
FUNCTIONS = tuple(s.name for s in SPECS)
#: derivative function -> (primal function differentiated by CasADi, inputs to differentiate)
AD_OF = {s.name: s.differentiates for s in SPECS if s.differentiates is not None}
#: The statistic of the repeats: on a loaded machine, the minimum of many short repeats
#: (``--repeats 41 --target-ms 1``) is the one least disturbed by other processes.
STAT = min
#: Interleaved rounds of ours and Pinocchio's C++ loop (``repeats`` repeats each).
ROUNDS = 5
#: Largest relative difference of a row's outputs to ours (``cases.max_error``).
TOLERANCE = 1e-9
#: Compositions of the derivative functions at run time (kg_rk4.h, sim.rk4).
COMPOSED = ("linearize", "rk4_step", "rk4_step_jacobian")
#: Step of the RK4 rows [s].
DT = 0.01


def _case(robot: str, names) -> cases.Case:
    package = importlib.import_module(f"generated.{robot}").PACKAGE
    man = package.manifest
    table = {}
    for name in names:
        f = man.function(name)
        table[name] = cases.Function(name, list(f.input_names), {a.name: a.size for a in f.inputs},
                                     f.output.shape, f.operations)
    states = cases.draw_states(man, cases.POOL)
    return cases.Case(robot, package, load_robot(robot), table, states)


def casadi_ad_folder(case: cases.Case, folder: Path, wanted=tuple(AD_OF)) -> SimpleNamespace:
    """CasADi's AD Functions of ``case``'s primal graphs, as C in ``folder`` behind the
    flat-array adapter (``<robot>_casadi_<name>``). Returns a package-like namespace."""
    man = case.package.manifest
    functions = case.package.casadi_functions
    unit = f"{man.robot}_casadi"
    generator = casadi.CodeGenerator(unit, CODEGEN_OPTIONS)
    printed, sigs = [], []
    for name, (primal_name, wrt) in AD_OF.items():
        if name not in case.functions or name not in wanted:
            continue
        primal = functions[primal_name]
        primal = primal.expand() if primal.is_a("MXFunction") else primal  # plain SX graph
        inputs = [casadi.SX.sym(primal.name_in(k), primal.size1_in(k))
                  for k in range(primal.n_in())]
        out = primal(*inputs)
        ours = man.function(name)
        blocks = [casadi.densify(casadi.vec(casadi.jacobian(out, inputs[primal.index_in(w)]).T))
                  for w in wrt]  # dense, row-major: the adapter's flat arrays
        impl = casadi.Function(f"{unit}_{name}_impl", inputs, blocks)
        generator.add(impl)
        sig = dataclasses.replace(ours, c_name=f"{man.robot}_casadi_{name}")
        sigs.append(sig)
        printed.append(adapter_function(sig, impl))
    generator.generate(str(folder) + "/")
    sub = dataclasses.replace(man, functions=tuple(sigs))
    spec = Context(sub, tuple(printed), module=f"{unit}.c", header=f"{unit}.h")
    (folder / f"{unit}_adapter.c").write_text(render_adapter(spec), encoding="utf-8")
    (folder / f"{unit}_adapter.h").write_text(
        render_adapter(spec, "c/casadi_adapter.h.j2"), encoding="utf-8")
    (folder / "kg_common.h").write_text(runtime_text("kg_common.h"), encoding="utf-8")
    return SimpleNamespace(folder=folder, manifest=sub,
                           operations={p.sig.name: p.extra["operations"] for p in printed})


def _check(outputs: np.ndarray, reference: np.ndarray) -> float:
    return cases.max_error(outputs.reshape(reference.shape), reference)


def run(robot: str, repeats: int = 5, target_ns: float = 2e7, pinocchio: bool = True,
        ad: tuple[str, ...] = tuple(AD_OF), composed: bool = True, rounds: int = ROUNDS
        ) -> dict:
    """Time every derivative function of ``robot`` (and :data:`COMPOSED` with
    ``composed``); returns rows by function (``ns``, ``cpu_ns`` and ``error`` by backend,
    ``operations``, and ``pinocchio_ratio`` where Pinocchio's C++ loop ran). Ours and
    Pinocchio's loop run interleaved, ``rounds`` rounds of ``repeats`` repeats. On a
    floating base CasADi's AD of our graph differentiates in q's coordinates (nv × nq),
    not its tangent, and is left out; its compositions are the manifold's
    (:func:`_manifold_rows`: from Python only, no C)."""
    case = _case(robot, FUNCTIONS)
    manifold = case.robot.floating and composed
    if case.robot.floating:
        ad, composed = (), False
    rows: dict[str, dict] = {name: {"operations": {"jinja-c": f.operations}, "ns": {},
                                    "cpu_ns": {}, "error": {}}
                             for name, f in case.functions.items()}
    loops = {"jinja-c": lambda: run_c_loop(case, "jinja-c", repeats, target_ns)}
    if pinocchio:
        loops["pinocchio-cpp"] = _pinocchio_loop(case, repeats, target_ns)
    timed = interleave(loops, rounds)
    reference = {name: r.outputs for name, r in timed["jinja-c"][0].items()}
    _loop_rows(rows, "jinja-c", timed["jinja-c"])
    if pinocchio:
        _pinocchio_rows(case, rows, reference, timed)
    if ad:
        _ad_rows(case, rows, reference, ad, repeats, target_ns)
    _python_rows(case, rows, repeats, target_ns)
    if composed:
        _composed_rows(case, rows, repeats, target_ns)
    if manifold:
        _manifold_rows(case, rows, repeats, target_ns)
    return rows


#: The compositions on a floating base's manifold (:mod:`sim.rk4_manifold`).
MANIFOLD_COMPOSED = ("linearize", "rk4_step_manifold_jacobian")


def _manifold_rows(case: cases.Case, rows: dict, repeats: int, target_ns: float) -> None:
    """The rows of :data:`MANIFOLD_COMPOSED`, one state per call from Python (the numpy
    compositions over the compiled functions; no C loop). Their operations are the
    generated calls' alone (linearize: one forward_dynamics_derivatives; the step: four
    forward_dynamics and forward_dynamics_derivatives, four integrate and
    integrate_jacobians), not numpy's chain rule. The step's v⁺ is checked against
    :func:`sim.rk4.rk4_step_manifold`'s, linearize's q̈ rows against the generated
    derivative."""
    from sim import rk4

    man = case.package.manifest
    module = importlib.import_module(f"generated.{case.name}")
    fdd = man.function("forward_dynamics_derivatives").operations
    calls_per_stage = (man.function("forward_dynamics").operations + fdd
                       + man.function("integrate").operations
                       + man.function("integrate_jacobians").operations)
    counts = {"linearize": fdd, "rk4_step_manifold_jacobian": 4 * calls_per_stage}
    q, v, tau = (case.states[a][:cases.CHECK] for a in ("q", "qd", "tau"))
    n = v.shape[-1]
    errors = {
        "linearize": _check(rk4.linearize(module, q, v, tau)[0][..., n:, :n],
                            module.forward_dynamics_derivatives(q, v, tau)[0]),
        "rk4_step_manifold_jacobian": _check(
            rk4.rk4_step_manifold_jacobian(module, q, v, tau, DT)[1],
            rk4.rk4_step_manifold(module, q, v, tau, DT)[1])}
    calls = {"linearize": lambda q, v, tau: rk4.linearize(module, q, v, tau),
             "rk4_step_manifold_jacobian": lambda q, v, tau: rk4.rk4_step_manifold_jacobian(
                 module, q, v, tau, DT)}
    for name, fn in calls.items():
        args = [tuple(case.states[a][k] for a in ("q", "qd", "tau"))
                for k in range(cases.POOL)]
        timing = time_call(fn, args, repeats, target_ns / 4)
        rows[name] = {"operations": {"jinja-c": counts[name]},
                      "ns": {"python-call": STAT(timing.samples)},
                      "cpu_ns": {"python-call": STAT(timing.cpu_samples)},
                      "error": {"python-call": errors[name]}}


def _ad_rows(case, rows, reference, ad, repeats, target_ns) -> None:
    """CasADi's AD of our graph (``ad``'s functions), compiled and timed, checked."""
    with tempfile.TemporaryDirectory(prefix="kanegen-ad-") as tmp:
        ad_package = casadi_ad_folder(case, Path(tmp), ad)
        ad_case = dataclasses.replace(case, package=ad_package, functions={
            n: f for n, f in case.functions.items() if n in ad})
        ad_loop = run_c_loop(ad_case, "casadi-c", repeats, target_ns)
        _loop_rows(rows, "casadi-ad-c", [ad_loop])
        for name, r in ad_loop.items():
            rows[name]["operations"]["casadi-ad-c"] = ad_package.operations[name]
            rows[name]["error"]["casadi-ad-c"] = _check(r.outputs, reference[name])


def _loop_rows(rows: dict, backend: str, timed: list) -> None:
    """``ns`` and ``cpu_ns`` of ``backend``: :data:`STAT` over every round's repeats."""
    for name in timed[0]:
        rows[name]["ns"][backend] = STAT(s for r in timed for s in r[name].samples)
        rows[name]["cpu_ns"][backend] = STAT(s for r in timed for s in r[name].cpu_samples)


def _pinocchio_loop(case, repeats, target_ns):
    """One run of Pinocchio's C++ loop over ``case``'s functions with a counterpart."""
    from sim.bench.cpp import pinocchio_executable, run_pinocchio_loop

    pin_case = dataclasses.replace(case, functions={
        n: f for n, f in case.functions.items() if function_set.spec(n).pinocchio is not None})
    exe = pinocchio_executable(allow_compile=True, functions=pin_case.functions)
    return lambda: run_pinocchio_loop(pin_case, exe, repeats, target_ns)


def _pinocchio_rows(case, rows, reference, timed) -> None:
    """Pinocchio's columns, checked on its first round, and the per-round ratios."""
    _loop_rows(rows, "pinocchio-cpp", timed["pinocchio-cpp"])
    for name, r in timed["pinocchio-cpp"][0].items():
        n = case.robot.nv
        first = reference[name].reshape(cases.CHECK, -1)[:, :n * n]
        rows[name]["error"]["pinocchio-cpp"] = _check(r.outputs, first)
        rows[name]["pinocchio_ratio"] = {
            clock: loop_ratio(timed["jinja-c"], timed["pinocchio-cpp"], name,
                                     clock).as_dict() for clock in ("cpu", "wall")}


def _python_rows(case, rows, repeats, target_ns) -> None:
    import pinocchio as pin

    model = case.pinocchio_model
    data = model.createData()
    for name, f in case.functions.items():
        fn = case.package.function(name)
        states = [case.args(f, k) for k in range(cases.POOL)]
        timing = time_call(fn, states, repeats, target_ns / 4)
        rows[name]["ns"]["python-call"] = STAT(timing.samples)
        rows[name]["cpu_ns"]["python-call"] = STAT(timing.cpu_samples)
        counterpart = function_set.spec(name).pinocchio
        if counterpart is not None:   # pin.<call>(model, data, *state inputs)
            call = functools.partial(getattr(pin, counterpart.python), model, data)
            timing = time_call(call, states, repeats, target_ns / 4)
            rows[name]["ns"]["pinocchio-python"] = STAT(timing.samples)
            rows[name]["cpu_ns"]["pinocchio-python"] = STAT(timing.cpu_samples)


def composed_operations(n: int, fd: int, fdd: int) -> dict[str, int]:
    """Operations of the compositions for ``n`` joints, forward_dynamics costing ``fd`` and
    forward_dynamics_derivatives ``fdd``: the generated calls plus kg_rk4.h's own
    arithmetic (a multiply-add counts 2, loop-invariant products once):

    - rk4_step: 4 fd + 4 (4n) stage sums + 3 (4n + 1) stage states + (4n + 1) x⁺;
    - rk4_step_jacobian: 4 (fd + fdd) + the chain rule, 3 (12n³) for dqdd/dx J (stages
      2-4; stage 1's is a copy) + 4 (4n + 12n²) sums + 3 (4n + 12n² + 2) stage states
      and Jacobians + (4n + 1) x⁺ + 12n² the Jacobian's blocks;
    - linearize: fdd (A and B are its blocks, zeros and an identity).
    """
    step = 4 * fd + 16 * n + 3 * (4 * n + 1) + 4 * n + 1
    chain = (36 * n ** 3 + 4 * (4 * n + 12 * n ** 2) + 3 * (4 * n + 12 * n ** 2 + 2)
             + 4 * n + 1 + 12 * n ** 2)
    return {"linearize": fdd, "rk4_step": step, "rk4_step_jacobian": 4 * (fd + fdd) + chain}


def _rk4_package(case: cases.Case) -> SimpleNamespace:
    """``case``'s package with the C functions of kg_rk4.h in its manifest (for the loop)."""
    man = case.package.manifest
    n, fd = man.dof, man.function("forward_dynamics")
    extra = tuple(a for a in fd.inputs if a.name == "p")
    ins = (Argument("x", (2 * n,)), Argument("u", (n,)), Argument("dt", (1,)), *extra)
    step = Function("rk4_step", f"{man.robot}_rk4_step", "", ins, Argument("x_next", (2 * n,)))
    fdd = man.function("forward_dynamics_derivatives")
    lin = Function("linearize", f"{man.robot}_linearize", "", fdd.inputs,
                   Argument("a", (2 * n, 2 * n)), more_outputs=(Argument("b", (2 * n, n)),))
    jac = Function("rk4_step_jacobian", f"{man.robot}_rk4_step_jacobian", "", ins,
                   Argument("x_next", (2 * n,)),
                   more_outputs=(Argument("dx_next_dx", (2 * n, 2 * n)),
                                 Argument("dx_next_du", (2 * n, n))))
    return SimpleNamespace(folder=case.package.folder,
                           manifest=dataclasses.replace(man, functions=(lin, step, jac)))


def _composed_rows(case: cases.Case, rows: dict, repeats: int, target_ns: float) -> None:
    """The rows of :data:`COMPOSED`: C loop (RK4) and Python (sim.rk4), checked first."""
    from sim import rk4

    man, n = case.package.manifest, case.dof
    module = importlib.import_module(f"generated.{case.name}")
    ops = composed_operations(n, man.function("forward_dynamics").operations,
                              man.function("forward_dynamics_derivatives").operations)
    size = len(case.states["q"])
    states = dict(case.states, x=np.concatenate([case.states["q"], case.states["qd"]], axis=1),
                  u=case.states["tau"], dt=np.full((size, 1), DT))
    sizes = {"x": 2 * n, "u": n, "dt": 1}
    table = {name: cases.Function(name, list(sizes), sizes, (2 * n,), ops[name])
             for name in ("rk4_step", "rk4_step_jacobian")}
    lin_sizes = {"q": n, "qd": n, "tau": n}
    table = {"linearize": cases.Function("linearize", list(lin_sizes), lin_sizes,
                                         (2 * n, 2 * n), ops["linearize"]), **table}
    loop_case = dataclasses.replace(case, package=_rk4_package(case), functions=table,
                                    states=states)
    x, u = states["x"][:cases.CHECK], states["u"][:cases.CHECK]
    step = rk4.rk4_step_numpy(module, x, u, DT)
    reference = {"rk4_step": step, "rk4_step_jacobian": step,
                 "linearize": rk4.linearize_numpy(
                     module, *(states[a][:cases.CHECK] for a in lin_sizes))[0]}
    calls = {"rk4_step": lambda x, u: rk4.rk4_step(module, x, u, DT),
             "rk4_step_jacobian": lambda x, u: rk4.rk4_step_jacobian(module, x, u, DT),
             "linearize": lambda q, qd, tau: rk4.linearize(module, q, qd, tau),
             "linearize_numpy": lambda q, qd, tau: rk4.linearize_numpy(module, q, qd, tau),
             "rk4_step_numpy": lambda x, u: rk4.rk4_step_numpy(module, x, u, DT),
             "rk4_step_jacobian_numpy": lambda x, u: rk4.rk4_step_jacobian_numpy(
                 module, x, u, DT)}
    for name in COMPOSED:
        rows[name] = {"operations": {"jinja-c": ops[name]}, "ns": {}, "cpu_ns": {}, "error": {}}
    loop = run_c_loop(loop_case, "jinja-c", repeats, target_ns)
    _loop_rows(rows, "jinja-c", [loop])
    for name, r in loop.items():
        rows[name]["error"]["jinja-c"] = _check(r.outputs, reference[name])
    for name, fn in calls.items():   # sim.rk4 (the compiled RK4), and its numpy composition
        names = ("q", "qd", "tau") if name.startswith("linearize") else ("x", "u")
        args = [tuple(states[a][k] for a in names) for k in range(cases.POOL)]
        key = "numpy-composition" if name.endswith("_numpy") else "python-call"
        rows[name.removesuffix("_numpy")]["ns"][key] = STAT(
            time_call(fn, args, repeats, target_ns / 4).samples)


def table(robot: str, rows: dict) -> str:
    """A markdown table of ``rows``: ns per call (wall clock), operations, ratios to
    Pinocchio (the median of the per-round CPU-time ratios and their min–max, then the
    same of the wall clock; ns / ns where no rounds were recorded) and to AD."""
    lines = [f"| {robot} | ops ours | ops CasADi AD | C ns | CasADi AD C ns | Pinocchio C++ ns "
             "| ours/Pin (CPU) | ours/AD | Python ns | Pinocchio Python ns | ratio "
             "| ours/Pin (wall) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def cell(x, fmt="{:.0f}"):
        return "–" if x is None else fmt.format(x)

    for name, row in rows.items():
        ops = row["operations"]
        # a backend that disagrees with ours is reported, not timed (as kanegen bench does)
        bad = {b: e for b, e in row.get("error", {}).items() if not e <= TOLERANCE}
        ns = {b: t for b, t in row["ns"].items() if b not in bad}
        c, ad, pin = ns.get("jinja-c"), ns.get("casadi-ad-c"), ns.get("pinocchio-cpp")
        py, pinpy = ns.get("python-call"), ns.get("pinocchio-python")
        ratio = row.get("pinocchio_ratio") if pin else None
        lines.append("| " + " | ".join([
            name, cell(ops.get("jinja-c")), cell(ops.get("casadi-ad-c")), cell(c), cell(ad),
            cell(pin), _pin_ratio(ratio, "cpu", c, pin),
            cell(c / ad if c and ad else None, "{:.2f}"), cell(py), cell(pinpy),
            cell(py / pinpy if py and pinpy else None, "{:.2f}"),
            _pin_ratio(ratio, "wall", c, pin)]) + " |")
        lines += [f"mismatch: {name} {b} differs from ours by {e:.1e} (relative; "
                  f"tolerance {TOLERANCE:g}): not timed" for b, e in bad.items()]
    numpy_rows = [f"{name} {row['ns']['numpy-composition']:.0f} ns"
                  for name, row in rows.items() if "numpy-composition" in row["ns"]]
    if numpy_rows:
        lines += ["", "The numpy composition from Python (sim.rk4.*_numpy): "
                  + ", ".join(numpy_rows) + "."]
    return "\n".join(lines)


def _pin_ratio(ratio: dict | None, clock: str, ours: float | None,
               pin: float | None) -> str:
    if ratio is not None:
        return RatioStat(**ratio[clock]).format()
    return "–" if not (ours and pin) else f"{ours / pin:.2f}"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="Benchmark the derivative functions.")
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--repeats", type=int, default=5, help="repeats per round")
    parser.add_argument("--rounds", type=int, default=ROUNDS,
                        help="interleaved rounds of ours and Pinocchio's C++ loop")
    parser.add_argument("--no-pinocchio", action="store_true")
    parser.add_argument("--target-ms", type=float, default=20.0, help="length of a repeat")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--ad", nargs="*", default=list(AD_OF),
                        help="functions whose CasADi AD is timed (default: all)")
    parser.add_argument("--no-composed", action="store_true",
                        help="skip the rows of linearize, rk4_step, rk4_step_jacobian")
    args = parser.parse_args(argv)
    before = host.host()
    print(before.line())
    rows = run(args.robot, args.repeats, args.target_ms * 1e6, pinocchio=not args.no_pinocchio,
               ad=tuple(args.ad), composed=not args.no_composed, rounds=args.rounds)
    after = host.load()
    print(table(args.robot, rows))
    print(f"load after: {after[0]:.2f} {after[1]:.2f} {after[2]:.2f}")
    if args.json:
        document = {"host": before.as_dict(), "load_after": list(after), "rounds": args.rounds,
                    "rows": rows}
        atomic_write_text(args.json, json.dumps(document, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
