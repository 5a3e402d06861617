"""A generated function is declared once: its :class:`~codegen.emit.function_spec.FunctionSpec`.

- No table outside the specs: the source of ``codegen/`` and ``sim/`` holds no literal
  collection (tuple, list, set, or a dict's keys and values together) with two or more
  generated-function names; such a table must be derived from
  :data:`codegen.emit.function_set.SPECS` instead. Checked on the AST, so strings in
  docstrings and single names (``package.function("regressor")``) are not tables.
- The specs say what is generated: every function of every checked-in package is a spec's
  (or a per-frame spec's ``<name>_<frame>``), with the spec's inputs and output shapes;
  a builder returning something else is refused.
- What the specs name exists (numeric references, Pinocchio's functions), and Pinocchio's
  calls as the specs describe them give the numeric references.
- The one LDLᵀ solves a system as numpy does.
"""

from __future__ import annotations

import ast
import importlib
import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from tolerances import assert_close

from codegen.emit import function_set
from codegen.emit.function_spec import Family, FunctionSpec, Output, standard_inputs
from codegen.emit.program import Argument, build_program
from codegen.ldlt import ldlt_factors, ldlt_solve
from codegen.model import Definitions
from codegen.symbols import vector

REPO = Path(__file__).resolve().parents[1]
NAMES = frozenset(s.name for s in function_set.SPECS)
#: The functions a fixed-base robot can have (the others are a floating base's alone).
FIXED = frozenset(s.name for f in function_set.FAMILIES if f.fixed for s in f.specs)
#: The literal tables allowed, (file, line's assigned name), and why.
ALLOWED = {
    # The runtime's contract (stdlib only, read by sim.simulate): law -> function name. The
    # control laws' specs take their names from it, so the names are declared there once.
    ("codegen/gains.py", "PROGRAMS"),
    # The same contract for the baselines (computed torque, PD + gravity).
    ("codegen/gains.py", "BASELINES"),
    # ... and for the kernel's adaptive FNTSM: the functions it calls (the C backend
    # renders it where a package has them).
    ("codegen/gains.py", "ADAPTIVE_FUNCTIONS"),
    # An A/B experiment's choice of the two functions its C harness times (tanh friction
    # in τ and q̈), not a table of the function set.
    ("sim/bench/ab_tanh.py", "FUNCTIONS"),
    # The runtime's hint for a package generated without derivatives names them (stdlib
    # only: the runtime cannot import the specs); checked against the specs below.
    ("sim/package_hints.py", "DERIVATIVE_FUNCTIONS"),
    # The adam comparison's map of kanegen's functions to adam's KinDynComputations
    # methods and their inputs (a third party's API, like the Pinocchio counterparts; the
    # compared subset is the bench's choice, not the function set).
    ("sim/bench/adam_models.py", "FUNCTIONS"),
    ("sim/bench/adam_models.py", "INPUTS"),
    ("sim/bench/adam_models.py", "whole"),
    ("sim/bench/adam_models.py", ""),
    # The ranking figures' display names and colours of a study's controllers: keyed by
    # law (the baselines' laws are named as their functions), not a table of functions.
    ("sim/sweep/ranking_figures.py", "LABELS"),
    ("sim/sweep/ranking_figures.py", "COLORS"),
}


def _assigned(tree: ast.Module) -> dict[int, str]:
    """Line → the name a module- or class-level assignment starting there binds."""
    out = {}
    for node in ast.walk(tree):
        if isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if isinstance(t, ast.Name):
                    for inner in ast.walk(node.value):
                        out.setdefault(getattr(inner, "lineno", node.lineno), t.id)
    return out


def function_tables(path: Path) -> list[tuple[int, str, list[str]]]:
    """(line, assigned name or "", names) of every literal in ``path`` holding two or more
    generated-function names (``__all__`` lists are exports, not tables)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    assigned = _assigned(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            items = [k for k in node.keys if k is not None] + list(node.values)
        elif isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            items = node.elts
        else:
            continue
        names = [e.value for e in items if isinstance(e, ast.Constant) and e.value in NAMES]
        target = assigned.get(node.lineno, "")
        if len(names) >= 2 and target != "__all__":
            found.append((node.lineno, target, names))
    return found


def test_no_function_table_outside_the_specs():
    offenders = []
    for folder in ("codegen", "sim"):
        for path in sorted((REPO / folder).rglob("*.py")):
            rel = path.relative_to(REPO).as_posix()
            for line, target, names in function_tables(path):
                if (rel, target) not in ALLOWED:
                    offenders.append(f"{rel}:{line} {target or '(inline)'} {names}")
    assert offenders == [], "derive these from codegen.emit.function_set.SPECS"


def test_the_runtimes_jacobian_frames_are_the_kinematics_frames():
    from codegen.kinematics import FRAMES
    from sim.package_hints import JACOBIAN_FRAMES

    assert JACOBIAN_FRAMES == FRAMES


def test_the_runtimes_derivative_names_are_the_derivative_family():
    from codegen.emit import function_set
    from sim.package_hints import DERIVATIVE_FUNCTIONS

    opt_in = [s.name for s in function_set.family("derivatives").specs]   # not the
    # contacts' (a package without contacts has derivatives without them)
    assert list(DERIVATIVE_FUNCTIONS) == opt_in


def test_the_check_finds_a_table(tmp_path):
    source = tmp_path / "table.py"
    source.write_text('X = {"mass_matrix": "crba", "gravity": "g"}\n'
                      'def f(n):\n    return n in ("gravity", "forward_dynamics")\n'
                      'Y = frozenset(("regressor",))\n__all__ = ["gravity", "regressor"]\n')
    assert function_tables(source) == [(1, "X", ["mass_matrix", "gravity"]),
                                       (3, "", ["gravity", "forward_dynamics"])]


def _frames(manifest: dict) -> set[str]:
    """Frames on request of a checked-in package: the suffixes of ``forward_kinematics_*``."""
    prefix = function_set.spec("forward_kinematics").name + "_"
    return {f["name"].removeprefix(prefix) for f in manifest["functions"]
            if f["name"].startswith(prefix)}


@pytest.mark.parametrize("folder", sorted(p.parent.name for p in
                                          (REPO / "generated").glob("*/manifest.json")))
def test_every_generated_function_is_its_spec(folder):
    manifest = json.loads((REPO / "generated" / folder / "manifest.json").read_text())
    # "n" is the velocity's size: the joints, and the free-flyer's six on a floating base
    n, frames = manifest["dof"] + (6 if manifest.get("floating") else 0), _frames(manifest)
    for f in manifest["functions"]:
        spec = next(s for s in function_set.SPECS if f["name"] == s.name or (
            s.per_frame and f["name"] in {f"{s.name}_{k}" for k in frames}))
        inputs = tuple(a["name"] for a in f["inputs"])
        assert inputs in (spec.inputs, (*spec.inputs, "p")), f["name"]
        outputs = [f["output"], *f.get("more_outputs", [])]
        assert [o["name"] for o in outputs] == [o.name for o in spec.outputs], f["name"]
        for out, declared in zip(outputs, spec.outputs, strict=True):
            assert len(out["shape"]) == len(declared.shape)
            for size, dim in zip(out["shape"], declared.shape, strict=True):
                assert (size == n) if dim == "n" else (isinstance(dim, str) or size == dim)
    order = [function_set.SPECS.index(function_set.spec(f["name"])) for f in manifest["functions"]
             if f["name"] in NAMES]
    assert order == sorted(order), "the manifest lists the functions in the specs' order"


def test_what_the_specs_name_exists():
    pin = pytest.importorskip("pinocchio")
    for spec in function_set.SPECS:
        if spec.reference is not None:
            module, attr = spec.reference.split(":")
            assert callable(getattr(importlib.import_module(module), attr)), spec.name
        if spec.pinocchio is not None:
            assert callable(getattr(pin, spec.pinocchio.python)), spec.name
            if spec.pinocchio.frame:
                assert hasattr(pin.ReferenceFrame, spec.pinocchio.frame), spec.name
        if spec.bench and spec.name in FIXED:
            assert spec.reference is not None, f"{spec.name} is benchmarked without a reference"
        if spec.bench and spec.name not in FIXED:   # a floating robot's reference: Pinocchio
            assert spec.pinocchio is not None, f"{spec.name} is benchmarked without a reference"
        if spec.differentiates is not None:
            primal, wrt = spec.differentiates
            assert set(wrt) <= set(function_set.spec(primal).inputs), spec.name


def _toy_family(shape) -> Family:
    spec = FunctionSpec("toy_square", "q squared.", ("q",), (Output("y", shape),))
    q = vector("q", 2)

    def build(robot) -> list:
        inputs = standard_inputs(q, vector("qd", 2), vector("qdd", 2), ())
        return [build_program(spec.name, spec.summary, inputs.of(spec), [],
                              Argument("y", (2,)), [x ** 2 for x in q])]
    return Family("toy", (spec,), build, source="robot")


def test_a_program_unlike_its_spec_is_refused():
    class Robot:
        dof = nv = 2
        frames = ()

    assert [p.name for p in _toy_family(("n",)).programs(Robot())] == ["toy_square"]
    with pytest.raises(ValueError, match="shape"):
        _toy_family((3,)).programs(Robot())
    with pytest.raises(ValueError, match="outputs"):
        _toy_family(("n", "n")).programs(Robot())


def test_one_ldlt_solves_as_numpy():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(4, 4))
    mass = a @ a.T + 4 * np.eye(4)
    mass[0, 3] = mass[3, 0] = 0.0   # an exact zero, kept
    b = rng.normal(size=4)
    defs = Definitions(prefix="t")
    x = ldlt_solve(ldlt_factors(sp.Matrix(mass), defs), list(b), defs)
    values: dict = {}
    for symbol, expr in defs.definitions:
        values[symbol] = float(expr.xreplace(values))
    solved = [float(sp.sympify(e).xreplace(values)) for e in x]
    assert np.allclose(solved, np.linalg.solve(mass, b), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("robot", ["planar2", "panda"])
def test_the_specs_pinocchio_calls_give_the_numeric_references(robot):
    """The bench's Pinocchio backend, which calls what the specs name (and converts as they
    say), against the numeric references the specs name, at the bench's states."""
    pytest.importorskip("pinocchio")
    from sim.bench.backends import Pinocchio, Unavailable
    from sim.bench.cases import CHECK, load_case

    case = load_case(robot, None, CHECK)
    backend, compared = Pinocchio(), []
    for name, function in case.functions.items():
        try:
            call = backend.callable(case, function, "python-call")
        except Unavailable:
            continue
        values = [backend.output(case, function, call(*case.args(function, k)))
                  for k in range(CHECK)]
        assert_close(values, case.references[name], 1e-9, name)
        compared.append(name)
    assert {s.name for s in function_set.SPECS if s.pinocchio is not None and s.bench
            and s.name in FIXED} == set(compared)
