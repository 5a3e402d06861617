"""Base parameters (issue 15, item 2): b equals the rank of Pinocchio's regressor stacked
over random states (with the joint terms' columns written out here), Y₁ π_b = τ, the
regrouping is exact where the geometry is, and the generated functions hold when the
runtime geometry changes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from conftest import SHIPPED
from generation import import_generated
from random_robots import random_robot
from regressor_cases import analysed, base_of, friction_chain, shipped
from tolerances import assert_close

from codegen.base_parameters import base_parameters
from codegen.emit import generate
from codegen.loaders import load_robot
from codegen.regressor import joint_term_columns, parameter_names, standard_parameters
from sim import numeric
from sim.pinocchio_model import pinocchio_model

#: Robots whose geometry is axis-aligned decimals: their K must come out exact.
EXACT = {"planar2", "planar2_friction", "puma560", "puma560_friction", "puma560_dh", "panda",
         "panda_friction", "qianjiang3", "ur5"}


def pinocchio_rank(robot, states: int = 30, seed: int = 5) -> int:
    """Rank of [Pinocchio's regressor | q̇ᵢ, switch, 1, q̈ᵢ columns] stacked: an SVD of the
    column-normalized stack, counted above 1e-9 of the largest singular value."""
    model = pinocchio_model(robot)
    data = model.createData()
    rng = np.random.default_rng(seed)
    nr = robot.numeric()
    n = robot.dof
    blocks = []
    for _ in range(states):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, n), *rng.uniform(-3, 3, (2, n))
        rigid = pin.computeJointTorqueRegressor(model, data, q, qd, qdd).copy()
        extra = []
        for i, term in joint_term_columns(robot):
            eps = nr.friction[i, 2]
            column = np.zeros(n)
            column[i] = {"Fv": qd[i], "off": 1.0, "Ia": qdd[i],
                         "Fc": np.tanh(qd[i] / eps) if eps > 0 else np.sign(qd[i])}[term]
            extra.append(column)
        blocks.append(np.column_stack([rigid, *extra]) if extra else rigid)
    stack = np.vstack(blocks)
    norms = np.linalg.norm(stack, axis=0)
    stack = stack[:, norms > 1e-10 * norms.max()] / norms[norms > 1e-10 * norms.max()]
    sigma = np.linalg.svd(stack, compute_uv=False)
    return int(np.sum(sigma > 1e-9 * sigma[0]))


def check(robot, rng):
    _, y_of, _ = analysed(robot)
    base = base_of(robot)
    values = {p.symbol: sp.Float(p.value, 17) for p in robot.parameters}
    pi = [sp.sympify(x).xreplace(values) for x in standard_parameters(robot)]
    pi_b = np.array([float(sp.sympify(e).xreplace(values)) for e in base.expressions(pi)])
    nr = robot.numeric()
    for _ in range(3):
        q, qd, qdd = rng.uniform(-2, 2, size=(3, robot.dof))
        y1 = y_of(q, qd, qdd)[:, list(base.independent)]
        assert_close(y1 @ pi_b, numeric.inverse_dynamics(nr, q, qd, qdd), 1e-10, robot.name)
    assert base.rank == pinocchio_rank(robot), robot.name
    return base


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_base_parameters(name, rng):
    base = check(shipped(name), rng)
    assert base.exact == (name in EXACT)
    assert base.gap < 1e-10      # a clear gap between kept and dropped
    if base.exact and not shipped(name).runtime_parameters[:-1]:
        assert all(x.is_Rational for x in base.K)   # constant geometry: rational K


@pytest.mark.parametrize("seed", [2, 8])
def test_random_chain_base_parameters(seed):
    check(random_robot(seed, 5), np.random.default_rng(seed))


def test_friction_chain_base_parameters(rng):
    check(friction_chain(), rng)


def test_known_counts_and_regrouping():
    """The PUMA 560's 36 and the Panda's 43 base inertial parameters (Gautier 1990; Gaz et
    al. 2019); planar2's link-1 inertia regroups with the next link's mass by l1²."""
    assert base_of(shipped("puma560")).rank == 36
    assert base_of(shipped("panda")).rank == 43
    base = base_of(shipped("planar2"))
    names = sp.symbols(base.names, real=True)
    l1 = sp.Symbol("l1", real=True)
    lines = {sp.expand(e - names[k]) for e, k in zip(base.expressions(names),
                                                     base.independent, strict=True)}
    link1_ixx = names[base.names.index("link1.Ixx")]
    assert any(sp.expand(line) == sp.expand(l1**2 * names[base.names.index("link2.m")])
               for line in lines), base.describe()
    assert link1_ixx in [names[k] for k in base.independent]


def test_generated_base_functions_follow_runtime_geometry(tmp_path, rng):
    generate(load_robot("planar2"), tmp_path, backends=())
    package = import_generated(tmp_path, "planar2")
    q, qd, qdd = rng.uniform(-2, 2, size=(3, 5, 2))
    for l1 in (0.55, 0.8):
        pi_b = package.base_parameters(package.standard_parameters(l1=l1), l1=l1)
        y1 = package.base_regressor(q, qd, qdd, l1=l1)
        assert_close(np.einsum("bij,j->bi", y1, pi_b),
                     package.inverse_dynamics(q, qd, qdd, l1=l1), 1e-10, f"l1 = {l1}")
    # the manifest names every column of Y and Y1 and every entry of pi and pi_b
    docs = {f.name: f.output.doc for f in package.PACKAGE.manifest.functions}
    robot = load_robot("planar2")
    names = parameter_names(robot)
    assert docs["standard_parameters"].startswith("entries: 0: link1.m, 1: link1.mx")
    assert docs["regressor"].endswith(f"{len(names) - 1}: {names[-1]}")
    base = base_parameters(robot)
    kept = docs["base_regressor"].split(": ", 1)[1].split(", ")
    assert kept == [f"{k}: {names[c]}" for k, c in enumerate(base.independent)]
    assert "1: -l1*link2.m + link1.mz" in docs["base_parameters"]


@pytest.mark.parametrize("larger", [0, 1])
def test_pivoting_takes_the_first_of_columns_of_equal_norm(larger):
    """Two columns equal up to rounding (1e-13): the first is the pivot whichever is the
    larger, so term order or BLAS does not decide the base columns; a real difference
    (1e-6) still does."""
    from codegen.base_parameters import pivoted_qr

    rng = np.random.default_rng(3)
    a = rng.standard_normal((12, 4))
    a[:, 2] = a[:, 0][::-1].copy()   # the same norm as column 0, another direction
    for scale, first in ((1e-13, 0), (1e-6, larger * 2)):
        b = a.copy()
        b[:, larger * 2] *= 1 + scale   # column 0 or 2 the larger
        b[:, [1, 3]] *= 0.1             # not candidates
        _, perm = pivoted_qr(b)
        assert perm[0] == first
