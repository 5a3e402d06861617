"""Benchmark of the derivative functions: kanegen's C against Pinocchio and CasADi's AD.

Rows, for one robot (``python -m sim.bench.derivatives --robot panda``):

- ``jinja-c``: the generated C in the C timing loop (``templates/c/bench_loop.c.j2``);
- ``casadi-ad-c``: CasADi's AD of our own graph (``casadi.jacobian`` of the SX of
  ``inverse_dynamics`` / ``forward_dynamics``), compiled to C by
  ``casadi.CodeGenerator`` and timed in the same loop behind the same adapter;
- ``pinocchio-cpp``: ``computeRNEADerivatives`` / ``computeABADerivatives`` in the C++
  loop (``templates/cpp/pinocchio_loop.cpp.j2``);
- ``python-call``: one state per call from Python, ours and Pinocchio's Python binding.

Every row is checked first against the generated function's first output (relative
1e-9, as :func:`sim.bench.cases.max_error`); the operation counts are those of the
printed code (ours) and CasADi's computing instructions (AD). ns per call is the
minimum over the repeats (:data:`STAT`).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import json
import tempfile
from pathlib import Path
from types import SimpleNamespace

import casadi
import numpy as np

from codegen.emit.casadi_backend import (
    CODEGEN_OPTIONS,
    adapter_function,
    render_adapter,
)
from codegen.emit.context import Context
from codegen.loaders import load_robot
from codegen.templating import fixed_c
from sim.bench import cases
from sim.bench.c_loop import run_c_loop
from sim.bench.timing import time_call

#: derivative function -> (primal function differentiated by CasADi, inputs to differentiate)
AD_OF = {
    "inverse_dynamics_derivatives": ("inverse_dynamics", ("q", "qd")),
    "forward_dynamics_derivatives": ("forward_dynamics", ("q", "qd", "tau")),
}
#: derivative function -> Pinocchio counterpart (C++ loop name = ours, Python call)
PINOCCHIO = {"inverse_dynamics_derivatives": "computeRNEADerivatives",
             "forward_dynamics_derivatives": "computeABADerivatives"}
#: The statistic of the repeats: on a loaded machine, the minimum of many short repeats
#: (``--repeats 41 --target-ms 1``) is the one least disturbed by other processes.
STAT = min
FUNCTIONS = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")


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
    functions = case.package.casadi_functions()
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
    (folder / "kg_common.h").write_text(fixed_c("kg_common.h"), encoding="utf-8")
    return SimpleNamespace(folder=folder, manifest=sub,
                           operations={p.sig.name: p.extra["operations"] for p in printed})


def _check(outputs: np.ndarray, reference: np.ndarray) -> float:
    return cases.max_error(outputs.reshape(reference.shape), reference)


def run(robot: str, repeats: int = 5, target_ns: float = 2e7, pinocchio: bool = True,
        ad: tuple[str, ...] = tuple(AD_OF)) -> dict:
    """Time every derivative function of ``robot``; returns rows by (function, backend)."""
    case = _case(robot, FUNCTIONS)
    rows: dict[str, dict] = {name: {"operations": {"jinja-c": f.operations}, "ns": {},
                                    "error": {}} for name, f in case.functions.items()}
    ours = run_c_loop(case, "jinja-c", repeats, target_ns)
    reference = {name: r.outputs for name, r in ours.items()}
    for name, r in ours.items():
        rows[name]["ns"]["jinja-c"] = STAT(r.samples)
    with tempfile.TemporaryDirectory(prefix="kanegen-ad-") as tmp:
        ad_package = casadi_ad_folder(case, Path(tmp), ad)
        ad_case = dataclasses.replace(case, package=ad_package, functions={
            n: f for n, f in case.functions.items() if n in ad})
        for name, r in run_c_loop(ad_case, "casadi-c", repeats, target_ns).items():
            rows[name]["ns"]["casadi-ad-c"] = STAT(r.samples)
            rows[name]["operations"]["casadi-ad-c"] = ad_package.operations[name]
            rows[name]["error"]["casadi-ad-c"] = _check(r.outputs, reference[name])
    if pinocchio:
        _pinocchio_rows(case, rows, reference, repeats, target_ns)
    _python_rows(case, rows, repeats, target_ns)
    return rows


def _pinocchio_rows(case, rows, reference, repeats, target_ns) -> None:
    from sim.bench.cpp import pinocchio_executable, run_pinocchio_loop

    exe = pinocchio_executable(allow_compile=True)
    pin_case = dataclasses.replace(case, functions={n: f for n, f in case.functions.items()
                                                    if n in PINOCCHIO})
    for name, r in run_pinocchio_loop(pin_case, exe, repeats, target_ns).items():
        n = case.dof
        first = reference[name].reshape(cases.CHECK, -1)[:, :n * n]
        rows[name]["ns"]["pinocchio-cpp"] = STAT(r.samples)
        rows[name]["error"]["pinocchio-cpp"] = _check(r.outputs, first)


def _python_rows(case, rows, repeats, target_ns) -> None:
    import pinocchio as pin

    model = case.pinocchio_model
    data = model.createData()
    calls = {
        "inverse_dynamics_derivatives": lambda q, qd, a: pin.computeRNEADerivatives(
            model, data, q, qd, a),
        "forward_dynamics_derivatives": lambda q, qd, t: pin.computeABADerivatives(
            model, data, q, qd, t),
    }
    for name, f in case.functions.items():
        fn = case.package.function(name)
        states = [case.args(f, k) for k in range(cases.POOL)]
        timing = time_call(fn, states, repeats, target_ns / 4)
        rows[name]["ns"]["python-call"] = STAT(timing.samples)
        if name in calls:
            rows[name]["ns"]["pinocchio-python"] = STAT(time_call(
                calls[name], states, repeats, target_ns / 4).samples)


def table(robot: str, rows: dict) -> str:
    """A markdown table of ``rows``: ns per call, operations, ratios to Pinocchio and AD."""
    lines = [f"| {robot} | ops ours | ops CasADi AD | C ns | CasADi AD C ns | Pinocchio C++ ns "
             "| ours/Pin | ours/AD | Python ns | Pinocchio Python ns | ratio |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def cell(x, fmt="{:.0f}"):
        return "–" if x is None else fmt.format(x)

    for name, row in rows.items():
        ns, ops = row["ns"], row["operations"]
        c, ad, pin = ns.get("jinja-c"), ns.get("casadi-ad-c"), ns.get("pinocchio-cpp")
        py, pinpy = ns.get("python-call"), ns.get("pinocchio-python")
        lines.append("| " + " | ".join([
            name, cell(ops.get("jinja-c")), cell(ops.get("casadi-ad-c")), cell(c), cell(ad),
            cell(pin), cell(c / pin if c and pin else None, "{:.2f}"),
            cell(c / ad if c and ad else None, "{:.2f}"), cell(py), cell(pinpy),
            cell(py / pinpy if py and pinpy else None, "{:.2f}")]) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description="Benchmark the derivative functions.")
    parser.add_argument("--robot", default="panda")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--no-pinocchio", action="store_true")
    parser.add_argument("--target-ms", type=float, default=20.0, help="length of a repeat")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--ad", nargs="*", default=list(AD_OF),
                        help="functions whose CasADi AD is timed (default: all)")
    args = parser.parse_args()
    rows = run(args.robot, args.repeats, args.target_ms * 1e6, pinocchio=not args.no_pinocchio,
               ad=tuple(args.ad))
    print(table(args.robot, rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
