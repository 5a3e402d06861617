"""Closed-loop simulation of solo12 on its four feet (:mod:`sim.contact_simulation`,
:mod:`sim.standing`, examples/solo12_standing.py), on short horizons.

References: the total mass and the constraint and impulse dynamics of Pinocchio's model
of the same URDF (``computeTotalMass``, ``constraintDynamics``, ``impulseDynamics``),
example-robot-data's SRDF, and physics (the kinetic plus potential energy under
workless contacts, the linear momentum's rate against the contact forces by central
differences).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data import upstream
from test_contacts import numpy_only, shipped_reference

from codegen.loaders import load_robot
from sim.contact_set import ContactSet
from sim.contact_simulation import ContactSimulator, Push, project_velocity
from sim.simulate import Simulator
from sim.standing import StandingController
from sim.trajectory import SimulationDiverged

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "solo12_standing.py"
G = 9.81


def _example():
    spec = importlib.util.spec_from_file_location("solo12_standing", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def solo():
    import generated.solo12 as package

    return package


@pytest.fixture(scope="module")
def example():
    return _example()


@pytest.fixture(scope="module")
def standing(solo, example):
    """(simulator, the SRDF standing posture with the feet on z = 0)."""
    return example.nominal_posture(solo)


@pytest.fixture(scope="module")
def reference():
    return shipped_reference("solo12")[1]


def _zero_torque(t, q, v):
    return np.zeros((*q.shape[:-1], q.shape[-1] - 7))


def test_contact_set_is_the_description(solo):
    robot = load_robot("solo12")
    found = ContactSet.of(solo)
    assert tuple(zip(found.frames, found.kinds, strict=True)) == robot.contacts
    assert found.rows == 12
    with pytest.raises(ValueError, match="declaration order"):
        ContactSet.named(solo, ["FL_FOOT", "FR_FOOT"])


def test_simulator_refuses_a_floating_robot_naming_the_contact_simulator():
    with pytest.raises(ValueError, match=r"floating base.*ContactSimulator\('solo12'\)"):
        Simulator("solo12")


def test_bad_inputs_are_one_line_errors(solo, standing):
    simulator, q_bar = standing
    with pytest.raises(ValueError, match=r"fixed base: use sim\.simulate\.Simulator"):
        ContactSimulator("planar2")
    with pytest.raises(ValueError, match="outside"):
        simulator.run(_zero_torque, q_bar, np.zeros(18), duration=0.01, pushes=[
            Push(0.5, np.zeros(18))])
    with pytest.raises(ValueError, match=r"delta_v must be \(\.\.\., 18\)"):
        simulator.run(_zero_torque, q_bar, np.zeros(18), duration=0.01, pushes=[
            Push(0.0, np.zeros(12))])
    with pytest.raises(ValueError, match="the controller must return the 12 joint torques"):
        simulator.run(lambda t, q, v: np.zeros(18), q_bar, np.zeros(18), duration=0.01)
    with pytest.raises(ValueError, match=r"q0 must be \(\.\.\., 19\)"):
        simulator.run(_zero_torque, q_bar[7:], np.zeros(18), duration=0.01)


def test_a_non_finite_state_stops_the_run_with_the_samples_before(standing):
    simulator, q_bar = standing

    def failing(t, q, v):
        return np.full(12, np.nan if t > 0.0045 else 0.0)

    with pytest.raises(SimulationDiverged) as error:
        simulator.run(failing, q_bar, np.zeros(18), duration=0.01)
    assert error.value.step == 5
    assert error.value.trajectory.q.shape == (5, 19)
    assert np.all(np.isfinite(error.value.trajectory.lam))


def test_standing_posture_is_the_srdf_with_the_feet_on_the_ground(solo, example, standing):
    srdf = upstream("solo_description/srdf/solo.srdf")
    model = pin.buildModelFromUrdf(str(upstream("solo_description/robots/solo12.urdf")),
                                   pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(model, str(srdf), False)
    expected = model.referenceConfigurations["standing"]
    simulator, q = standing
    assert np.abs(q[7:] - expected[7:]).max() == 0.0   # same joint order as Pinocchio's
    assert np.abs(q[3:7] - expected[3:7]).max() == 0.0
    feet = simulator.contacts.positions(q)
    assert np.abs(feet[:, 2]).max() < 1e-14
    assert 0.0 < expected[2] - q[2] < 0.03              # lowered by the feet's radius


@pytest.mark.parametrize("options", [
    pytest.param({"balance_friction": False, "redistribute": False}, id="least-norm"),
    pytest.param({}, id="balanced-redistributed"),
])
def test_static_posture_holds_with_normal_forces_summing_to_m_g(solo, standing, reference,
                                                                 options):
    """At v = 0 and q̄ = q (the SRDF posture and a perturbed one, batched): q̈ = 0, the
    contact forces are the controller's λ_d, and their normal parts sum to m g."""
    simulator, q_bar = standing
    rng = np.random.default_rng(3)
    other = q_bar.copy()
    other[7:] += rng.uniform(-0.15, 0.15, 12)
    other[3:7] = [0.05, -0.03, 0.02, 1.0]
    other[3:7] /= np.linalg.norm(other[3:7])
    q = np.stack([q_bar, other])
    v = np.zeros((2, 18))
    controller = StandingController(solo, simulator.contacts, q, **options)
    tau = np.zeros((2, 18))
    tau[:, 6:] = controller(0.0, q, v)
    qdd, lam = solo.contact_dynamics(q, v, tau)
    assert np.abs(qdd).max() < 1e-9
    assert np.abs(lam - controller.contact_forces(q, v)).max() < 1e-9
    weight = pin.computeTotalMass(reference.model) * G
    normal = simulator.contacts.world_forces(q, lam)[..., 2].sum(axis=-1)
    assert np.abs(normal - weight).max() < 1e-9 * weight
    assert np.all(simulator.contacts.friction_ratio(q[:1], lam[:1]) < 1e-12)  # level stance


def test_six_d_soles_hold_talos_static_with_m_g():
    """talos_reduced's two 6d soles (its numpy module, no compile): the contact set is the
    description's, and a static posture holds with the normal forces summing to m g."""
    talos = numpy_only("talos_reduced")
    robot, reference = shipped_reference("talos_reduced")
    contacts = ContactSet.of(talos)
    assert tuple(zip(contacts.frames, contacts.kinds, strict=True)) == robot.contacts
    q = np.asarray(talos.neutral()).copy()
    q[7:] += np.random.default_rng(2).uniform(-0.1, 0.1, q.size - 7)
    v = np.zeros(robot.nv)
    for options in ({"balance_friction": False, "redistribute": False}, {}):
        controller = StandingController(talos, contacts, q, **options)
        tau = np.zeros(robot.nv)
        tau[6:] = controller(0.0, q, v)
        qdd, lam = talos.contact_dynamics(q, v, tau)
        assert np.abs(qdd).max() < 1e-9
        weight = pin.computeTotalMass(reference.model) * G
        assert abs(contacts.world_forces(q, lam)[:, 2].sum() - weight) < 1e-9 * weight


def test_pushed_run_keeps_the_contacts_and_matches_pinocchio(solo, standing, reference):
    simulator, q_bar = standing
    controller = StandingController(solo, simulator.contacts, q_bar)
    kick = np.zeros(18)
    kick[1] = 0.3
    traj = simulator.run(controller, q_bar, np.zeros(18), duration=0.08, dt=1e-3,
                         pushes=[Push(0.02, kick)])
    assert traj.q.shape == (81, 19) and traj.lam.shape == (81, 12)
    assert np.abs(traj.v[:20]).max() < 1e-12 and traj.v[20, 1] > 0.25   # still before the push
    assert np.abs(traj.constraint_velocity).max() < 1e-9
    assert np.abs(traj.contact_drift).max() < 1e-10
    assert np.all(traj.tau[:, :6] == 0.0)
    for k in (20, 35, 80):      # the plant's q̈ and λ against constraintDynamics
        ref = reference(traj.q[k], traj.v[k], traj.tau[k])
        scale = max(1.0, np.abs(ref["lam"]).max())
        assert np.abs(traj.qdd[k] - ref["qdd"]).max() < 1e-9 * max(1.0, np.abs(ref["qdd"]).max())
        assert np.abs(traj.lam[k] - ref["lam"]).max() < 1e-9 * scale


def test_push_is_pinocchios_plastic_impulse(solo, standing, reference):
    _, q_bar = standing
    rng = np.random.default_rng(5)
    v_minus = rng.normal(size=18)
    pin.initConstraintDynamics(reference.model, reference.data, reference.models,
                               reference.datas)
    expected = pin.impulseDynamics(reference.model, reference.data, q_bar, v_minus,
                                   reference.models, reference.datas, 0.0)
    ours = project_velocity(solo, q_bar, v_minus)
    assert np.abs(ours - expected).max() < 1e-9 * np.abs(expected).max()
    assert np.abs(solo.contact_jacobian(q_bar) @ ours).max() < 1e-12


@pytest.mark.parametrize("g", [pytest.param(0.0, id="no-gravity"),
                               pytest.param(G, id="gravity")])
def test_workless_contacts_keep_the_energy_and_the_momentum_balance(solo, standing, g):
    """No torques: ½vᵀMv + m g c_z stays constant (fixed contacts do no work), its error
    falls by the fourth order when dt halves, and the linear momentum's rate (central
    differences of m ċ) is Σ f_contact + m g (the contacts' forces are external: the
    momentum itself is not conserved)."""
    simulator, q_bar = standing
    v0 = project_velocity(solo, q_bar, 0.3 * np.random.default_rng(11).normal(size=18))
    errors = []
    for dt in (1e-3, 5e-4):
        traj = simulator.run(_zero_torque, q_bar, v0, duration=0.1, dt=dt, g=g)
        mass_matrix = solo.mass_matrix(traj.q)
        mass = mass_matrix[0, 0, 0]
        kinetic = 0.5 * np.einsum("ki,kij,kj->k", traj.v, mass_matrix, traj.v)
        energy = kinetic + mass * g * solo.center_of_mass(traj.q)[:, 2]
        errors.append(np.abs(energy - energy[0]).max() / kinetic.max())
    assert errors[0] < 1e-10 and errors[0] / errors[1] > 10.0, errors
    momentum = solo.centroidal_momentum(traj.q, traj.v)[:, 3:6]
    rate = (momentum[2:] - momentum[:-2]) / (2 * traj.dt)
    forces = traj.world_forces()[1:-1].sum(axis=1) - np.array([0.0, 0.0, mass * g])
    assert np.abs(rate - forces).max() < 1e-4 * np.abs(forces).max()
    assert np.abs(forces).max() > 0.1            # the contacts do push


def test_batch_is_the_single_runs(solo, standing):
    simulator, q_bar = standing
    kicks = np.zeros((2, 18))
    kicks[0, 1], kicks[1, 0] = 0.3, -0.2
    controller = StandingController(solo, simulator.contacts, q_bar)
    batched = simulator.run(controller, q_bar, np.zeros(18), duration=0.03,
                            pushes=[Push(0.01, kicks)])
    assert batched.q.shape == (2, 31, 19) and batched.contact_drift.shape == (2, 31, 4, 3)
    for i in range(2):
        single = simulator.run(controller, q_bar, np.zeros(18), duration=0.03,
                               pushes=[Push(0.01, kicks[i])])
        for name in ("q", "v", "tau", "lam"):
            assert np.abs(getattr(batched, name)[i] - getattr(single, name)).max() < 1e-12


def test_example_returns_within_its_bounds_on_a_short_horizon(example):
    result = example.run(duration=0.6, push_time=0.1)
    assert result.returned, example.table(result)
    assert result.excursion > 5e-3                  # the push moved the base
    assert np.all(result.friction_ratio <= example.MU), example.table(result)
    assert np.all(result.min_normal_force > 0.0)
    assert result.max_drift < 1e-9 and result.max_constraint_velocity < 1e-9
    assert "returned" in example.table(result)
