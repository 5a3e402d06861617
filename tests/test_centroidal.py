"""The centre of mass and the centroidal momentum on a floating base, against Pinocchio.

Rows of the momenta are kanegen's [k_G; l] (angular about the centre of mass, then
linear, world axes); Pinocchio's ``Ag``, ``hg`` and ``dhg`` are [l; k_G], swapped here.
Checked to 1e-9 relative:

- the derivation (:func:`codegen.centroidal.centroidal`, lambdified) on the shipped
  ``solo12`` and ``talos_reduced`` (``pin.buildModelFromUrdf(urdf, JointModelFreeFlyer())``)
  and on random floating trees (hypothesis): ``centerOfMass``, ``jacobianCenterOfMass``,
  ``centerOfMass(q, v, 0)``'s ``acom``, ``ccrba``'s ``Ag`` and ``hg``,
  ``computeCentroidalMomentumTimeVariation(q, v, 0)``'s ``dhg``;
- A_G's linear rows: A_G v = m ċ = m J_c v; the drift is the rate of ċ along q ⊕ v t;
- the generated code, compiled C and numpy, batched: a random floating tree generated
  into tmp_path and the checked-in ``generated/solo12`` (and ``talos_reduced``'s numpy);
- the bench's Pinocchio calls (the specs' counterparts) give the generated values;
- the family is generated for floating robots only.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from generation import import_generated
from hypothesis import HealthCheck, given, settings
from random_robots import random_tree, trees
from test_floating_dynamics import floating, random_state
from tolerances import assert_close

from codegen import dynamics
from codegen.centroidal import centroidal
from codegen.emit import function_set, generate
from codegen.emit.program import prune
from codegen.loaders import load_robot, shipped_path
from sim.pinocchio_model import pinocchio_model

NAMES = function_set.names("centroidal")
RELATIVE = 1e-9


def swapped(rows: np.ndarray) -> np.ndarray:
    """Pinocchio's [l; k] rows as [k; l] (first axis; any trailing shape)."""
    return np.concatenate([rows[3:], rows[:3]])


def reference(model, q, v) -> dict:
    """Pinocchio's six quantities at (q, v), by our function names, in our rows."""
    data = model.createData()
    zero = np.zeros(model.nv)
    pin.centerOfMass(model, data, q, v, zero)
    com, acom = data.com[0].copy(), data.acom[0].copy()
    jc = pin.jacobianCenterOfMass(model, data, q).copy()
    pin.ccrba(model, data, q, v)
    ag, hg = data.Ag.copy(), data.hg.vector.copy()
    pin.computeCentroidalMomentumTimeVariation(model, data, q, v, zero)
    return {"center_of_mass": com, "center_of_mass_jacobian": jc,
            "center_of_mass_drift": acom, "centroidal_momentum_matrix": swapped(ag),
            "centroidal_momentum": swapped(hg),
            "centroidal_momentum_bias": swapped(data.dhg.vector.copy()),
            "mass": data.mass[0]}


def derivation(robot):
    """f(q, v) -> dict of the six, from :func:`codegen.centroidal.centroidal` (lambdified)."""
    model = dynamics.derive(robot)
    cen = centroidal(model)
    outs = [list(cen.com), list(cen.com_jacobian), list(cen.com_drift), list(cen.matrix),
            list(cen.momentum), list(cen.bias)]
    defs = prune([*model.definitions, *cen.definitions],
                 [sp.sympify(e) for o in outs for e in o])
    params = {p.symbol: p.value for p in model.robot.runtime_parameters}
    defs = [(s, e.xreplace(params)) for s, e in defs]
    f = sp.lambdify([list(model.q), list(model.qd)], outs, modules="numpy",
                    cse=lambda e: (defs, e))
    shapes = [(3,), (3, robot.nv), (3,), (6, robot.nv), (6,), (6,)]

    def evaluate(q, v):
        return {name: np.reshape(np.array(x, dtype=float), shape)
                for name, x, shape in zip(NAMES, f(q, v), shapes, strict=True)}
    return evaluate


def check(ours: dict, ref: dict, v, what: str) -> None:
    for name in NAMES:
        assert_close(ours[name], ref[name], RELATIVE, f"{what} {name}")
    a_g, j_c = ours["centroidal_momentum_matrix"], ours["center_of_mass_jacobian"]
    assert_close(a_g[3:] @ v, ref["mass"] * (j_c @ v), RELATIVE, f"{what} A_G v = m cdot")
    assert_close(a_g @ v, ours["centroidal_momentum"], RELATIVE, f"{what} h_G = A_G v")


@pytest.mark.parametrize("name", ["solo12", "talos_reduced"])
def test_shipped_floating_robots_agree_with_pinocchios_urdf_parser(name):
    robot = load_robot(shipped_path(name))
    model = pin.buildModelFromUrdf(str(shipped_path(name)), pin.JointModelFreeFlyer())
    f = derivation(robot)
    rng = np.random.default_rng(30)
    for _ in range(2):
        q, v, _ = random_state(robot, rng)
        check(f(q, v), reference(model, q, v), v, name)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees)
def test_random_floating_trees_agree_with_pinocchio(tree):
    seed, dof = tree
    robot = floating(random_tree(seed, min(dof, 5)), seed)
    f, model = derivation(robot), pinocchio_model(robot)
    rng = np.random.default_rng(seed)
    q, v, _ = random_state(robot, rng)
    check(f(q, v), reference(model, q, v), v, f"random floating tree {seed}")


def test_drift_is_the_rate_of_the_com_velocity():
    """J̇_c v = d/dt (J_c(q(t)) v) along q(t) = q ⊕ v t, by central differences."""
    robot = floating(random_tree(20261230, 4), 5)
    f, model = derivation(robot), pinocchio_model(robot)
    q, v, _ = random_state(robot, np.random.default_rng(3))
    eps = 1e-6
    plus = f(pin.integrate(model, q, eps * v), v)["center_of_mass_jacobian"] @ v
    minus = f(pin.integrate(model, q, -eps * v), v)["center_of_mass_jacobian"] @ v
    assert_close(f(q, v)["center_of_mass_drift"], (plus - minus) / (2 * eps), 1e-6,
                 "drift by differences")


def _batched(modules: dict, model, states, what: str) -> None:
    q, v = (np.array(x) for x in zip(*states, strict=True))
    refs = [reference(model, *s) for s in states]
    for backend, module in modules.items():
        values = {name: np.asarray(getattr(module, name)(*((q,) if name in _Q_ONLY else (q, v))))
                  for name in NAMES}
        for k, (_, vk) in enumerate(states):
            check({name: values[name][k] for name in NAMES}, refs[k], vk,
                  f"{what} {backend} state {k}")
        one = np.asarray(module.centroidal_momentum_matrix(q[0]))
        assert_close(one, refs[0]["centroidal_momentum_matrix"], RELATIVE, f"{what} one state")


_Q_ONLY = ("center_of_mass", "center_of_mass_jacobian", "centroidal_momentum_matrix")


def _states(robot, seed: int, count: int = 3):
    rng = np.random.default_rng(seed)
    return [random_state(robot, rng)[:2] for _ in range(count)]


def test_generated_floating_tree_agrees_with_pinocchio(tmp_path):
    robot = replace(floating(random_tree(20261231, 5), 2), name="centroidal_tree_pkg")
    generate(robot, tmp_path, backends=())
    pkg = import_generated(tmp_path, robot.name)
    numpy_module = import_generated(tmp_path, f"{robot.name}.{robot.name}_numpy")
    assert pkg.BACKEND == "c"
    assert [f.name for f in pkg.PACKAGE.manifest.functions if f.name in NAMES] == list(NAMES)
    _batched({"c": pkg, "numpy": numpy_module}, pinocchio_model(robot),
             _states(robot, 4), robot.name)


def test_shipped_solo12_generated_agrees_with_pinocchio():
    import generated.solo12 as pkg
    from generated.solo12 import solo12_numpy

    robot = load_robot("solo12")
    model = pin.buildModelFromUrdf(str(shipped_path("solo12")), pin.JointModelFreeFlyer())
    _batched({"c": pkg, "numpy": solo12_numpy}, model, _states(robot, 5), "solo12")


def test_shipped_talos_generated_numpy_agrees_with_pinocchio():
    """talos_reduced's numpy module (its C is the same programs; compiling it is slow)."""
    root = shipped_path("talos_reduced")
    numpy_module = import_generated(root.parents[2] / "generated" / "talos_reduced",
                                    "talos_reduced_numpy")
    robot = load_robot("talos_reduced")
    model = pin.buildModelFromUrdf(str(root), pin.JointModelFreeFlyer())
    _batched({"numpy": numpy_module}, model, _states(robot, 6, 2), "talos_reduced")


def test_the_bench_calls_pinocchio_as_the_specs_say():
    """The bench's Pinocchio backend (a = 0 appended, ``Data`` members read, rows swapped)
    gives the generated solo12's values at the bench's states."""
    import generated.solo12 as pkg
    from sim.bench.backends import Pinocchio
    from sim.bench.cases import CHECK, load_case

    case = load_case("solo12", list(NAMES), CHECK)
    assert set(case.functions) == set(NAMES)
    backend = Pinocchio()
    for name, function in case.functions.items():
        call = backend.callable(case, function, "python-call")
        for k in range(CHECK):
            args = case.args(function, k)
            assert_close(backend.output(case, function, call(*args)),
                         np.asarray(getattr(pkg, name)(*args)), RELATIVE, f"bench {name}")


def test_only_floating_robots_get_the_family():
    family = function_set.family("centroidal")
    assert family.floating and not family.fixed
    assert not family.applies(load_robot("panda")) and family.applies(load_robot("solo12"))
