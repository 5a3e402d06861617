"""The baseline controllers (issue 32, item 2's baselines): ``computed_torque``
τ = M (q̈_ref + K_d e2 + K_p e1) + C q̇ + G (+ τ_f) and ``pd_gravity`` τ = K_p e1 + K_d e2 + G.

- The generated functions (C, numpy, CasADi's C) equal the numeric path's inverse
  dynamics at the commanded acceleration and its K_p e1 + K_d e2 + G (with friction and
  armature on planar2_friction).
- In the simulation kernel: computed torque with the exact model tracks a reference to
  the integration error (the error shrinks with the step, as RK4 + hold's does; a wrong
  model's does not); PD + G brings the arm to a constant setpoint; the batched loops
  (SIMD lanes) equal the scalar runs, with shared and per-loop gains.
- Bad gains, or gains of the other kind, are one-line ValueErrors naming the fix.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from tolerances import assert_close

from codegen.gains import Gains, PDGains
from codegen.loaders import load_robot
from sim import numeric
from sim.simulate import LAWS, PAPER_LAWS, Simulator

BACKENDS = ("c", "numpy", "casadi_c")
GAINS = PDGains(kp=(100.0, 80.0), kd=(20.0, 18.0))


def module(name: str, backend: str):
    pkg = importlib.import_module(f"generated.{name}")
    return pkg if backend == "c" else getattr(pkg.PACKAGE, backend)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", ["planar2", "planar2_friction"])
def test_laws_equal_the_numeric_path(name, backend):
    f = module(name, backend)
    robot = load_robot(name).numeric()
    rng = np.random.default_rng(4)
    kp, kd = GAINS.vector(2)[:2], GAINS.vector(2)[2:]
    for q, qd, q_ref, qd_ref, qdd_ref in rng.uniform(-2.0, 2.0, (3, 5, 2)):
        e1, e2 = q_ref - q, qd_ref - qd
        args = (q, qd, q_ref, qd_ref, qdd_ref, GAINS.vector(2))
        assert_close(f.computed_torque(*args),
                     numeric.inverse_dynamics(robot, q, qd, qdd_ref + kd * e2 + kp * e1), 1e-12,
                     f"{name} {backend} computed_torque")
        assert_close(f.pd_gravity(*args), kp * e1 + kd * e2 + numeric.gravity(robot, q), 1e-12,
                     f"{name} {backend} pd_gravity")


def sinusoid(t):
    """A smooth reference of the paper's kind on two joints, radians."""
    t = np.asarray(t)[:, None]
    w, a = np.array([1.3, 2.1]), np.array([0.6, 0.4])
    return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


@pytest.fixture(scope="module")
def planar2():
    return Simulator("planar2")


def test_the_kernel_exposes_every_law(planar2):
    assert set(PAPER_LAWS) < set(LAWS) == set(planar2._entry)
    assert {"computed_torque", "pd_gravity"} <= set(LAWS)


def tracking_error(sim, dt: float, params=None) -> float:
    q0, qd0, _ = (x[0] for x in sinusoid([0.0]))
    run = sim.run("computed_torque", GAINS, sinusoid, q0, qd0, duration=2.0, dt=dt,
                  plant_params=params)
    return float(np.abs(run.q_ref - run.q).max())


def test_computed_torque_tracks_to_integration_error(planar2):
    coarse, fine = tracking_error(planar2, 2e-3), tracking_error(planar2, 1e-3)
    assert coarse < 1e-3 and fine < coarse / 1.8, (coarse, fine)   # O(dt): the hold
    # a plant 20 % heavier than the model: an error that no step size removes
    wrong = tracking_error(planar2, 1e-3, {"m2": 1.2 * planar2.params()[1]})
    assert wrong > 10 * fine, (wrong, fine)


def test_pd_gravity_reaches_a_constant_setpoint(planar2):
    target = np.array([0.5, -0.3])

    def setpoint(t):
        zeros = np.zeros((len(t), 2))
        return np.tile(target, (len(t), 1)), zeros, zeros

    # M(q) ~ diag(44, 7) kg m²: about 7 rad/s, damping ratio about 0.7
    gains = PDGains(kp=(2000.0, 500.0), kd=(400.0, 100.0))
    run = planar2.run("pd_gravity", gains, setpoint, [0.0, 0.0], [0.0, 0.0], duration=6.0,
                      dt=1e-3)
    assert np.abs(run.q[-1] - target).max() < 1e-4
    assert np.abs(run.qd[-1]).max() < 1e-3
    assert np.abs(run.q[0] - target).max() > 0.29   # it did move
    # the plant's g doubled: G compensates half, K_p e1 balances the rest short of the target
    weak = planar2.run("pd_gravity", gains, setpoint, [0.0, 0.0], [0.0, 0.0], duration=6.0,
                       dt=1e-3, plant_params={"g": 2 * 9.8})
    assert np.abs(weak.q[-1] - target).max() > 1e-2


@pytest.mark.parametrize("law", ["computed_torque", "pd_gravity"])
def test_batched_loops_equal_scalar_runs(planar2, law):
    gains = [PDGains(kp=40.0 + 20 * k, kd=8.0 + k) for k in range(5)]
    q0 = np.random.default_rng(1).uniform(-0.5, 0.5, (5, 2))
    batch = planar2.run_batch(law, gains, sinusoid, q0, np.zeros(2), duration=0.2, dt=1e-3)
    for k in range(5):
        one = planar2.run(law, gains[k], sinusoid, q0[k], np.zeros(2), duration=0.2, dt=1e-3)
        assert_close(batch.q[k], one.q, 1e-12, f"{law} loop {k}")
    arrays = planar2.run_batch(law, np.stack([g.vector(2) for g in gains]), sinusoid, q0,
                               np.zeros(2), duration=0.2, dt=1e-3)
    assert_close(arrays.q, batch.q, 0.0, "gains as PDGains.vector arrays")


@pytest.mark.parametrize(("gains", "message"), [
    (PDGains(kp=-1.0, kd=1.0), r"PDGains\.kp: every value must be finite and > 0"),
    (PDGains(kp=1.0, kd=(1.0, 2.0, 3.0)), r"PDGains\.kd: expected 2 values .* or a scalar"),
    (PDGains(kp="stiff", kd=1.0), r"PDGains\.kp: expected a number"),
    (PDGains(kp=1.0, kd=float("nan")), r"PDGains\.kd: every value must be finite"),
    (Gains(c=1.0, beta=1.0, k=1.0), r"law 'pd_gravity' takes PDGains gains, got Gains; pass "
                                    r"PDGains\(kp=\.\.\., kd=\.\.\.\)"),
], ids=["negative", "length", "type", "nan", "kind"])
def test_bad_gains_are_one_line_errors(planar2, gains, message):
    q0 = np.zeros(2)
    for call in (planar2.run, planar2.run_batch):
        with pytest.raises(ValueError, match=message) as caught:
            call("pd_gravity", gains, sinusoid, q0, q0, duration=0.01, dt=1e-3)
        assert "\n" not in str(caught.value)


def test_the_paper_laws_refuse_pd_gains(planar2):
    q0 = np.zeros(2)
    with pytest.raises(ValueError, match=r"law 'fntsm' takes Gains gains, got PDGains"):
        planar2.run("fntsm", GAINS, sinusoid, q0, q0, duration=0.01, dt=1e-3)
    with pytest.raises(ValueError, match=r"gains \(PDGains\.vector layout\) must have shape "
                                         r"\(4\)"):
        planar2.run_batch("computed_torque", np.ones(13), sinusoid, q0, q0, duration=0.01,
                          dt=1e-3)
