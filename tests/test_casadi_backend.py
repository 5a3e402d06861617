"""Tests of codegen/emit/backends/casadi/: SymPy → SX, serialized Functions, CasADi C."""

from __future__ import annotations

import ctypes
import functools
import os
import shutil
import subprocess
import sys
from pathlib import Path

import casadi
import numpy as np
import pytest
import sympy as sp
from conftest import default_params, evaluate, evaluator_of, model_of
from tolerances import assert_close

from codegen.emit.backends.casadi.generator import write_casadi
from codegen.emit.backends.casadi.sx import (
    CasadiConversionError,
    casadi_operations,
    to_casadi,
)
from codegen.emit.functions import FUNCTION_NAMES, dynamics_programs
from codegen.emit.pipeline import package_manifest
from codegen.emit.program import Argument, Program

ROOT = Path(__file__).resolve().parent.parent
ROBOTS = ("planar2", "puma560")
REL = 1e-12
STATES = 4


@functools.cache
def programs_of(robot: str) -> dict[str, Program]:
    return {p.name: p for p in dynamics_programs(model_of(robot))}


@functools.cache
def function_of(robot: str, name: str) -> casadi.Function:
    return to_casadi(programs_of(robot)[name])


def random_state(robot: str, rng: np.random.Generator) -> dict[str, np.ndarray]:
    model = model_of(robot)
    n = model.robot.dof
    state = {k: rng.uniform(-2.0, 2.0, n) for k in ("q", "qd", "qdd", "tau")}
    state["p"] = default_params(model)
    return state


def reference(robot: str, name: str, state: dict[str, np.ndarray]) -> np.ndarray:
    """The symbolic model evaluated by :meth:`DynamicsModel.lambdify`, flat row-major."""
    model = model_of(robot)
    values = evaluate(model, evaluator_of(robot), state["q"], state["qd"], state["qdd"],
                      state["p"])
    table = {
        "mass_matrix": values["M"],
        "coriolis_matrix": values["C"],
        "gravity": values["G"],
        "nonlinear_effects": values["h"],
        "inverse_dynamics": values["tau"],
    }
    if name == "forward_dynamics":
        return np.linalg.solve(values["M"], state["tau"] - values["h"])
    return table[name].reshape(-1)


def call(f: casadi.Function, program: Program, state: dict[str, np.ndarray]) -> np.ndarray:
    args = [state[arg.name] for arg, _ in program.inputs]
    return np.asarray(f(*args), dtype=float).reshape(-1)


def toy_program(exprs: list[sp.Expr], symbols: tuple[sp.Symbol, ...],
                assignments: tuple = (), shape: tuple[int, ...] | None = None) -> Program:
    return Program(
        name="toy",
        doc="A hand-written program.",
        inputs=((Argument("x", (len(symbols),)), symbols),),
        assignments=assignments,
        output=(Argument("y", shape or (len(exprs),)), tuple(exprs)),
    )


# ---------------------------------------------------------------------------
# Conversion
# ---------------------------------------------------------------------------


def test_supported_nodes_match_sympy():
    x, y = sp.symbols("x y", real=True)
    t = sp.Symbol("t0", real=True)
    exprs = [
        x + y - 3, -x * y, sp.Rational(3, 7) * x, sp.Float("0.1") * y, x**2, x**-3, x**5,
        sp.sqrt(x), 1 / sp.sqrt(x), x ** sp.Rational(1, 3), x**1.5, x**y,
        sp.sin(x), sp.cos(y), sp.tan(y), sp.exp(y), sp.log(x), sp.Abs(y), sp.sign(y),
        sp.sign(-x), sp.atan2(y, x), sp.pi * t, t * t, sp.Integer(7), sp.S.Zero,
    ]
    program = toy_program(exprs, (x, y), assignments=((t, x * y + 1),))
    f = to_casadi(program)
    point = {x: 1.3, y: -0.7}
    expected = [float(e.subs(t, x * y + 1).evalf(30, subs=point)) for e in exprs]
    actual = np.asarray(f([1.3, -0.7]), dtype=float).reshape(-1)
    assert_close(actual, expected, REL, "toy")
    assert f.name() == "toy" and f.name_in() == ["x"] and f.name_out() == ["y"]
    assert f.sparsity_out(0).is_dense() and f.size_out(0) == (len(exprs), 1)


def test_output_is_a_matrix_of_its_shape():
    """A 2 × 2 output of row-major expressions [x, 2x, 3y, 4y] is the matrix
    [[x, 2x], [3y, 4y]], not its transpose, nor a flat column."""
    x, y = sp.symbols("x y", real=True)
    program = toy_program([x, 2 * x, 3 * y, 4 * y], (x, y), shape=(2, 2))
    f = to_casadi(program, name="renamed")
    assert f.name() == "renamed" and f.size_out(0) == (2, 2)
    value = f([1.0, 10.0])
    np.testing.assert_array_equal(np.asarray(value), [[1, 2], [30, 40]])
    assert float(value[0, 1]) == 2 and float(value[1, 0]) == 30


def test_unsupported_node_is_named():
    x = sp.Symbol("x", real=True)
    with pytest.raises(CasadiConversionError, match="gamma"):
        to_casadi(toy_program([sp.gamma(x) + 1], (x,)))
    with pytest.raises(CasadiConversionError, match="free symbol z"):
        to_casadi(toy_program([x + sp.Symbol("z")], (x,)))


def test_shared_subtrees_convert_once():
    """e_{k+1} = sin(e_k) cos(e_k): a tree of 2^40 leaves, 120 distinct operations."""
    x = sp.Symbol("x", real=True)
    expr = x
    for _ in range(40):
        expr = sp.sin(expr) * sp.cos(expr)
    f = to_casadi(toy_program([expr], (x,)))
    assert casadi_operations(f) == 3 * 40
    value = 0.3
    for _ in range(40):
        value = np.sin(value) * np.cos(value)
    assert_close(np.asarray(f(0.3)).reshape(-1), [value], REL, "nested")


@pytest.mark.parametrize("name", FUNCTION_NAMES)
@pytest.mark.parametrize("robot", ROBOTS)
def test_function_matches_symbolic_model(robot, name, rng):
    program = programs_of(robot)[name]
    f = function_of(robot, name)
    assert f.name_in() == [arg.name for arg, _ in program.inputs]
    shape = program.output[0].shape
    assert f.size_out(0) == (shape if len(shape) == 2 else (program.output[0].size, 1))
    for _ in range(STATES):
        state = random_state(robot, rng)
        assert_close(call(f, program, state), reference(robot, name, state), REL,
                     f"{robot} {name}")


# ---------------------------------------------------------------------------
# Written files
# ---------------------------------------------------------------------------


def write(robot: str, folder: Path) -> list[Path]:
    programs = list(programs_of(robot).values())
    return write_casadi(programs, package_manifest(model_of(robot).robot, programs), folder)


@functools.cache
def written(robot: str, folder: Path) -> tuple[Path, ...]:
    return tuple(write(robot, folder))


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> dict[str, Path]:
    out = {}
    for robot in ROBOTS:
        folder = tmp_path_factory.mktemp(f"casadi_{robot}")
        written(robot, folder)
        out[robot] = folder
    return out


@pytest.mark.parametrize("robot", ROBOTS)
def test_written_file_names(robot, folders):
    names = [p.name for p in written(robot, folders[robot])]
    assert names == [f"{robot}_{n}.casadi" for n in FUNCTION_NAMES] + [
        f"{robot}_casadi.c", f"{robot}_casadi.h",
        f"{robot}_casadi_adapter.c", f"{robot}_casadi_adapter.h", "kg_common.h"]
    assert sorted(p.name for p in folders[robot].iterdir()) == sorted(names)


@pytest.mark.parametrize("robot", ROBOTS)
def test_serialized_functions_load_back(robot, folders, rng):
    state = random_state(robot, rng)
    for name, program in programs_of(robot).items():
        loaded = casadi.Function.load(str(folders[robot] / f"{robot}_{name}.casadi"))
        assert loaded.name() == name
        np.testing.assert_array_equal(call(loaded, program, state),
                                      call(function_of(robot, name), program, state))


@pytest.mark.parametrize("robot", ROBOTS)
def test_files_are_deterministic(robot, folders, tmp_path):
    again = write(robot, tmp_path)
    for path in again:
        assert path.read_bytes() == (folders[robot] / path.name).read_bytes(), path.name


GENERATE = """
import sys
from codegen.emit.backends.casadi.generator import write_casadi
from codegen.emit.functions import dynamics_programs
from codegen.emit.pipeline import package_manifest
from codegen.kane import derive
from codegen.loaders import load_robot
model = derive(load_robot("planar2"))
programs = dynamics_programs(model)
write_casadi(programs, package_manifest(model.robot, programs), sys.argv[1])
"""


def test_files_do_not_depend_on_hash_seed(tmp_path, folders):
    for seed in ("0", "4242"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(ROOT)}
        subprocess.run([sys.executable, "-c", GENERATE, str(tmp_path / seed)], env=env,
                       check=True, cwd=ROOT)
    for path in written("planar2", folders["planar2"]):
        expected = path.read_bytes()
        for seed in ("0", "4242"):
            assert (tmp_path / seed / path.name).read_bytes() == expected, (seed, path.name)


@pytest.mark.parametrize("robot", ROBOTS)
def test_casadi_c_has_no_mutable_static_state(robot, folders):
    """File-scope statics are const data or functions; nothing writable persists."""
    text = (folders[robot] / f"{robot}_casadi.c").read_text()
    statics = [line for line in text.splitlines() if line.lstrip().startswith("static")]
    assert statics
    for line in statics:
        assert line.startswith(("static const ", "static int casadi_f")), line


# ---------------------------------------------------------------------------
# Compilation
# ---------------------------------------------------------------------------


def compiler() -> str:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    return cc


WARNINGS = ["-Wall", "-Wextra", "-pedantic"]


def compile_object(cc: str, source: Path, extra: list[str]) -> Path:
    obj = source.with_suffix(".o")
    result = subprocess.run(
        [cc, "-std=c99", "-O2", "-fPIC", *WARNINGS, *extra, "-c", str(source), "-o", str(obj)],
        capture_output=True, text=True, cwd=source.parent)
    assert result.returncode == 0, result.stderr
    return obj


@pytest.mark.parametrize("robot", ROBOTS)
def test_c_compiles_and_matches(robot, folders, rng):
    """CasADi's C (-Wunused-parameter warnings allowed) and the adapter (-Werror) compile;
    the adapter's flat-array functions give the Function's numbers."""
    cc = compiler()
    folder = folders[robot]
    objects = [compile_object(cc, folder / f"{robot}_casadi.c", []),
               compile_object(cc, folder / f"{robot}_casadi_adapter.c", ["-Werror"])]
    library = folder / f"lib{robot}_casadi.so"
    subprocess.run([cc, "-shared", *map(str, objects), "-o", str(library), "-lm"], check=True)
    lib = ctypes.CDLL(str(library))
    state = random_state(robot, rng)
    for name, program in programs_of(robot).items():
        c_function = getattr(lib, f"{robot}_casadi_{name}")
        c_function.restype = None
        args = [np.ascontiguousarray(state[arg.name], dtype=float) for arg, _ in program.inputs]
        out = np.full(program.output[0].size, np.nan)
        c_function(*(a.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for a in [*args, out]))
        assert_close(out, call(function_of(robot, name), program, state), REL, f"C {name}")
