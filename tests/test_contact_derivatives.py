"""The derivatives of the contact dynamics and the impulse of a touchdown, against
Pinocchio and finite differences.

``contact_dynamics_derivatives`` (:mod:`codegen.contact_derivatives`) against
``pin.computeConstraintDynamicsDerivatives`` after ``constraintDynamics`` (LOCAL
contacts: ``ddq_dq``, ``ddq_dv``, ``ddq_dtau``, ``dlambda_dq``, ``dlambda_dv``,
``dlambda_dtau``; 6d rows of λ with their halves swapped) to 1e-9 relative, on the
checked-in solo12 (C and numpy, batched and one state) and a random floating tree with a
point and a 6d contact (generated into a temporary folder); there also against central
differences of our own ``contact_dynamics`` along ``integrate`` (q), v and τ.
``impulse_dynamics`` against ``pin.impulseDynamics`` (``dq_after``, ``impulse_c``, r = 0)
on solo12, talos_reduced (two 6d soles, numpy) and the random tree; J v⁺ = 0.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from generation import import_generated
from test_contacts import (
    Reference,
    _swap6,
    numpy_only,
    random_contact_tree,
    shipped_reference,
    states,
)
from tolerances import assert_close

from codegen.emit import generate
from codegen.robot import Robot
from sim.pinocchio_model import add_robot_frames, pinocchio_model

BLOCKS = ("ddq_dq", "ddq_dv", "ddq_dtau", "dlambda_dq", "dlambda_dv", "dlambda_dtau")


def _lambda_rows(robot: Robot, x: np.ndarray) -> np.ndarray:
    """Pinocchio's rows of λ (first axis) in kanegen's order: each 6d block swapped."""
    rows, k = [], 0
    for _, kind in robot.contacts:
        size = 3 if kind == "point" else 6
        block = x[k:k + size]
        rows.append(block if kind == "point" else _swap6(block))
        k += size
    return np.concatenate(rows)


def reference_derivatives(reference: Reference, robot: Robot, q, v, tau) -> dict:
    model, data = reference.model, reference.data
    pin.constraintDynamics(model, data, q, v, tau, reference.models, reference.datas)
    pin.computeConstraintDynamicsDerivatives(model, data, reference.models, reference.datas)
    out = {name: getattr(data, name).copy() for name in BLOCKS}
    for name in BLOCKS[3:]:
        out[name] = _lambda_rows(robot, out[name])
    return out


def reference_impulse(reference: Reference, robot: Robot, q, v) -> dict:
    model, data = reference.model, reference.data
    pin.impulseDynamics(model, data, q, v, reference.models, reference.datas, 0.0)
    return {"qd_plus": data.dq_after.copy(),
            "impulse": _lambda_rows(robot, data.impulse_c.copy())}


def check_derivatives(modules: dict, reference: Reference, robot: Robot, seed: int,
                      what: str) -> None:
    q, v, tau = states(robot, seed)
    refs = [reference_derivatives(reference, robot, *s) for s in zip(q, v, tau, strict=True)]
    for backend, f in modules.items():
        batched = f.contact_dynamics_derivatives(q, v, tau)
        single = f.contact_dynamics_derivatives(q[0], v[0], tau[0])
        for k, name in enumerate(BLOCKS):
            expected = np.array([r[name] for r in refs])
            assert_close(np.asarray(batched[k]), expected, 1e-9, f"{what} {backend} {name}")
            assert_close(np.asarray(single[k]), expected[0], 1e-9,
                         f"{what} {backend} {name} one state")


def check_impulse(modules: dict, reference: Reference, robot: Robot, seed: int,
                  what: str) -> None:
    q, v, _ = states(robot, seed)
    refs = [reference_impulse(reference, robot, *s) for s in zip(q, v, strict=True)]
    for backend, f in modules.items():
        v_plus, impulse = (np.asarray(x) for x in f.impulse_dynamics(q, v))
        assert_close(v_plus, np.array([r["qd_plus"] for r in refs]), 1e-9,
                     f"{what} {backend} qd_plus (dq_after)")
        assert_close(impulse, np.array([r["impulse"] for r in refs]), 1e-9,
                     f"{what} {backend} impulse (impulse_c)")
        held = np.einsum("kij,kj->ki", np.asarray(f.contact_jacobian(q)), v_plus)
        assert np.abs(held).max() < 1e-9 * max(1.0, np.abs(v).max()), f"{what}: J v+ = {held}"


def test_shipped_solo12():
    import generated.solo12 as pkg
    from generated.solo12 import solo12_numpy

    robot, reference = shipped_reference("solo12")
    modules = {"c": pkg, "numpy": solo12_numpy}
    check_derivatives(modules, reference, robot, 11, "solo12")
    check_impulse(modules, reference, robot, 12, "solo12")


def test_shipped_talos_reduced_impulse():
    robot, reference = shipped_reference("talos_reduced")
    check_impulse({"numpy": numpy_only("talos_reduced")}, reference, robot, 13,
                  "talos_reduced")


def _finite_differences(f, integrate, q, v, tau, step: float = 1e-6) -> list[np.ndarray]:
    """Central differences of (q̈, λ) of ``contact_dynamics`` along q's tangent
    (``integrate``), v and τ: the six blocks of BLOCKS."""
    nv = len(v)
    eye = np.eye(nv)
    columns: dict[str, list] = {name: [] for name in BLOCKS}
    for j in range(nv):
        d = step * eye[j]
        for x, (plus, minus) in (("q", ((integrate(q, d), v, tau), (integrate(q, -d), v, tau))),
                                 ("v", ((q, v + d, tau), (q, v - d, tau))),
                                 ("tau", ((q, v, tau + d), (q, v, tau - d)))):
            up, down = f.contact_dynamics(*plus), f.contact_dynamics(*minus)
            for k, out in enumerate(("ddq", "dlambda")):
                columns[f"{out}_d{x}"].append((np.asarray(up[k]) - np.asarray(down[k]))
                                              / (2 * step))
    return [np.array(columns[name]).T for name in BLOCKS]


def test_generated_random_floating_tree(tmp_path):
    robot = random_contact_tree()
    generate(robot, tmp_path, derivatives=True, backends=())   # C and numpy
    pkg = import_generated(tmp_path, robot.name)
    numpy_module = import_generated(tmp_path, f"{robot.name}.{robot.name}_numpy")
    model = pinocchio_model(robot)
    ids = add_robot_frames(model, robot)
    reference = Reference(model, [(ids[f], kind) for f, kind in robot.contacts])
    modules = {"c": pkg, "numpy": numpy_module}
    check_derivatives(modules, reference, robot, 14, "random tree")
    check_impulse(modules, reference, robot, 15, "random tree")

    q, v, tau = (x[0] for x in states(robot, 16))
    numeric = _finite_differences(pkg, pkg.integrate, q, v, tau)
    ours = pkg.contact_dynamics_derivatives(q, v, tau)
    for name, expected, got in zip(BLOCKS, numeric, ours, strict=True):
        assert_close(np.asarray(got), expected, 1e-5, f"random tree {name} (differences)")


def test_corrected_contact_dynamics_is_baumgarte():
    """``contact_dynamics_corrected``: correction = 0 is ``contact_dynamics``; a random
    correction is met exactly (J q̈ + γ = correction, M q̈ + h = τ + Jᵀ λ); the velocity
    term −K_d J v equals Pinocchio's Baumgarte corrector with K_p = 0."""
    import generated.solo12 as pkg

    robot, reference = shipped_reference("solo12")
    q, v, tau = states(robot, 17)
    m = robot.contact_rows
    zero = np.zeros((len(q), m))
    for got, expected in zip(pkg.contact_dynamics_corrected(q, v, tau, zero),
                             pkg.contact_dynamics(q, v, tau), strict=True):
        assert_close(np.asarray(got), np.asarray(expected), 1e-12, "correction 0")
    correction = np.random.default_rng(18).uniform(-2, 2, size=(len(q), m))
    qdd, lam = pkg.contact_dynamics_corrected(q, v, tau, correction)
    jac = np.asarray(pkg.contact_jacobian(q))
    held = np.einsum("kij,kj->ki", jac, qdd) + np.asarray(pkg.contact_drift(q, v))
    assert_close(held, correction, 1e-9, "J qdd + gamma = correction")
    residual = (np.einsum("kij,kj->ki", np.asarray(pkg.mass_matrix(q)), qdd)
                + np.asarray(pkg.nonlinear_effects(q, v)) - tau
                - np.einsum("kji,kj->ki", jac, lam))
    assert np.abs(residual).max() < 1e-8 * max(1.0, np.abs(tau).max())

    kd = 7.0
    for cmodel in reference.models:
        cmodel.m_baumgarte_parameters.Kd = kd
    for k in range(len(q)):
        expected = reference(q[k], v[k], tau[k])
        qdd_k, lam_k = pkg.contact_dynamics_corrected(q[k], v[k], tau[k],
                                                      -kd * jac[k] @ v[k])
        assert_close(np.asarray(qdd_k), expected["qdd"], 1e-9, "Baumgarte Kd: qdd")
        assert_close(np.asarray(lam_k), expected["lam"], 1e-9, "Baumgarte Kd: lambda")
