"""The adaptive sliding-mode loop on the passivity regressor (:mod:`sim.adaptive`), planar2
with a payload of 3 kg on its second link that the controller's model does not have.

- V = ½ sᵀ M s + ½ π̃ᵀ Γ⁻¹ π̃ (M, π of the plant) does not increase along a run, to
  integration error, and falls by ∫ sᵀ K_D s dt (V̇ = −sᵀ K_D s at K = 0);
- with Γ = 0 and the plant's own π it is the non-adaptive law: π̂ stays, τ is
  ``passivity_torque`` − K_D s − K sat(s/φ), and s decays;
- adapting, the tracking error over the last half is at most half of the fixed wrong
  model's;
- bad gains are one-line errors.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from sim.adaptive import AdaptiveGains, adaptive_torque, reference_rates, simulate_adaptive

PAYLOAD = 3.0   # kg on link 2, unknown to the controller


@pytest.fixture(scope="module")
def planar2():
    return importlib.import_module("generated.planar2")


def params(pkg, **changes) -> np.ndarray:
    names, values = pkg.PACKAGE.manifest.param_names, list(pkg.PACKAGE.manifest.param_defaults)
    for name, value in changes.items():
        values[names.index(name)] = value
    return np.array(values)


def reference(t):
    w, a = np.array([1.1, 1.7]), np.array([0.7, 0.5])
    return a * np.sin(w * t), a * w * np.cos(w * t), -a * w * w * np.sin(w * t)


def run(pkg, gains, pi0, duration=4.0):
    plant = params(pkg, m2=pkg.PACKAGE.manifest.param_defaults[1] + PAYLOAD)
    q0 = reference(0.0)[0] + np.array([0.05, -0.05])
    return simulate_adaptive(pkg, gains, reference, q0, reference(0.0)[1], pi0,
                             duration=duration, dt=1e-3, params=params(pkg),
                             plant_params=plant), plant


def test_lyapunov_function_does_not_increase(planar2):
    gains = AdaptiveGains(lam=5.0, kd=(200.0, 60.0), gamma=2.0, beta=1.0, k=0.0)
    nominal = planar2.standard_parameters(p=params(planar2))
    out, plant = run(planar2, gains, nominal, duration=2.0)
    truth = planar2.standard_parameters(p=plant)
    error = truth - out.pi_hat
    mass = planar2.mass_matrix(out.q, p=plant)
    v = (0.5 * np.einsum("ki,kij,kj->k", out.s, mass, out.s)
         + 0.5 * np.einsum("kj,kj->k", error, error) / 2.0)
    assert np.all(np.diff(v) <= 1e-9 * v[0]), np.diff(v).max()
    # and by exactly what V̇ = −sᵀ K_D s says (K = 0), integrated by the trapezoid rule
    power = np.einsum("ki,i,ki->k", out.s, np.array([200.0, 60.0]), out.s)
    dissipated = float(np.sum((power[1:] + power[:-1]) / 2) * 1e-3)
    assert abs((v[0] - v[-1]) - dissipated) < 1e-3 * dissipated, (v[0] - v[-1], dissipated)
    assert np.abs(out.pi_hat[-1] - nominal).max() > 1e-3   # it did adapt


def test_gamma_zero_with_the_true_model_is_the_fixed_law(planar2):
    gains = AdaptiveGains(lam=5.0, kd=(200.0, 60.0), gamma=0.0, k=(2.0, 1.0), phi=0.01)
    plant = params(planar2, m2=planar2.PACKAGE.manifest.param_defaults[1] + PAYLOAD)
    truth = planar2.standard_parameters(p=plant)
    rng = np.random.default_rng(2)
    q, qd, q_ref, qd_ref, qdd_ref = rng.uniform(-1, 1, (5, 2))
    tau, s, _ = adaptive_torque(planar2, gains, q, qd, q_ref, qd_ref, qdd_ref, truth, plant)
    qd_r, qdd_r = reference_rates(gains, q_ref - q, qd_ref - qd, qd_ref, qdd_ref)
    expected = (planar2.passivity_torque(q, qd, qd_r, qdd_r, p=plant)
                - np.array([200.0, 60.0]) * s - np.array([2.0, 1.0]) * np.clip(s / 0.01, -1, 1))
    np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-10)
    out, _ = run(planar2, gains, truth, duration=1.0)
    assert np.array_equal(out.pi_hat[-1], truth)
    assert np.abs(out.s[-1]).max() < 1e-2 * np.abs(out.s[0]).max()   # rate ~ K_D / M


def test_adaptation_halves_the_tracking_error(planar2):
    nominal = planar2.standard_parameters(p=params(planar2))
    fixed = AdaptiveGains(lam=5.0, kd=(200.0, 60.0), gamma=0.0)
    adaptive = AdaptiveGains(lam=5.0, kd=(200.0, 60.0), gamma=2.0)
    errors = []
    for gains in (fixed, adaptive):
        out, _ = run(planar2, gains, nominal)
        half = len(out.t) // 2
        errors.append(np.sqrt(np.mean((out.q_ref[half:] - out.q[half:]) ** 2)))
    assert errors[1] <= 0.5 * errors[0], errors


@pytest.mark.parametrize(("gains", "message"), [
    (AdaptiveGains(lam=0.0, kd=1.0, gamma=1.0), r"AdaptiveGains\.lam: every value must be "
                                                r"finite and > 0"),
    (AdaptiveGains(lam=1.0, kd=1.0, gamma=-1.0), r"AdaptiveGains\.gamma: .* >= 0"),
    (AdaptiveGains(lam=1.0, kd=1.0, gamma=(1.0, 2.0)), r"AdaptiveGains\.gamma: expected 20 "
                                                      r"values or a scalar"),
    (AdaptiveGains(lam=1.0, kd=1.0, gamma=1.0, r=1.0), r"AdaptiveGains\.r: must be a finite "
                                                       r"number > 1"),
], ids=["lam", "gamma-sign", "gamma-size", "r"])
def test_bad_gains_are_one_line_errors(planar2, gains, message):
    with pytest.raises(ValueError, match=message) as caught:
        run(planar2, gains, planar2.standard_parameters(p=params(planar2)), duration=0.01)
    assert "\n" not in str(caught.value)
