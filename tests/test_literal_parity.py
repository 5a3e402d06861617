"""Every backend evaluates every expression of the description grammar alike (issue 34).

A fuzzer writes two-joint robots whose every inertial and geometric entry is a random
expression of the grammar of :mod:`codegen.expressions` (integer, rational and float
literals, runtime and fixed parameters, ``+ - * / **``, unary minus, ``sqrt``,
``sin``, ``cos``, ``pi``), generates each through the C, numpy and CasADi backends, and
compares the three on random states to 1e-12 (relative to the result's scale). A
literal typed differently by a backend (C's integer division, an integer literal too
large for a C integer type, a Python ``int`` meeting a numpy scalar) shows as a
difference of order one. The expressions are wrapped so that each entry stays in its
physical range (masses in [1, 2), inertias isotropic, lengths in [-0.5, 0.5]).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from codegen.emit import generate
from codegen.expressions import ExpressionError, parse
from codegen.loaders import load_robot
from codegen.validation import RobotSpecError
from tests.generation import import_generated

#: Runtime parameters stay symbols in the generated code, so the literals combined with
#: them reach the printers; ``c`` is fixed (folded into numbers at generation).
PARAMETERS = {"a": (0.7, True), "b": (1.3, True), "c": (2.0, False)}
FUNCTIONS = {"mass_matrix": ("q",), "gravity": ("q",), "nonlinear_effects": ("q", "qd"),
             "inverse_dynamics": ("q", "qd", "qdd"), "forward_dynamics": ("q", "qd", "qdd"),
             "forward_kinematics": ("q",), "regressor": ("q", "qd", "qdd")}
LITERALS = st.one_of(
    st.integers(0, 12).map(str),
    st.sampled_from(["0.5", "2.5", "1e-3", "3.0", "10**9", "10**12", "2**40", "3**20",
                     "(1/2)", "(2/3)", "(7/3)", "pi"]),
)
LEAVES = st.one_of(LITERALS, st.sampled_from(list(PARAMETERS)))
EXPONENTS = st.sampled_from(["2", "3", "-1", "-2", "9", "(1/2)", "(-1/2)", "(1/3)", "(3/2)"])


def _node(children):
    return st.one_of(
        st.tuples(children, st.sampled_from("+-*/"), children).map(
            lambda t: f"({t[0]} {t[1]} {t[2]})"),
        st.tuples(children, EXPONENTS).map(lambda t: f"({t[0]})**{t[1]}"),
        children.map(lambda e: f"-({e})"),
        st.tuples(st.sampled_from(["sin", "cos"]), children).map(lambda t: f"{t[0]}({t[1]})"),
        children.map(lambda e: f"sqrt(1 + ({e})**2)"),
    )


EXPRESSIONS = st.recursive(LEAVES, _node, max_leaves=6)


def bounded(e: str, low: float, width: float) -> str:
    """``e`` mapped into [low, low + width): low + width s² / (1 + s²), s = e."""
    return f"{low} + {width} * ({e})**2 / (1 + ({e})**2)"


def centred(e: str) -> str:
    """``e`` mapped into [-0.5, 0.5]: s / (1 + s²)."""
    return f"({e}) / (1 + ({e})**2)"


def description(name: str, exprs: list[str]) -> str:
    """A two-joint TOML (axes z and y) whose 15 entries are the expressions ``exprs``."""
    params = "\n".join(f'{k} = {{ value = {v}, runtime = {str(r).lower()} }}'
                       for k, (v, r) in PARAMETERS.items())
    links = []
    for j, (axis, k) in enumerate((("[0, 0, 1]", 0), ("[0, 1, 0]", 7))):
        mass, inertia = bounded(exprs[k], 1, 1), bounded(exprs[k + 1], 0.1, 0.1)
        links.append(f"""
[[joints]]
name = "j{j}"
type = "revolute"
axis = {axis}
point = [{centred(exprs[k + 2])!r}, 0, {centred(exprs[k + 3])!r}]

[joints.link]
name = "l{j}"
mass = {mass!r}
com = [{centred(exprs[k + 4])!r}, {centred(exprs[k + 5])!r}, {centred(exprs[k + 6])!r}]
inertia = [[{inertia!r}, 0, 0], [0, {inertia!r}, 0], [0, 0, {inertia!r}]]
""".replace("'", '"'))
    return (f'name = "{name}"\ngravity = [0, 0, {bounded(exprs[14], -10, 1)!r}]\n'
            .replace("'", '"') + f"\n[parameters]\n{params}\n" + "".join(links)
            + f'\n[tool]\nposition = [0, 0, {centred(exprs[0])!r}]\n'.replace("'", '"'))


def evaluate(module, function: str, state: dict[str, np.ndarray], **kwargs) -> np.ndarray:
    return np.asarray(getattr(module, function)(*(state[k] for k in FUNCTIONS[function]),
                                                **kwargs))


@settings(max_examples=4, deadline=None, derandomize=True, database=None,
          phases=[Phase.explicit, Phase.generate],   # no shrinking: minutes per step
          suppress_health_check=[HealthCheck.function_scoped_fixture,
                                 HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(exprs=st.lists(EXPRESSIONS, min_size=15, max_size=15))
def test_backends_agree_on_random_expressions(tmp_path_factory, exprs):
    root = tmp_path_factory.mktemp("literals")
    path = root / "fuzz2.toml"
    path.write_text(description("fuzz2", exprs))
    try:
        robot = load_robot(str(path))
    except RobotSpecError:
        assume(False)   # out of range at the defaults (e.g. a denominator 0): rejected
    generate(robot, root / "out", derivatives=False)
    package = import_generated(root / "out", "fuzz2")
    if package.BACKEND != "c":
        pytest.skip("no C compiler")
    backends = {"c": package, "numpy": package.PACKAGE.numpy,
                "casadi": package.PACKAGE.casadi_c}
    rng = np.random.default_rng(7)
    for _ in range(3):
        state = dict(zip(("q", "qd", "qdd"), rng.uniform(-2, 2, (3, 2)), strict=True))
        params = {"a": rng.uniform(0.5, 1.5), "b": rng.uniform(0.5, 1.5)}
        for function in FUNCTIONS:
            takes = params if package.PACKAGE.manifest.function(function).has_params else {}
            values = {k: evaluate(m, function, state, **takes) for k, m in backends.items()}
            scale = max(1.0, float(np.max(np.abs(values["c"]))))
            for name in ("numpy", "casadi"):
                gap = float(np.max(np.abs(values[name] - values["c"])))
                assert gap <= 1e-12 * scale, (
                    f"{function}: {name} differs from C by {gap:.3g} (scale {scale:.3g}) "
                    f"on {exprs}")


@pytest.mark.parametrize("literal", ["10**20", "2**64", "3**41", "12345678901234567890123"])
def test_integer_literals_beyond_a_c_integer_type(tmp_path, literal):
    """An integer literal too large for C's widest integer type (e.g. from ``a * 10**20
    / 10**20`` not folded: ``a * 10**20`` alone) reaches the C as a double constant."""
    exprs = ["a"] * 15
    exprs[4] = f"a * {literal}"   # a com component (centred: s / (1 + s**2))
    exprs[1] = f"b * {literal} / ({literal} + 1)"   # an inertia: a rational, huge parts
    path = tmp_path / "big2.toml"
    path.write_text(description("big2", exprs))
    generate(load_robot(str(path)), tmp_path / "out", derivatives=False, backends=())
    package = import_generated(tmp_path / "out", "big2")
    if package.BACKEND != "c":
        pytest.skip("no C compiler")
    state = {"q": np.array([0.3, -0.7]), "qd": np.array([0.2, 0.1]),
             "qdd": np.array([-0.4, 0.9])}
    for function in FUNCTIONS:
        takes = ({"a": 0.9, "b": 1.1} if package.PACKAGE.manifest.function(function).has_params
                 else {})
        c, n = (evaluate(m, function, state, **takes) for m in (package, package.PACKAGE.numpy))
        np.testing.assert_allclose(c, n, rtol=1e-12, atol=1e-12, err_msg=function)


@pytest.mark.parametrize("text", ["a" + " * 10**60" * 6, "a / (10**60" + " * 10**60" * 5 + ")",
                                  "a * 1e300 * 1e300", "a * 1e200 + 1e200**2"])
def test_a_number_beyond_a_double_is_refused(text):
    """No backend can write a number beyond a double: one error naming the expression."""
    symbol = sp.Symbol("a")
    with pytest.raises(ExpressionError, match="overflows a double"):
        parse(text, {"a": symbol})
