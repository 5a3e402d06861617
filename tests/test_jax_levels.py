"""The JAX backend's levelled form (issue 31, :mod:`codegen.emit.backends.jax.levels`).

- :func:`levels` of a small program: its nodes by level (an operation's level one more
  than its operands' highest), identical nodes once, and the schedule evaluated by a
  plain numpy loop (independent of JAX) equals the program's expressions evaluated by
  SymPy; a solve epilogue's row sweeps give L D Lᵀ x = b; a construct it does not
  evaluate (``jax.numpy.select`` of a Piecewise) gives None;
- :func:`pays`: the form is emitted where its outputs have more entries than twice its
  vector operations (planar2's are too narrow: the fixture lowers the rule to get them);
- the generated module takes the levelled form on ``FEW`` states or fewer and the
  straight line on more (read from the jaxprs: the straight line's barriers are
  ``cond``\\ s); on planar2 the two forms agree to 1e-13 (XLA contracts multiply-adds
  as it fuses), float32 included;
  under ``jax.vmap`` (the ``custom_vmap`` rule: the straight line on the mapped batch),
  ``jax.jit``, ``jax.grad`` and ``jax.jacfwd`` of one state the values and derivatives
  are the straight line's (to 1e-13: XLA contracts each compiled graph its own way).

solo12's mass matrix (levelled) on one state against adam:
``tests/test_adam_parity.py``.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
import sympy as sp
from generation import generate_into

from codegen.emit.backends.jax import levels as levels_module
from codegen.emit.backends.jax.levels import levels, pays
from codegen.emit.backends.jax.printer import PRINTER
from codegen.emit.program import Program, Solve
from codegen.manifest import Argument

jax = pytest.importorskip("jax")
jnp = pytest.importorskip("jax.numpy")

OPERATIONS = {"lambda a, b: a + b": np.add, "lambda a, b: a - b": np.subtract,
              "lambda a, b: a * b": np.multiply, "lambda a, b: a / b": np.divide,
              "lambda a: -a": np.negative, "lambda a0: jax.numpy.sin(a0)": np.sin,
              "lambda a0: jax.numpy.cos(a0)": np.cos}


def evaluate(form, *inputs):
    """The outputs of ``form`` on ``inputs`` (1-D arrays), by numpy, level by level."""
    values = np.concatenate([*inputs, np.asarray(form.constants, float)])
    for step in form.steps:
        values = np.concatenate([values, *(OPERATIONS[op](*(values[list(i)] for i in operands))
                                           for op, operands in step)])
    return [values[list(out)] for out in form.outputs]


def test_levels_of_a_small_program_evaluate_its_expressions():
    q = sp.symbols("q0 q1", real=True)
    x = sp.symbols("x0:3", real=True)
    assignments = ((x[0], sp.sin(q[0])), (x[1], x[0] * q[1] + 1), (x[2], sp.sin(q[0]) - q[1]))
    outputs = (x[1], x[0] + 2 * q[1], x[2], 0)
    program = Program("f", "", ((Argument("q", (2,)), q),), assignments,
                      (Argument("out", (4,)), outputs))
    form = levels(program, PRINTER.doprint)
    assert form.inputs == ("q",) and form.widths == (2,) and form.shapes == ((4,),)
    # printed: x1 = 1 + q1*x0, x2 = -q1 + sin(q0), x0 + 2*q1. Level 1: sin(q0) (once: x0
    # and x2 print it alike), -q1, 2*q1; level 2: q1*x0, x0 + 2*q1, -q1 + sin(q0);
    # level 3: 1 + q1*x0
    assert [sum(len(o[0]) for _, o in step) for step in form.steps] == [3, 3, 1]
    assert form.operations == 7
    assert [len(o[0]) for op, o in form.steps[0] if "sin" in op] == [1]
    values = np.array([0.7, -1.3])
    at = dict(zip(q, values, strict=True))
    at.update({x[0]: np.sin(0.7)})
    at.update({x[1]: float(x[0].subs(at) * values[1] + 1), x[2]: np.sin(0.7) - values[1]})
    expected = [float(sp.sympify(e).subs(at)) for e in outputs]
    np.testing.assert_allclose(evaluate(form, values)[0], expected, rtol=1e-15, atol=0)


def test_a_solve_epilogue_solves_ldlt():
    """B = (b0, b1), L = [[1, 0], [l, 1]], D⁻¹ = (d0, d1): x = (L D Lᵀ)⁻¹ b, scale −1."""
    b = sp.symbols("b0 b1", real=True)
    low, d0, d1 = sp.symbols("l d0 d1", real=True)
    program = Program("f", "", ((Argument("u", (5,)), (*b, low, d0, d1)),), (),
                      (Argument("out", (2,)), b),
                      solves=(Solve((0,), (low,), (d0, d1), -1),))
    form = levels(program, PRINTER.doprint)
    u = np.array([0.3, -1.1, 0.4, 2.0, 0.5])
    lower = np.array([[1.0, 0.0], [u[2], 1.0]])
    m = lower @ np.diag(1 / u[3:]) @ lower.T
    np.testing.assert_allclose(evaluate(form, u)[0], -np.linalg.solve(m, u[:2]), rtol=1e-14)


def test_a_construct_it_does_not_evaluate_gives_none():
    q = sp.Symbol("q0", real=True)
    program = Program("f", "", ((Argument("q", (1,)), (q,)),), (),
                      (Argument("out", (1,)), (sp.Piecewise((q, q > 0), (0, True)),)))
    assert levels(program, PRINTER.doprint) is None


def test_the_form_pays_for_wide_outputs_only():
    """Four entries of one product each (one vector operation) pay; the small program of
    the first test (four entries, six vector operations) does not."""
    q = sp.symbols("q0:4", real=True)
    wide = Program("f", "", ((Argument("q", (4,)), q),), (),
                   (Argument("out", (4,)), tuple(2 * x for x in q)))
    form = levels(wide, PRINTER.doprint)
    assert (form.output_entries, form.vector_operations) == (4, 1) and pays(form)
    assert not pays(form, outputs_per_operation=4)
    x = sp.symbols("x0:3", real=True)
    narrow = Program("f", "", ((Argument("q", (2,)), q[:2]),),
                     ((x[0], sp.sin(q[0])), (x[1], x[0] * q[1] + 1)),
                     (Argument("out", (2,)), (x[1], x[0] + 2 * q[1])))
    form = levels(narrow, PRINTER.doprint)
    assert form.vector_operations > 1 and not pays(form)


@pytest.fixture(scope="module")
def planar2(tmp_path_factory):
    """planar2's jax module with every function's levelled form (the rule lowered to
    0; x64 on for this module)."""
    before = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    root = tmp_path_factory.mktemp("jax_levels")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(levels_module, "OUTPUTS_PER_OPERATION", 0)
        generate_into(root, "planar2", backends=("jax",))
    path = root / "planar2" / "planar2_jax.py"
    spec = importlib.util.spec_from_file_location("planar2_jax_levels", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    yield module
    jax.config.update("jax_enable_x64", before)


def uses_straight_line(f, *args) -> bool:
    """Whether the jaxpr of ``f`` on ``args`` has the straight line's barriers."""
    return " cond[" in str(jax.make_jaxpr(f)(*args))


def test_few_states_take_the_levelled_form_and_more_the_straight_line(rng, planar2):
    j = planar2
    n = j.DOF
    for states in range(1, j.FEW + 2):
        batch = () if states == 1 else (states,)
        q, qd, tau = (rng.uniform(-1.5, 1.5, (*batch, n)) for _ in range(3))
        assert uses_straight_line(j.forward_dynamics, q, qd, tau) == (states > j.FEW)
        levelled = j.forward_dynamics(q, qd, tau)
        straight = j._forward_dynamics_plain(q, qd, tau, jnp.asarray(j.DEFAULTS))
        np.testing.assert_allclose(levelled, straight, rtol=1e-13, atol=1e-13)
        low = j.forward_dynamics(*(x.astype(np.float32) for x in (q, qd, tau)))
        assert low.dtype == jnp.float32
        np.testing.assert_allclose(low, straight, rtol=2e-4, atol=2e-4)


def test_vmap_jit_and_derivatives_of_one_state_are_the_straight_lines(rng, planar2):
    j = planar2
    n = j.DOF
    p = jnp.asarray(j.DEFAULTS)
    q, qd, tau = (rng.uniform(-1.5, 1.5, (6, n)) for _ in range(3))
    mapped = jax.jit(jax.vmap(j.forward_dynamics))
    assert uses_straight_line(jax.vmap(j.forward_dynamics), q, qd, tau)
    np.testing.assert_allclose(mapped(q, qd, tau), j.forward_dynamics(q, qd, tau),
                               rtol=1e-13, atol=1e-13)
    # an unmapped input broadcast against mapped ones, and nested maps
    twice = jax.vmap(jax.vmap(j.inverse_dynamics, (0, 0, None)), (0, 0, None))
    q2, qd2 = q.reshape(2, 3, n), qd.reshape(2, 3, n)
    np.testing.assert_allclose(twice(q2, qd2, tau[0]), j.inverse_dynamics(q2, qd2, tau[0]),
                               rtol=1e-13, atol=1e-13)
    one = (q[0], qd[0], tau[0])
    assert not uses_straight_line(jax.jit(j.forward_dynamics), *one)
    for argnum in range(3):
        ours = jax.jit(jax.jacfwd(j.forward_dynamics, argnum))(*one)
        plain = jax.jit(jax.jacfwd(j._forward_dynamics_plain, argnum))(*one, p)
        np.testing.assert_allclose(ours, plain, rtol=1e-13, atol=1e-13)
    grad = jax.jit(jax.grad(lambda m2: jnp.sum(j.inverse_dynamics(*one, m2=m2) ** 2)))(45.0)
    plain = jax.jit(jax.grad(lambda m2: jnp.sum(j._inverse_dynamics_plain(
        *one, p.at[j.PARAMETERS.index("m2")].set(m2)) ** 2)))(45.0)
    assert float(grad) == pytest.approx(float(plain), rel=1e-13)
