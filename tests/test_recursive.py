"""The recursive derivation (the generated code's source) equals the Kane reference."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import SHIPPED, evaluate, evaluator_of, model_of
from random_robots import random_robot
from tolerances import assert_close

from codegen import recursive
from codegen.emit.functions import dynamics_programs
from codegen.frames import joint_frames
from codegen.joint_terms import with_joint_terms
from codegen.model import Definitions
from codegen.symbols import joint_symbols, sincos, trig_definitions


@pytest.fixture(scope="module", params=SHIPPED)
def pair(request):
    name = request.param
    model = with_joint_terms(recursive.derive(model_of(name).robot))
    return name, model, model.lambdify(["M", "C", "G", "h", "tau"], ["q", "qd", "qdd", "p"])


def test_recursive_equals_kane(pair, rng):
    name, model, f = pair
    kane = model_of(name)
    assert model.q == kane.q and model.params == kane.params
    p = np.array([x.value for x in kane.robot.runtime_parameters])
    for _ in range(5):
        q, qd, qdd = rng.uniform(-np.pi, np.pi, size=(3, kane.robot.dof))
        ours = evaluate(model, f, q, qd, qdd, p)
        ref = evaluate(kane, evaluator_of(name), q, qd, qdd, p)
        for key in ("M", "C", "G", "h", "tau"):
            assert_close(ours[key], ref[key], 1e-12, f"{name} {key}")


def test_recursive_form_needs_fewer_operations(pair):
    """What the recursive form is for: fewer operations than Kane's sums, same results."""
    name, model, _ = pair
    ours = {p.name: p.operations for p in dynamics_programs(model)}
    kane = {p.name: p.operations for p in dynamics_programs(model_of(name))}
    for fn in ("mass_matrix", "gravity", "inverse_dynamics", "forward_dynamics"):
        assert ours[fn] < kane[fn], f"{name} {fn}: {ours[fn]} >= {kane[fn]}"


@pytest.mark.parametrize("seed", [3, 11])
def test_mass_and_christoffel_matrices_are_the_same_for_every_meeting_frame(seed, rng):
    """Mᵢⱼ = (Xₖ←ⱼSⱼ)·(X*ₖ←ᵢFᵢ) for every frame k between j and i (and C's entries
    alike): M and C assembled with the far entries met in any frame equal the classic
    ones (every column up to the base), on random 7-joint chains with general axes and
    prismatic joints."""
    robot = random_robot(seed, 7).resolved()
    q, qd, _ = joint_symbols(7)
    defs = Definitions(prefix="r")
    symbols = {i: sincos(i) for i, j in enumerate(robot.joints) if j.type == "revolute"}
    joints, links, _ = joint_frames(robot, q, symbols, defs)
    composite = recursive.composite_inertias(defs, joints, links)
    vel = recursive.velocities(defs, joints, qd)
    meets = (0, 1, 3, 6)
    outputs = [recursive.mass_matrix(defs, joints, composite, k) for k in meets]
    outputs += [recursive.christoffel(defs, joints, links, composite, vel, k) for k in meets]
    steps = trig_definitions(robot, q) + defs.definitions
    params = [p.symbol for p in robot.runtime_parameters]
    f = sp.lambdify([list(q), list(qd), params], [sp.Matrix(m) for m in outputs],
                    modules="numpy", cse=lambda e: (steps, e))
    values = [x.value for x in robot.runtime_parameters]
    for _ in range(3):
        got = [np.asarray(m, dtype=float) for m in f(*rng.uniform(-np.pi, np.pi, (2, 7)),
                                                     values)]
        for name, block in (("M", got[:4]), ("C", got[4:])):
            for k, m in zip(meets[1:], block[1:], strict=True):
                assert_close(m, block[0], 1e-12, f"seed {seed}, {name}, meeting frame {k}")
