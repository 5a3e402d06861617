"""The JAX backend's fusion barriers (issue 31, :mod:`codegen.emit.backends.jax.fusion`).

- :func:`cuts` cuts after the last sine or cosine and every ``every`` assignments, and
  passes through each cut exactly the non-constant values assigned before it that
  something after it reads (checked against a straight line whose live sets are
  known by construction), and rejects a step below 1;
- the generated module's ``_kg_barrier`` returns its operands bit for bit (NaN, -0.0,
  float32 kept) under jit, vmap and grad, and stops XLA's CPU compiler from evaluating a
  value shared by many outputs once per kernel: a sin read by 24 outputs is computed
  once in the compiled HLO behind a barrier (and once more for the predicate's one
  element; its count without one is printed, not asserted: that is XLA's choice).

The values of the generated functions with their barriers are
``tests/test_jax_backend.py``'s (every function of planar2 and panda against the C).
"""

from __future__ import annotations

import importlib.util
import re

import numpy as np
import pytest
import sympy as sp
from generation import generate_into

from codegen.emit.backends.jax.fusion import cuts
from codegen.emit.backends.jax.printer import with_barriers
from codegen.emit.program import Program
from codegen.manifest import Argument

jax = pytest.importorskip("jax")
jnp = pytest.importorskip("jax.numpy")


def chain_program(n: int) -> tuple[Program, list[sp.Symbol]]:
    """x0 = sin(q0); x_k = x_{k-1} q1 + k for k < n, and the constant c = 2; outputs
    x_{n-1} and x0 + c: so after assignment k (< n - 1) exactly x_k is live, and x0
    too."""
    q = sp.symbols("q0 q1", real=True)
    xs = [sp.Symbol(f"x{k}", real=True) for k in range(n)]
    c = sp.Symbol("c", real=True)
    assignments = [(xs[0], sp.sin(q[0])), (c, sp.Integer(2))]
    assignments += [(xs[k], xs[k - 1] * q[1] + k) for k in range(1, n)]
    program = Program("f", "", ((Argument("q", (2,)), q),), tuple(assignments),
                      (Argument("out", (2,)), (xs[-1], xs[0] + c)))
    return program, xs


def test_cuts_pass_the_live_values_and_no_constant():
    program, xs = chain_program(30)
    found = cuts(program, every=10)
    # assignment k is x0, c, x1, x2, ...: index k >= 2 holds x_{k-1}
    assert sorted(found) == [0, 9, 19, 29]      # after the sine, then every 10
    assert found.pop(0) == (xs[0],)
    for k, live in found.items():
        assert live == (xs[0], xs[k - 1])
    body = tuple(f"line {k}" for k in range(len(program.assignments)))
    lines = with_barriers(program, body, every=10)
    assert lines[1] == "x0, = _kg_barrier(x0, )"
    assert lines[11] == "x0, x8, = _kg_barrier(x0, x8, )"
    assert len(lines) == len(program.assignments) + len(found) + 1
    assert cuts(program, every=100) == {0: (xs[0],)}
    with pytest.raises(ValueError, match="every must be at least 1"):
        cuts(program, every=0)


@pytest.fixture(scope="module")
def barrier(tmp_path_factory):
    """planar2's generated jax module's ``_kg_barrier``."""
    root = tmp_path_factory.mktemp("jax_fusion")
    generate_into(root, "planar2", backends=("jax",))
    path = root / "planar2" / "planar2_jax.py"
    spec = importlib.util.spec_from_file_location("planar2_jax_fusion_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._kg_barrier


def test_the_barrier_returns_its_operands_bit_for_bit(barrier):
    x = np.array([np.nan, -0.0, 1.5, -np.inf], dtype=np.float32)
    y = np.array([[-0.0, 2.0], [3.0, np.nan]])
    for f in (barrier, jax.jit(barrier)):
        a, b = f(jnp.asarray(x), jnp.asarray(y))
        assert a.dtype == jnp.float32 and a.shape == x.shape
        assert np.asarray(a).tobytes() == x.tobytes()
        assert np.asarray(b).tobytes() == jnp.asarray(y).tobytes()
    rows = jax.vmap(lambda v: barrier(v)[0])(jnp.asarray(y))
    assert np.asarray(rows).tobytes() == jnp.asarray(y).tobytes()
    grad = jax.grad(lambda t: jnp.sum(barrier(jnp.sin(t))[0] ** 2))(jnp.asarray(y[0]))
    assert np.allclose(grad, 2 * np.sin(y[0]) * np.cos(y[0]))


def sines(f, x) -> int:
    """The number of sine operations in the compiled HLO of ``f`` at ``x``."""
    return len(re.findall(r"\bsine\(", jax.jit(f).lower(x).compile().as_text()))


def test_a_shared_sine_behind_the_barrier_is_computed_once(barrier):
    def outputs(x, cut):
        s = jnp.sin(x[..., 0])
        if cut:
            (s,) = barrier(s)
        return jnp.stack([s * (k + 1.0) + x[..., 1] ** k for k in range(24)], axis=-1)

    x = jnp.asarray(np.random.default_rng(0).uniform(-1, 1, (64, 2)))
    np.testing.assert_array_equal(outputs(x, True), outputs(x, False))
    # once for the values, once more for the one element the cond's predicate reads
    assert sines(lambda v: outputs(v, True), x) <= 2
    print(f"sine ops without the barrier: {sines(lambda v: outputs(v, False), x)}")
