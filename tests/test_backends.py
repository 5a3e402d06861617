"""Every backend of every shipped robot equals the symbolic model and the numeric path.

Backends: the compiled Jinja C (the package's public functions), the generated numpy
module, the serialized casadi.Function, CasADi's C behind the same wrapper.
"""

from __future__ import annotations

import importlib
import threading

import numpy as np
import pytest
from conftest import SHIPPED, evaluate, evaluator_of, model_of
from tolerances import assert_close

from sim import numeric

FUNCTIONS = ("mass_matrix", "coriolis_matrix", "gravity", "nonlinear_effects",
             "inverse_dynamics", "forward_dynamics")
ARGS = {
    "mass_matrix": ("q",), "coriolis_matrix": ("q", "qd"), "gravity": ("q",),
    "nonlinear_effects": ("q", "qd"), "inverse_dynamics": ("q", "qd", "qdd"),
    "forward_dynamics": ("q", "qd", "tau"),
}


def package(name: str):
    return importlib.import_module(f"generated.{name}")


def reference(name: str, state: dict, params: dict | None = None) -> dict[str, np.ndarray]:
    """The symbolic model (lambdify), checked against the numeric path, at one state."""
    model = model_of(name)
    robot = model.robot
    values = robot.values(params)
    p = np.array([values[x.name] for x in robot.runtime_parameters])
    ref = evaluate(model, evaluator_of(name), state["q"], state["qd"], state["qdd"], p)
    numeric_robot = robot.numeric(params)
    assert_close(ref["M"], numeric.mass_matrix(numeric_robot, state["q"]), 1e-10, "M")
    qdd = np.linalg.solve(ref["M"], state["tau"] - ref["h"])
    return {"mass_matrix": ref["M"], "coriolis_matrix": ref["C"], "gravity": ref["G"],
            "nonlinear_effects": ref["h"], "inverse_dynamics": ref["tau"],
            "forward_dynamics": qdd, "p": p}


def states(name: str, count: int, seed: int = 7) -> list[dict]:
    n = model_of(name).robot.dof
    rng = np.random.default_rng(seed)
    return [{k: rng.uniform(-2, 2, n) for k in ("q", "qd", "qdd", "tau")} for _ in range(count)]


def backends(name: str) -> dict:
    """Each backend as f(function, args, p) -> array."""
    pkg = package(name)
    casadi_functions = pkg.PACKAGE.casadi_functions
    casadi_c = pkg.PACKAGE.casadi_c
    n = pkg.DOF

    def via_casadi(fn, args, p):
        out = np.array(casadi_functions[fn](*args, *([p] if p.size else [])), dtype=float)
        shape = (n, n) if fn in ("mass_matrix", "coriolis_matrix") else (n,)
        return out.reshape(shape)

    return {
        "c": lambda fn, args, p: getattr(pkg, fn)(*args, p=p) if p.size else getattr(pkg, fn)(
            *args),
        "numpy": lambda fn, args, p: getattr(pkg.PACKAGE.numpy, fn)(*args, p=p),
        "casadi": via_casadi,
        "casadi-c": lambda fn, args, p: getattr(casadi_c, fn)(*args, p=p) if p.size else getattr(
            casadi_c, fn)(*args),
    }


@pytest.mark.parametrize("name", SHIPPED)
def test_compiled_c_is_the_default_backend(name):
    assert package(name).BACKEND == "c"


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("backend", ["c", "numpy", "casadi", "casadi-c"])
def test_backend_equals_symbolic_model(name, backend):
    call = backends(name)[backend]
    for state in states(name, 3):
        ref = reference(name, state)
        for fn in FUNCTIONS:
            args = [state[a] for a in ARGS[fn]]
            assert_close(call(fn, args, ref["p"]), ref[fn], 1e-12, f"{name} {backend} {fn}")


@pytest.mark.parametrize("backend", ["c", "numpy", "casadi-c"])
def test_non_default_parameters(backend):
    model = model_of("planar2")
    rng = np.random.default_rng(3)
    params = {p.name: p.value * rng.uniform(0.5, 1.5) for p in model.robot.runtime_parameters}
    call = backends("planar2")[backend]
    for state in states("planar2", 3):
        ref = reference("planar2", state, params)
        for fn in FUNCTIONS:
            args = [state[a] for a in ARGS[fn]]
            assert_close(call(fn, args, ref["p"]), ref[fn], 1e-12, f"{backend} {fn}")


def test_named_parameters_equal_the_parameter_vector():
    pkg = package("planar2")
    q = np.array([0.3, -0.4])
    defaults = np.array(pkg.PACKAGE.manifest.param_defaults)
    p = defaults.copy()
    p[0], p[8] = 70.0, 9.81
    for module in (pkg, pkg.PACKAGE.numpy):
        np.testing.assert_array_equal(module.mass_matrix(q, m1=70.0, g=9.81),
                                      module.mass_matrix(q, p=p))
        np.testing.assert_array_equal(module.gravity(q), module.gravity(q, p=defaults))
        with pytest.raises(TypeError):
            module.mass_matrix(q, m1=70.0, p=p)


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("backend", ["c", "numpy", "casadi-c"])
def test_batched_equals_single(name, backend):
    call = backends(name)[backend]
    batch = states(name, 7, seed=11)
    p = reference(name, batch[0])["p"]
    for fn in FUNCTIONS:
        stacked = [np.array([s[a] for s in batch]) for a in ARGS[fn]]
        out = call(fn, stacked, p)
        for k, state in enumerate(batch):
            single = call(fn, [state[a] for a in ARGS[fn]], p)
            assert_close(out[k], single, 1e-14, f"{name} {backend} {fn} batch[{k}]")


def test_multidimensional_batch_and_out():
    pkg = package("puma560")
    rng = np.random.default_rng(5)
    q, qd = rng.uniform(-2, 2, (2, 3, 4, 6))
    out = np.empty((3, 4, 6, 6))
    result = pkg.coriolis_matrix(q, qd, out=out)
    assert result is out
    np.testing.assert_allclose(out[2, 1], pkg.coriolis_matrix(q[2, 1], qd[2, 1]), rtol=0,
                               atol=1e-14)
    numpy_out = pkg.PACKAGE.numpy.coriolis_matrix(q, qd)
    assert_close(numpy_out, out, 1e-12, "numpy batch")


def test_threads_give_the_serial_results():
    pkg = package("puma560")
    rng = np.random.default_rng(9)
    q, qd, tau = rng.uniform(-2, 2, (3, 2000, 6))
    serial = pkg.forward_dynamics(q, qd, tau)
    results = [None] * 8

    def work(k):
        results[k] = pkg.forward_dynamics(q, qd, tau)
        for i in range(0, 2000, 97):
            np.testing.assert_array_equal(pkg.forward_dynamics(q[i], qd[i], tau[i]), serial[i])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r, serial)


@pytest.mark.parametrize("module_of", [lambda p: p, lambda p: p.PACKAGE.numpy],
                         ids=["c", "numpy"])
def test_bad_inputs_raise_clear_errors(module_of):
    module = module_of(package("planar2"))
    with pytest.raises(ValueError, match=r"mass_matrix.*q.*\(2,\)"):
        module.mass_matrix(np.zeros(3))
    with pytest.raises(ValueError, match="q"):
        module.mass_matrix(np.zeros(()))
    with pytest.raises((ValueError, TypeError)):
        module.mass_matrix(np.array(["a", "b"]))
    with pytest.raises((ValueError, TypeError), match="out"):
        module.mass_matrix(np.zeros(2), out=np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="out"):
        module.mass_matrix(np.zeros(2), out=np.zeros((3, 3)))
    with pytest.raises(TypeError):
        module.mass_matrix(np.zeros(2), bogus=1.0)


@pytest.mark.parametrize("module_of", [lambda p: p, lambda p: p.PACKAGE.numpy],
                         ids=["c", "numpy"])
def test_non_finite_inputs_propagate_nan(module_of):
    module = module_of(package("planar2"))
    with np.errstate(invalid="ignore"):
        out = module.mass_matrix(np.array([0.0, np.nan]))  # M depends on q2 only
        assert np.isnan(out).any()
        out = module.forward_dynamics(np.zeros(2), np.array([np.inf, 0.0]), np.zeros(2))
        assert not np.isfinite(out).all()
