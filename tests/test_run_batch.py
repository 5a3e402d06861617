"""``Simulator.run_batch``: K closed loops in SIMD lanes against K scalar runs.

Reference: :meth:`Simulator.run` (the scalar kernel) on each loop's own inputs. Each
batched trajectory must equal it to 1e-12 (it is in fact bitwise equal on this
compiler: the lanes do the scalar arithmetic in the same order); loops differ in
initial state, gains and switching, plant parameters, disturbances and torque limits;
K is not a multiple of the lane width (a padded block). One loop diverging is
reported for that loop only; the thread count does not change any bit; with
``KANEGEN_SIMD=0`` the kernel has no lanes and the scalar kernel runs per loop.
"""

from __future__ import annotations

import numpy as np
import pytest

from codegen.gains import Gains
from sim import toolchain
from sim.reference import paper_reference
from sim.simulate import SimulationDiverged, Simulator

DT, DURATION = 1e-3, 0.3
STEPS = round(DURATION / DT)


def loops_of(sim: Simulator, count: int, rng: np.random.Generator) -> dict:
    """Per-loop inputs of ``count`` loops of planar2 around the paper's reference."""
    q0 = paper_reference(np.zeros(1))[0][0] + rng.normal(0, 0.05, (count, 2))
    gains = [Gains(c=rng.uniform(3, 8), beta=1.0, k=rng.uniform(20, 60),
                   phi=0.0 if k % 3 == 0 else 0.05,
                   switching=("sign", "sat", "mass-scaled")[k % 3]) for k in range(count)]
    plant = np.tile(sim.params(), (count, 1)) * rng.uniform(0.8, 1.2, (count, len(sim.params())))
    t = np.arange(2 * STEPS + 1) * (DT / 2)
    force = rng.uniform(0, 5, (count, 1, 2)) * np.stack([np.sin(t), np.cos(t)], -1)
    limit = rng.uniform(50, 400, (count, 2))
    return dict(gains=gains, q0=q0, plant_params=plant, disturbance=force, torque_limit=limit)


def scalar_run(sim: Simulator, inputs: dict, k: int, law: str = "fntsm"):
    return sim.run(law, inputs["gains"][k], paper_reference, inputs["q0"][k], np.zeros(2),
                   duration=DURATION, dt=DT, plant_params=inputs["plant_params"][k],
                   disturbance=lambda t, k=k: inputs["disturbance"][k],
                   torque_limit=inputs["torque_limit"][k])


def batch_run(sim: Simulator, inputs: dict, law: str = "fntsm", **options):
    return sim.run_batch(law, inputs["gains"], paper_reference, inputs["q0"], np.zeros(2),
                         duration=DURATION, dt=DT, plant_params=inputs["plant_params"],
                         disturbance=inputs["disturbance"], torque_limit=inputs["torque_limit"],
                         **options)


def assert_trajectory(got, want, what: str) -> None:
    for name in ("q", "qd", "tau"):
        a, b = getattr(got, name), getattr(want, name)
        scale = float(np.max(np.abs(b)))
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * scale,
                                   err_msg=f"{what}: {name}")


@pytest.mark.parametrize("law", ["fntsm", "ntsm"])
def test_each_loop_equals_its_scalar_run(sim, rng, law):
    assert sim.simd_width >= 1
    count = sim.simd_width + 3
    inputs = loops_of(sim, count, rng)
    result = batch_run(sim, inputs, law, threads=2)
    assert result.q.shape == (count, STEPS + 1, 2) and not result.diverged.any()
    for k in range(count):
        want = scalar_run(sim, inputs, k, law)
        assert_trajectory(result.trajectory(k), want, f"loop {k}")
        np.testing.assert_allclose(result.q_final[k], want.q[-1], rtol=1e-12, atol=1e-12)
        error = np.abs(want.q_ref - want.q)
        np.testing.assert_allclose(result.error_rms[k], np.sqrt(np.mean(error**2, axis=0)),
                                   rtol=1e-9)
        np.testing.assert_allclose(result.error_max[k], error.max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(result.torque_max[k], np.abs(want.tau).max(axis=0),
                                   rtol=1e-12)


def test_one_diverging_loop_is_reported_alone(sim, rng):
    count = sim.simd_width + 1
    inputs = loops_of(sim, count, rng)
    inputs["gains"][2] = Gains(c=5.0, beta=1.0, k=1e7)     # blows up within a few steps
    inputs["torque_limit"][2] = np.inf
    inputs["q0"][count - 1, 0] = np.nan                     # not finite from the start
    result = batch_run(sim, inputs, record_every=2)
    with pytest.raises(SimulationDiverged) as info:
        scalar_run(sim, inputs, 2)
    assert result.diverged_step[2] == info.value.step > 0
    assert result.diverged_step[count - 1] == 0
    assert list(np.flatnonzero(result.diverged)) == [2, count - 1]
    assert np.isnan(result.q_final[2]).all() and np.isnan(result.q[2, -1]).all()
    partial, before = result.trajectory(2), info.value.trajectory.q[::2]
    assert partial.q.shape == before.shape and np.isfinite(partial.q).all()
    # The loop grows by orders of magnitude per step, and rounding differences between
    # the lanes' and the scalar code's contractions (FMA) grow with it: by the third
    # recorded step 1.5e-10 relative on AVX2 (4 lanes), within 1e-12 on AVX-512.
    np.testing.assert_allclose(partial.q[:3], before[:3], rtol=1e-9, atol=1e-12)
    for k in (0, 1, 3):
        want = scalar_run(sim, inputs, k)
        np.testing.assert_allclose(result.q[k], want.q[::2], rtol=1e-12, atol=1e-12)


def test_results_do_not_depend_on_threads_or_recording(sim, rng):
    inputs = loops_of(sim, 3 * sim.simd_width + 2, rng)
    one = batch_run(sim, inputs, threads=1)
    many = batch_run(sim, inputs, threads=3)
    bare = batch_run(sim, inputs, threads=2, record_every=None)
    for name in ("q", "qd", "tau", "q_final", "error_max", "torque_max"):
        np.testing.assert_array_equal(getattr(many, name), getattr(one, name))
    assert bare.q is None and bare.t.shape == (0,)
    np.testing.assert_array_equal(bare.q_final, one.q_final)
    np.testing.assert_array_equal(bare.error_rms, one.error_rms)
    sparse = batch_run(sim, inputs, record_every=7)
    np.testing.assert_array_equal(sparse.q, one.q[:, ::7])
    np.testing.assert_array_equal(sparse.t, one.t[::7])


def test_shared_inputs_and_errors(sim, rng):
    inputs = loops_of(sim, 4, rng)
    gains = inputs["gains"][1]
    shared = sim.run_batch("fntsm", gains, paper_reference, inputs["q0"], np.zeros(2),
                           duration=DURATION, dt=DT)
    want = sim.run("fntsm", gains, paper_reference, inputs["q0"][3], np.zeros(2),
                   duration=DURATION, dt=DT)
    assert_trajectory(shared.trajectory(3), want, "shared gains")
    with pytest.raises(ValueError, match="disagree on K"):
        sim.run_batch("fntsm", gains, paper_reference, inputs["q0"], np.zeros((3, 2)),
                      duration=DURATION, dt=DT)
    with pytest.raises(ValueError, match=r"q0 must have shape \(2\)"):
        sim.run_batch("fntsm", gains, paper_reference, np.zeros((4, 3)), np.zeros(2),
                      duration=DURATION, dt=DT)
    with pytest.raises(ValueError, match="threads must be a positive int"):
        sim.run_batch("fntsm", gains, paper_reference, inputs["q0"], np.zeros(2),
                      duration=DURATION, dt=DT, threads=0)


def test_scalar_kernel_without_lanes(sim, rng, monkeypatch, tmp_path):
    monkeypatch.setenv(toolchain.SIMD_ENV, "0")
    scalar = Simulator("planar2")
    assert scalar.simd_width == 1 and scalar.library != sim.library
    inputs = loops_of(sim, 3, rng)
    got, want = batch_run(scalar, inputs), batch_run(sim, inputs)
    np.testing.assert_array_equal(got.diverged_step, want.diverged_step)
    for k in range(3):
        assert_trajectory(got.trajectory(k), want.trajectory(k), f"loop {k}")
