"""The JAX backend (issue 31): ``<robot>_jax.py``, pure jax.numpy functions.

- Every function of planar2 and panda equals the C backend's in float64 (relative
  1e-12 of the output's largest entry), on one state and on a batch of shape (3, 4),
  with an unbatched input broadcast against batched ones; under ``jax.jit`` and
  ``jax.vmap`` too; float32 in gives float32 out within :data:`FLOAT32`.
- ``PACKAGE.jax`` is the lazy view of a package generated with ``backends=("jax",)``.
- Panda's inverse and forward dynamics are ``jax.custom_jvp`` functions: ``jax.jacfwd``
  and ``jax.grad`` of τ and q̈ equal the generated derivatives (the C's) and central
  differences; the tangent in a runtime parameter (panda's g, planar2's m2) is the
  function's own forward-mode derivative and equals a central difference.

x64 is switched on for this module only (the generated module never changes JAX's
configuration).
"""

from __future__ import annotations

import importlib
import importlib.util

import numpy as np
import pytest
from generation import generate_into, import_generated

jax = pytest.importorskip("jax")
jnp = pytest.importorskip("jax.numpy")

#: float32 against the C's float64: relative to the output's largest entry (float32's
#: epsilon is 1.2e-7; the straight lines of panda are a few thousand operations deep).
FLOAT32 = 2e-4
#: float64 against the C (which fuses multiply-adds): relative to the largest entry.
FLOAT64 = 1e-12
#: Central differences of step H: truncation ~H², rounding ~eps/H.
H = 1e-5
BATCH = (3, 4)


@pytest.fixture(scope="module", autouse=True)
def x64():
    before = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", before)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    root = tmp_path_factory.mktemp("jax")
    generate_into(root, "planar2", backends=("jax",))   # the C of the checked-in planar2
    generate_into(root, "panda", backends=("jax",))     # with its derivatives
    return root


@pytest.fixture(scope="module")
def planar2_derivatives(tmp_path_factory):
    """planar2's jax module generated with the derivatives (read from its file)."""
    root = tmp_path_factory.mktemp("jax_derivatives")
    generate_into(root, "planar2", backends=("jax",), derivatives=True)
    return module_of(root / "planar2" / "planar2_jax.py")


def module_of(path):
    spec = importlib.util.spec_from_file_location(f"{path.stem}_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def planar2(root):
    """The generated planar2 package (its C compiled, or found in the cache)."""
    return import_generated(root, "planar2").PACKAGE


@pytest.fixture(scope="module")
def panda(root):
    """(jax module of the generated panda, the checked-in panda's package): the jax
    module read from its file (no second build of panda's C)."""
    package = importlib.import_module("generated.panda").PACKAGE
    module = module_of(root / "panda" / "panda_jax.py")
    assert (root / "panda" / "manifest.json").read_bytes() == (
        package.folder / "manifest.json").read_bytes()
    return module, package


def random_input(rng, arg, batch=()):
    """A valid random value of input ``arg``: joint values, or gains (positive, φ > 0;
    the baselines' [kp, kd], 2n, positive)."""
    if arg.name == "gains" and arg.size % 2 == 0:   # PDGains: 2n (the paper's 4n + 5 is odd)
        return rng.uniform(1.0, 5.0, (*batch, arg.size))
    if arg.name == "gains":
        n = (arg.size - 5) // 4
        one = np.concatenate([rng.uniform(1.0, 5.0, 3 * n), rng.uniform(0.5, 1.0, n),
                              [5.0, 3.0, 3.0, 0.0, 1.0]])
        return np.broadcast_to(one, (*batch, arg.size)).copy()
    if arg.name == "pi":
        return rng.uniform(0.5, 2.0, (*batch, arg.size))
    return rng.uniform(-1.5, 1.5, (*batch, arg.size))


def close(ours, reference, tol, what):
    ours, reference = np.asarray(ours), np.asarray(reference)
    assert ours.shape == reference.shape, what
    scale = max(1.0, float(np.abs(reference).max(initial=0.0)))
    error = float(np.abs(ours - reference).max(initial=0.0))
    assert error <= tol * scale, f"{what}: {error:.3g} > {tol:g} x {scale:.3g}"


def each(result):
    return result if isinstance(result, tuple) else (result,)


def check_every_function(rng, module, package, jitted_only=None):
    """Each function of ``module`` against ``package``'s C; under ``jax.jit`` only those
    of ``jitted_only`` (None: all; XLA's compile of panda's larger functions takes
    seconds to a minute each on 2 cores)."""
    for f in package.manifest.functions:
        c, j = getattr(package.c, f.name), getattr(module, f.name)
        single = [random_input(rng, a) for a in f.positional]
        batched = [random_input(rng, a, BATCH) for a in f.positional]
        # the first input unbatched: broadcast against the others
        mixed = [single[0], *batched[1:]] if len(f.positional) > 1 else batched
        for args in (single, batched, mixed):
            reference = each(c(*args))
            for ours, ref in zip(each(j(*args)), reference, strict=True):
                close(ours, ref, FLOAT64, f.name)
                assert ours.dtype == jnp.float64
        results = [each(jax.vmap(jax.vmap(j))(*batched))] if batched else []
        if jitted_only is None or f.name in jitted_only:
            results.append(each(jax.jit(j)(*batched)))
        for result in results:
            for ours, ref in zip(result, each(c(*batched)), strict=True):
                close(ours, ref, FLOAT64, f"{f.name} (vmap, jit)")
        if batched:
            low = each(j(*(a.astype(np.float32) for a in batched)))
        else:   # the parameters alone: p gives the dtype
            low = each(j(p=np.asarray(module.DEFAULTS, np.float32)))
        for ours, ref in zip(low, each(c(*batched)), strict=True):
            assert ours.dtype == jnp.float32, f.name
            close(ours, ref, FLOAT32, f"{f.name} (float32)")


def test_every_planar2_function_equals_the_c(rng, planar2):
    assert planar2.jax.__name__ == "planar2.planar2_jax"   # the lazy view
    check_every_function(rng, planar2.jax, planar2)


def test_every_panda_function_equals_the_c(rng, panda):
    check_every_function(rng, *panda, jitted_only=("mass_matrix", "gravity",
                                                   "inverse_dynamics", "jacobian_world"))


def test_runtime_parameters_by_name_or_as_p(rng, planar2):
    j = planar2.jax
    q, qd, qdd = (random_input(rng, planar2.manifest.functions[0].inputs[0]) for _ in range(3))
    p = np.array(j.DEFAULTS) * 1.1
    named = dict(zip(j.PARAMETERS, p, strict=True))
    expected = planar2.c.inverse_dynamics(q, qd, qdd, p=p)
    close(j.inverse_dynamics(q, qd, qdd, p=p), expected, FLOAT64, "p")
    close(j.inverse_dynamics(q, qd, qdd, **named), expected, FLOAT64, "by name")
    close(j.inverse_dynamics(q, qd, qdd, m2=45.0), j.inverse_dynamics(q, qd, qdd), FLOAT64,
          "a default given")
    with pytest.raises(TypeError, match="either as p or by name"):
        j.inverse_dynamics(q, qd, qdd, m2=1.0, p=p)
    with pytest.raises(ValueError, match=r"q must have shape \(2,\) or \(\.\.\., 2\)"):
        j.inverse_dynamics(q[:1], qd, qdd)


def test_gradient_in_a_runtime_mass_equals_a_central_difference(rng, planar2):
    j = planar2.jax
    q, qd, qdd = (rng.uniform(-1.5, 1.5, (*BATCH, 2)) for _ in range(3))
    target = rng.normal(size=(*BATCH, 2))

    def loss(m2):
        return jnp.sum((j.inverse_dynamics(q, qd, qdd, m2=m2) - target) ** 2)

    grad = jax.grad(loss)(45.0)
    difference = (loss(45.0 + H) - loss(45.0 - H)) / (2 * H)
    assert abs(grad - difference) <= 1e-8 * max(1.0, abs(difference))
    assert jax.jit(jax.grad(loss))(45.0) == pytest.approx(float(grad), rel=1e-12)


def central(f, x, h=H):
    """Central-difference Jacobian of ``f`` (to a vector) at the vector ``x``."""
    columns = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        columns.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(columns, axis=-1)


def test_panda_dynamics_differentiate_by_the_generated_derivatives(rng, panda):
    j, package = panda
    n = package.manifest.dof
    q, qd, qdd, tau = (rng.uniform(-1.5, 1.5, n) for _ in range(4))
    for name in ("inverse_dynamics", "forward_dynamics"):
        assert "custom_jvp_call" in str(jax.make_jaxpr(getattr(j, name))(q, qd, qdd))
    dtau = package.c.inverse_dynamics_derivatives(q, qd, qdd)
    jacobians = jax.jacfwd(j.inverse_dynamics, argnums=(0, 1, 2))(q, qd, qdd)
    for ours, ref in zip(jacobians, (*dtau, package.c.mass_matrix(q)), strict=True):
        close(ours, ref, FLOAT64, "dtau")
    dqdd = package.c.forward_dynamics_derivatives(q, qd, tau)
    jacobians = jax.jacfwd(j.forward_dynamics, argnums=(0, 1, 2))(q, qd, tau)
    for ours, ref in zip(jacobians, dqdd, strict=True):
        close(ours, ref, FLOAT64, "dqdd")
    for k, x in enumerate((q, qd, tau)):
        def f(y, k=k):
            args = [q, qd, tau]
            args[k] = y
            return package.c.forward_dynamics(*args)
        close(jacobians[k], central(f, x), 1e-8, f"dqdd d{k} (central)")
    # reverse mode through the custom_jvp, batched
    qb, qdb, taub = (rng.uniform(-1.5, 1.5, (*BATCH, n)) for _ in range(3))
    grad = jax.grad(lambda t: jnp.sum(j.forward_dynamics(qb, qdb, t) ** 2))(taub)
    fd = package.c.forward_dynamics_derivatives(qb, qdb, taub)[2]
    qdd_b = package.c.forward_dynamics(qb, qdb, taub)
    close(grad, 2 * np.einsum("...ij,...i->...j", fd, qdd_b), FLOAT64, "grad tau")
    grad = jax.grad(lambda x: jnp.sum(j.inverse_dynamics(x, qdb, qb) ** 2))(qb)
    dtau_dq = package.c.inverse_dynamics_derivatives(qb, qdb, qb)[0]
    close(grad, 2 * np.einsum("...ij,...i->...j", dtau_dq, package.c.inverse_dynamics(
        qb, qdb, qb)), FLOAT64, "grad q")
    # a runtime parameter: forward mode on the function itself
    g = package.manifest.param_defaults[0]
    dg = jax.jacfwd(lambda g: j.forward_dynamics(q, qd, tau, g=g))(g)
    close(dg, central(lambda x: package.c.forward_dynamics(q, qd, tau, g=float(x[0])),
                      np.array([g]))[..., 0], 1e-8, "dqdd/dg")


def test_planar2_differentiates_its_own_program(rng, planar2):
    """Without generated derivatives (and no levelled form: planar2's q̈ is too narrow
    for it to pay), autodiff of the straight line, no custom_jvp."""
    j = planar2.jax
    q, qd, tau = (rng.uniform(-1.5, 1.5, 2) for _ in range(3))
    assert not hasattr(j, "_forward_dynamics_LEVELS")
    assert "custom_jvp_call" not in str(jax.make_jaxpr(j.forward_dynamics)(q, qd, tau))
    ours = jax.jacfwd(j.forward_dynamics)(q, qd, tau)
    close(ours, central(lambda x: planar2.c.forward_dynamics(x, qd, tau), q), 1e-8, "dqdd/dq")


def test_custom_jvp_equals_autodiff_of_the_straight_line_under_jit(rng, planar2,
                                                                    planar2_derivatives):
    """planar2 with its derivatives: jit(grad) and jit(jacfwd) through the custom_jvp
    equal autodiff of the plain program, the C's values and central differences; and a
    tangent in m2 goes through the function's own derivative."""
    j = planar2_derivatives
    q, qd, qdd = (rng.uniform(-1.5, 1.5, (*BATCH, 2)) for _ in range(3))
    for name in ("inverse_dynamics", "forward_dynamics"):
        assert "custom_jvp_call" in str(jax.make_jaxpr(getattr(j, name))(q, qd, qdd))
        plain = getattr(j, f"_{name}_plain")
        p = jnp.asarray(j.DEFAULTS)
        for argnum in range(3):
            custom = jax.jit(jax.vmap(jax.vmap(jax.jacfwd(getattr(j, name), argnum))))
            auto = jax.vmap(jax.vmap(jax.jacfwd(plain, argnum), (0, 0, 0, None)),
                            (0, 0, 0, None))
            close(custom(q, qd, qdd), auto(q, qd, qdd, p), FLOAT64, f"{name} d{argnum}")
    dtau_dq = j.inverse_dynamics_derivatives(q, qd, qdd)[0]
    close(jax.vmap(jax.vmap(jax.jacfwd(j.inverse_dynamics)))(q, qd, qdd), dtau_dq, FLOAT64,
          "dtau/dq")
    x = q[0, 0]
    close(jax.jacfwd(j.inverse_dynamics)(x, qd[0, 0], qdd[0, 0]),
          central(lambda y: planar2.c.inverse_dynamics(y, qd[0, 0], qdd[0, 0]), x), 1e-8,
          "dtau/dq (central)")

    def loss(q, m2):
        return jnp.sum(j.forward_dynamics(q, qd, qdd, m2=m2) ** 2)

    grad_q, grad_m2 = jax.jit(jax.grad(loss, argnums=(0, 1)))(q, 45.0)
    auto = jax.grad(lambda q, m2: jnp.sum(j._forward_dynamics_plain(
        q, qd, qdd, jnp.asarray(j.DEFAULTS).at[1].set(m2)) ** 2), argnums=(0, 1))(q, 45.0)
    close(grad_q, auto[0], FLOAT64, "grad q")
    difference = (loss(q, 45.0 + H) - loss(q, 45.0 - H)) / (2 * H)
    assert abs(grad_m2 - difference) <= 1e-8 * max(1.0, abs(difference))
    assert grad_m2 == pytest.approx(float(auto[1]), rel=1e-12)
