"""Shared fixtures: shipped robots, their derived models (derived once per session)."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from codegen import sympy_speedups
from codegen.joint_terms import with_joint_terms
from codegen.kane import derive
from codegen.loaders import SHIPPED as SHIPPED_SPECS
from codegen.loaders import load_robot, shipped_robots
from codegen.model import DynamicsModel

#: Every shipped robot (the generation tests), and those on a fixed base: the checks of
#: the fixed-base function set (numeric path, Kane's derivation, regressors, kinematics,
#: control laws); the floating ones have tests/test_floating_*.py.
ALL_SHIPPED = shipped_robots()
SHIPPED = [name for name in ALL_SHIPPED if not SHIPPED_SPECS[name].floating]
FLOATING_SHIPPED = [name for name in ALL_SHIPPED if SHIPPED_SPECS[name].floating]
sympy_speedups.install()   # the suite derives models directly, outside generate


#: Modules whose module-scoped fixtures generate packages (seconds to a minute each): with
#: ``make test``'s ``--dist loadgroup`` each runs on one xdist worker, so that its fixtures
#: run once rather than once per worker; every other test goes to whichever worker is free.
ONE_WORKER_MODULES = frozenset({"test_concurrent_import", "test_derivatives",
                                "test_jax_backend", "test_torch_backend"})


#: Tests that import the C extension of a package whose cold build is slow (talos_reduced:
#: about two minutes; baxter, allegro_hand: half a minute): one group per package, so that
#: the second such test waits on one worker instead of holding the other worker on the
#: build's lock (both waited 135 s on talos_reduced's in one run, 33 s on baxter's).
ONE_BUILD_TESTS = {
    "talos_reduced": ("test_floating_dynamics.py::test_shipped_floating_robots_agree_with_"
                      "pinocchios_urdf_parser[talos_reduced]",
                      "test_passivity_floating.py::test_generated_floating_packages_match_"
                      "pinocchio[talos_reduced-c]"),
    **{robot: (f"test_backends.py::test_compiled_c_is_the_default_backend[{robot}]",
               f"test_backends.py::test_backend_equals_symbolic_model[c-{robot}]")
       for robot in ("baxter", "allegro_hand")},
}


def pytest_collection_modifyitems(config, items) -> None:
    """Put the tests of :data:`ONE_WORKER_MODULES` in one xdist group per module, and those
    of :data:`ONE_BUILD_TESTS` in one group per package."""
    build_group = {test: f"build_{robot}" for robot, tests in ONE_BUILD_TESTS.items()
                   for test in tests}
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module else ""
        if module in ONE_WORKER_MODULES:
            item.add_marker(pytest.mark.xdist_group(module))
        elif (group := build_group.get(item.nodeid.rsplit("/", 1)[-1])) is not None:
            item.add_marker(pytest.mark.xdist_group(group))


@functools.cache
def model_of(name: str) -> DynamicsModel:
    """The (Kane) model of a shipped robot with its joints' friction and armature."""
    return with_joint_terms(derive(load_robot(name)))


@functools.cache
def evaluator_of(name: str):
    """The symbolic model's reference evaluator f(q, qd, qdd, p) -> (M, C, G, h, tau)."""
    return model_of(name).lambdify(["M", "C", "G", "h", "tau"], ["q", "qd", "qdd", "p"])


def evaluate(model: DynamicsModel, f, q, qd, qdd, p) -> dict[str, np.ndarray]:
    """Evaluate M, C (n×n) and G, h, τ (n,) with a :meth:`DynamicsModel.lambdify` function."""
    names = ["M", "C", "G", "h", "tau"]
    values = [np.asarray(v, dtype=float) for v in f(q, qd, qdd, p)]
    return {k: v if k in ("M", "C") else v.reshape(-1) for k, v in zip(names, values, strict=True)}


def default_params(model: DynamicsModel) -> np.ndarray:
    return np.array([p.value for p in model.robot.runtime_parameters])


@pytest.fixture(params=SHIPPED)
def shipped(request) -> str:
    return request.param


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20151212)


@pytest.fixture(scope="module")
def sim():
    """planar2's closed-loop simulator (skips without a C compiler)."""
    from sim import toolchain
    from sim.simulate import Simulator

    try:
        return Simulator("planar2")
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(f"no C compiler: {exc}")
