"""kanegen's jax and torch modules against adam's KinDynComputations (issue 31).

adam (``adam-robotics`` 0.5.0) is an independent implementation: CRBA, RNEA and ABA over
an array-API abstraction, read from the URDF. Compared, in float64, on panda (fixed
base, fingers locked) and solo12 (floating base), at one random state (jax, eager: each
new shape costs JAX a compile of every operation) and at one state and a batch of 3
(torch):

- M, h = C v + G (adam's ``bias_force``), G (``gravity_term``);
- the frame Jacobian in the frame's own coordinates (panda's tool ``panda_hand_tcp``,
  solo12's ``FL_FOOT``: kanegen's ``jacobian_local``, adam's body-fixed ``jacobian``)
  and the frame's placement (``forward_kinematics``);
- q̈: solo12's against adam's ``aba``; panda's against ``solve(M, τ - h)`` of adam's M
  and h (adam's ``aba`` is a floating-base one);
- τ = M q̈ + h of adam's M and h (adam has no inverse dynamics with accelerations);
- solo12's centre of mass (``CoM_position``) and its Jacobian (``CoM_jacobian``).

The map between the conventions (:mod:`sim.bench.adam_models`): adam's
``BODY_FIXED_REPRESENTATION``, whose base velocity [v_b; ω_b] in the base frame is
kanegen's (Pinocchio's free-flyer LOCAL velocity); kanegen's q = [p; quat (x, y, z, w);
s] is adam's base transform H = [[R(quat), p], [0, 1]] and joint positions s, v =
[v_b; ω_b; ṡ] its base velocity and joint velocities; on a fixed base H = I, a zero base
velocity and kanegen's quantities are adam's joint blocks; adam's Jacobian rows are
[v; ω], kanegen's [ω; v]. Tolerance :data:`RTOL` relative to max(1, the largest entry).

Also: ``jax.jit(jax.vmap)`` of adam and ``jax.jit`` of kanegen on a batch equal the
eager values (the benchmark's path); ``python -m sim.bench.adam`` runs on a tiny
configuration and gives finite positive ratios (no timing asserted).

Skipped without adam, jax or torch (``pip install -e ".[test]"`` installs them).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

adam = pytest.importorskip("adam", reason="adam-robotics is not installed (the test extra)")
jax = pytest.importorskip("jax")
torch = pytest.importorskip("torch")

from sim.bench import adam as adam_bench  # noqa: E402
from sim.bench.adam_models import draw_states, kanegen_rows, make_pair  # noqa: E402

#: Two float64 implementations of different algorithms (straight lines against CRBA,
#: RNEA, ABA): relative to max(1, the largest entry). Measured worst: 3.8e-15 (solo12's
#: q̈ on the batch, 4.9e-11 on entries up to 1.3e4).
RTOL = 1e-12
BATCH = (3,)
ROBOTS = ("panda", "solo12")
#: Quantities compared directly (kanegen's names, :class:`sim.bench.adam_models.Pair`).
DIRECT = ("mass_matrix", "nonlinear_effects", "gravity", "jacobian", "forward_kinematics",
          "forward_dynamics")


@pytest.fixture(scope="module", autouse=True)
def x64():
    before = jax.config.jax_enable_x64
    jax.config.update("jax_enable_x64", True)
    yield
    jax.config.update("jax_enable_x64", before)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """Where both robots' jax and torch modules are generated (once for the module;
    without the derivative functions, whose wrappers change no value)."""
    return tmp_path_factory.mktemp("adam")


@pytest.fixture(scope="module")
def pairs(root):
    """robot -> its :class:`sim.bench.adam_models.Pair`, built on first use."""
    built = {}

    def get(robot):
        if robot not in built:
            built[robot] = make_pair(root, robot, derivatives=False)
        return built[robot]

    return get


@pytest.fixture(params=ROBOTS)
def pair(request, pairs):
    return pairs(request.param)


def close(ours, reference, what):
    ours, reference = np.asarray(ours), np.asarray(reference)
    assert ours.shape == reference.shape, f"{what}: {ours.shape} != {reference.shape}"
    scale = max(1.0, float(np.abs(reference).max(initial=0.0)))
    error = float(np.abs(ours - reference).max(initial=0.0))
    assert error <= RTOL * scale, f"{what}: {error:.3g} > {RTOL:g} x {scale:.3g}"


def evaluate(pair, framework, function, states):
    """(kanegen's output, adam's output in kanegen's layout) of ``function``."""
    ours, theirs = pair.kanegen_function(framework, function), pair.adam_function(framework,
                                                                                  function)
    ours_in, theirs_in = states.kanegen(function), pair.adam_inputs(function, states)
    if framework == "torch":
        ours_in = [torch.as_tensor(x) for x in ours_in]
        theirs_in = [torch.as_tensor(x) for x in theirs_in]
    ours_out, theirs_out = np.asarray(ours(*ours_in)), np.asarray(theirs(*theirs_in))
    if function == "jacobian":
        theirs_out = kanegen_rows(theirs_out)
    return ours_out, theirs_out


@pytest.mark.parametrize("framework", ["jax", "torch"])
def test_dynamics_and_kinematics_equal_adams(pair, framework):
    rng = np.random.default_rng(31)
    batches = [()] if framework == "jax" else [(), BATCH]   # jax: one shape (eager)
    for batch in batches:
        states = draw_states(rng, pair.dof, pair.floating, batch)
        outputs = {}
        for function in DIRECT:
            ours, theirs = evaluate(pair, framework, function, states)
            close(ours, theirs, f"{pair.robot} {framework} {function} batch {batch}")
            outputs[function] = theirs
        # the frame Jacobian is not a trivial one: its rows differ (a wrong row order fails)
        assert not np.allclose(outputs["jacobian"][..., :3, :],
                               outputs["jacobian"][..., 3:, :])
        # τ = M q̈ + h of adam's M and h, at kanegen's q̈ of a random τ
        qdd = rng.uniform(-1.0, 1.0, states.tau.shape)
        tau_adam = np.einsum("...ij,...j->...i", outputs["mass_matrix"], qdd) + outputs[
            "nonlinear_effects"]
        args = [states.q, states.v, qdd]
        if framework == "torch":
            args = [torch.as_tensor(x) for x in args]
        module = pair.kanegen_jax if framework == "jax" else pair.kanegen_torch
        close(np.asarray(module.inverse_dynamics(*args)), tau_adam,
              f"{pair.robot} {framework} inverse_dynamics = M qdd + h (adam)")


@pytest.mark.parametrize("framework", ["jax", "torch"])
def test_solo12_centre_of_mass_equals_adams(pairs, framework):
    pair = pairs("solo12")
    batch = () if framework == "jax" else BATCH
    states = draw_states(np.random.default_rng(32), pair.dof, pair.floating, batch)
    ours, theirs = evaluate(pair, framework, "center_of_mass", states)
    close(ours, theirs, f"solo12 {framework} centre of mass")
    module = pair.kanegen_jax if framework == "jax" else pair.kanegen_torch
    kd = pair.adam_jax if framework == "jax" else pair.adam_torch
    args = (states.q,) if framework == "jax" else (torch.as_tensor(states.q),)
    adam_args = (states.H, states.s) if framework == "jax" else tuple(
        map(torch.as_tensor, (states.H, states.s)))
    # adam's CoM Jacobian is in its (body-fixed) base velocity, kanegen's in v: the same
    close(np.asarray(module.center_of_mass_jacobian(*args)),
          np.asarray(kd.CoM_jacobian(*adam_args)), f"solo12 {framework} CoM Jacobian")


def test_jit_and_vmap_of_adam_equal_its_eager_batch(pairs):
    """The benchmark's jax path: jax.jit(jax.vmap(adam)) (the jax 0.10.2 workaround of
    sim.bench.adam_models) and jax.jit(kanegen) on a batch equal the eager values."""
    pair = pairs("panda")
    states = draw_states(np.random.default_rng(33), pair.dof, pair.floating, BATCH)
    ours, theirs = evaluate(pair, "jax", "forward_kinematics", states)
    jitted = jax.jit(jax.vmap(pair.adam_function("jax", "forward_kinematics")))
    close(jitted(*pair.adam_inputs("forward_kinematics", states)), theirs, "jit(vmap(adam))")
    ours_jit = jax.jit(pair.kanegen_function("jax", "forward_kinematics"))(states.q)
    close(ours_jit, ours, "jit(kanegen)")


def test_bench_runs_on_a_tiny_configuration(root, pairs):
    """sim.bench.adam on panda's forward kinematics, 2 rounds, a batch of 4: one row per
    framework and batch with positive times and finite positive ratios; the table lists
    them (no timing is asserted)."""
    pairs("panda")   # the modules generated into root: the bench reuses them
    rows = adam_bench.run(root, robots=("panda",), functions=("forward_kinematics",),
                          batches=(1, 4), frameworks=("jax", "torch"), rounds=2, repeats=1,
                          target_ms=1.0)
    assert {(r.framework, r.states) for r in rows} == {("jax", 1), ("jax", 4), ("torch", 1),
                                                       ("torch", 4)}
    for row in rows:
        assert row.kanegen_ns > 0 and row.adam_ns > 0
        assert math.isfinite(row.ratio.median) and row.ratio.median > 0 and row.ratio.rounds == 2
        if row.framework == "jax":
            assert row.kanegen_compile_s > 0 and row.adam_compile_s > 0
    table = adam_bench.markdown(rows)
    assert table.count("\n| panda | forward_kinematics |") == 4
    assert "kanegen / adam" in table


def test_the_bench_compiles_a_torch_side_cold():
    """The torch-compile side: torch.compile of the function (Inductor, in a fresh
    cache), its value that of the function, and the first call's time reported."""
    torch = pytest.importorskip("torch")
    call, seconds = adam_bench._torch_compiled_side(lambda x: torch.sin(x) * 2.0,
                                                    [np.linspace(0.0, 1.0, 5)])
    np.testing.assert_allclose(call().numpy(), 2.0 * np.sin(np.linspace(0.0, 1.0, 5)),
                               rtol=1e-13)
    assert seconds > 0
