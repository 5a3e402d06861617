"""Task-space FNTSM (``task_fntsm_torque``, :mod:`codegen.task_control`): the generated law
against an independent numpy evaluation on Pinocchio's kinematics and dynamics, the three
backends against each other, boundedness at a singularity, tracking of a tool circle on
panda (:mod:`sim.task_space`), and the gains' errors."""

from __future__ import annotations

import importlib

import casadi
import numpy as np
import pinocchio as pin
import pytest

from codegen.emit.task_control_programs import has_task_law
from codegen.loaders import load_robot
from codegen.task_gains import TaskGains
from sim.kinematics import pinocchio_tool_model
from sim.task_space import ToolCircle, simulate_task

ROBOTS = ("qianjiang3", "panda")
READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])   # panda's "ready" pose
GAINS = TaskGains(c=(0.2, 0.3, 0.25), beta=(1.0, 2.0, 0.5), k=(2.0, 3.0, 1.5),
                  phi=(0.01, 0.005, 0.02), switching="sat", damping=0.03, null_damping=7.0)
#: The generated law reads φ per axis: sat on x and z, sgn on y (φ = 0).
MIXED = GAINS.vector()
MIXED[10] = 0.0


def sig(x, a):
    return np.sign(x) * np.abs(x) ** a


def reference_torque(model, frame, q, qd, x_ref, xd_ref, xdd_ref, v):
    """The law of codegen.task_control written out in numpy on Pinocchio's x, J, J̇q̇, M
    and h, with J⁺ and the projector I − J⁺J as matrices (not the generated y-form)."""
    data = model.createData()
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    x = data.oMf[frame].translation.copy()
    jac = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    bias = pin.getFrameClassicalAcceleration(model, data, frame,
                                             pin.LOCAL_WORLD_ALIGNED).linear.copy()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    h = pin.nonLinearEffects(model, data, q, qd)
    c, beta, k, phi = v[0:3], v[3:6], v[6:9], v[9:12]
    p, qq, r, lam, kn = v[12:]
    e1, e2 = x_ref - x, xd_ref - jac @ qd
    s = e1 + beta * sig(e1, r) + c * sig(e2, p / qq)
    sw = np.where(phi > 0, np.clip(s / np.where(phi > 0, phi, 1.0), -1, 1), np.sign(s))
    u = qq / p / c * (1 + r * beta * np.abs(e1) ** (r - 1)) * sig(e2, 2 - p / qq)
    a = xdd_ref + u + k * sw
    pinv = jac.T @ np.linalg.inv(jac @ jac.T + lam**2 * np.eye(3))
    qdd = pinv @ (a - bias) - (np.eye(len(q)) - pinv @ jac) @ (kn * qd)
    return mass @ qdd + h


def states(name: str, rng, count: int = 4):
    robot = load_robot(name)
    n = robot.dof
    q = rng.uniform(-1.5, 1.5, (count, n))
    if name == "panda":
        q = READY + rng.uniform(-0.4, 0.4, (count, n))
    qd = rng.uniform(-1.0, 1.0, (count, n))
    refs = [rng.uniform(-0.3, 0.3, (count, 3)) + offset for offset in (0.4, 0.0, 0.0)]
    return q, qd, refs


@pytest.mark.parametrize("name", ROBOTS)
def test_generated_law_equals_numpy_on_pinocchio(name):
    package = importlib.import_module(f"generated.{name}")
    model, frame = pinocchio_tool_model(load_robot(name))
    q, qd, (x_ref, xd_ref, xdd_ref) = states(name, np.random.default_rng(3))
    undamped = TaskGains(c=0.4, beta=0.7, k=5.0, damping=0.0, null_damping=0.0).vector()
    for gains in (MIXED, undamped):
        got = package.task_fntsm_torque(q, qd, x_ref, xd_ref, xdd_ref, gains)
        for i in range(len(q)):
            want = reference_torque(model, frame, q[i], qd[i], x_ref[i], xd_ref[i],
                                    xdd_ref[i], gains)
            np.testing.assert_allclose(got[i], want, rtol=1e-9, atol=1e-9 * (1 + abs(want).max()))


def test_friction_is_compensated():
    """panda_friction: τ is the model's inverse dynamics (friction included) at q̈_cmd, the
    law written out in numpy on the package's own kinematics functions."""
    package = importlib.import_module("generated.panda_friction")
    q, qd, (x_ref, xd_ref, xdd_ref) = states("panda", np.random.default_rng(7), count=3)
    v = MIXED
    c, beta, k, phi, (p, qq, r, lam, kn) = v[0:3], v[3:6], v[6:9], v[9:12], v[12:]
    got = package.task_fntsm_torque(q, qd, x_ref, xd_ref, xdd_ref, v)
    for i in range(len(q)):
        jac = package.jacobian_local_world_aligned(q[i])[3:]
        x = package.forward_kinematics(q[i])[:3, 3]
        bias = package.jacobian_dot_qd(q[i], qd[i])[3:]
        e1, e2 = x_ref[i] - x, xd_ref[i] - jac @ qd[i]
        s = e1 + beta * sig(e1, r) + c * sig(e2, p / qq)
        sw = np.where(phi > 0, np.clip(s / np.where(phi > 0, phi, 1.0), -1, 1), np.sign(s))
        u = qq / p / c * (1 + r * beta * np.abs(e1) ** (r - 1)) * sig(e2, 2 - p / qq)
        a = xdd_ref[i] + u + k * sw
        pinv = jac.T @ np.linalg.inv(jac @ jac.T + lam**2 * np.eye(3))
        qdd = pinv @ (a - bias) - (np.eye(7) - pinv @ jac) @ (kn * qd[i])
        want = package.inverse_dynamics(q[i], qd[i], qdd)
        assert np.abs(package.friction_torque(qd[i])).max() > 0.1   # friction matters here
        np.testing.assert_allclose(got[i], want, rtol=0, atol=1e-9 * (1 + abs(want).max()))


@pytest.mark.parametrize("name", ROBOTS)
def test_backends_agree(name):
    package = importlib.import_module(f"generated.{name}")
    folder = package.PACKAGE.folder
    q, qd, (x_ref, xd_ref, xdd_ref) = states(name, np.random.default_rng(5), count=3)
    gains = MIXED
    compiled = package.task_fntsm_torque(q, qd, x_ref, xd_ref, xdd_ref, gains)
    numpy = package.PACKAGE.numpy.task_fntsm_torque(q, qd, x_ref, xd_ref, xdd_ref, gains)
    function = casadi.Function.load(str(folder / f"{name}_task_fntsm_torque.casadi"))
    p = np.array([param.default for param in package.PACKAGE.manifest.parameters])
    for i in range(len(q)):
        args = [q[i], qd[i], x_ref[i], xd_ref[i], xdd_ref[i], gains]
        cas = np.asarray(function(*args, *([p] if function.n_in() == 7 else []))).ravel()
        scale = 1 + abs(compiled[i]).max()
        np.testing.assert_allclose(numpy[i], compiled[i], rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(cas, compiled[i], rtol=0, atol=1e-12 * scale)
    assert package.BACKEND == "c"


def test_bounded_at_the_stretched_singularity():
    """qianjiang3 at q = 0 points straight up: J loses the vertical row (rank 2). With λ > 0,
    ‖q̈_cmd‖ ≤ ‖a − J̇q̇ + k_n ẋ‖/(2λ) + k_n‖q̇‖ (‖J⁺‖ ≤ 1/(2λ)), so τ is finite and bounded
    even for a reference asking to move along the lost direction."""
    package = importlib.import_module("generated.qianjiang3")
    q, qd = np.zeros(3), np.array([0.0, 0.0, 0.0])
    jac = package.jacobian_local_world_aligned(q)[3:]
    assert np.linalg.svd(jac, compute_uv=False)[-1] < 1e-12
    x = package.forward_kinematics(q)[:3, 3]
    lam = 0.05
    gains = TaskGains(c=0.2, beta=1.0, k=2.0, damping=lam, null_damping=5.0)
    x_ref = x + np.array([0.0, 0.0, 0.1])              # 10 cm above reach
    xdd_ref = np.array([0.0, 0.0, 1.0])
    tau = package.task_fntsm_torque(q, qd, x_ref, np.zeros(3), xdd_ref, gains.vector())
    assert np.all(np.isfinite(tau))
    qdd = np.linalg.solve(package.mass_matrix(q), tau - package.nonlinear_effects(q, qd))
    v = gains.vector()
    e1 = x_ref - x
    s = e1 + v[3:6] * sig(e1, v[14])
    u_max = np.zeros(3)                                  # e2 = 0: u = 0
    a = xdd_ref + u_max + v[6:9] * np.sign(s)
    bound = np.linalg.norm(a - package.jacobian_dot_qd(q, qd)[3:]) / (2 * lam)
    assert np.linalg.norm(qdd) <= bound * (1 + 1e-9)
    undamped = package.task_fntsm_torque(q, qd, x_ref, np.zeros(3), xdd_ref,
                                         TaskGains(c=0.2, beta=1.0, k=2.0,
                                                   damping=0.0).vector())
    assert not np.all(np.abs(undamped) < 1e6)            # λ = 0: unbounded (or not finite)


def test_panda_tracks_a_tool_circle():
    """5 cm circle in the y-z plane at 0.5 Hz from the ready pose, started at rest (the
    reference starts at 0.157 m/s): after 0.5 s the tool stays within 0.05 mm of it (3.4 µm
    measured), and after 1 s with a plant whose g is 10 % larger (5.3 µm measured)."""
    package = importlib.import_module("generated.panda")
    x0 = package.forward_kinematics(READY)[:3, 3]
    circle = ToolCircle.starting_at(x0, 0.05, 0.5, "yz")
    gains = TaskGains(c=0.2, beta=1.0, k=2.0, switching="sign", damping=0.02)
    run = simulate_task(package, READY, np.zeros(7), circle, gains, dt=1e-3, duration=2.0)
    assert run.max_error(0.0) > 1e-3                     # the start-up transient
    assert run.max_error(0.5) < 5e-5
    assert np.all(np.abs(run.tau) < 100.0)
    # the switching absorbs a plant 10 % heavier in gravity than the model
    heavier = simulate_task(package, READY, np.zeros(7), circle, gains, dt=1e-3, duration=2.0,
                            plant_params={"g": 9.81 * 1.1})
    assert heavier.max_error(1.0) < 5e-5



def test_c_kernel_equals_the_python_loop():
    """The generated C stepping kernel and the Python loop over compiled calls (with model
    error and a torque limit that bites), and a batch of two loops against one of them."""
    package = importlib.import_module("generated.panda")
    x0 = package.forward_kinematics(READY)[:3, 3]
    circle = ToolCircle.starting_at(x0, 0.05, 0.5, "xy")
    gains = TaskGains(c=0.2, beta=1.0, k=3.0, phi=0.002, switching="sat")
    options = {"dt": 2e-3, "duration": 0.3, "plant_params": {"g": 10.5}, "tau_limit": 20.0}
    c = simulate_task(package, READY, np.zeros(7), circle, gains, kernel="c", **options)
    py = simulate_task(package, READY, np.zeros(7), circle, gains, kernel="python", **options)
    assert np.abs(c.tau).max() == 20.0                    # the limit is reached
    np.testing.assert_allclose(c.q, py.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c.tau, py.tau, rtol=0, atol=1e-9)
    both = simulate_task(package, np.stack([READY + 0.05, READY]), np.zeros(7), circle, gains,
                         **options)
    np.testing.assert_allclose(both.q[:, 1], c.q, rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=r"^simulate_task: the C kernel runs one loop"):
        simulate_task(package, np.stack([READY, READY]), np.zeros(7), circle, gains,
                      kernel="c", **options)
    with pytest.raises(ValueError, match=r"^simulate_task: panda has no runtime parameter 'm'"):
        simulate_task(package, READY, np.zeros(7), circle, gains, kernel="c", dt=1e-3,
                      duration=0.01, m=1.0)


def test_null_space_damping_decays_the_self_motion():
    """panda (n = 7) holding its tool still, started with a joint velocity in J's null
    space: the self-motion decays as e^(−k_n t) (J q̇ = 0 makes q̈_cmd's null part −k_n q̇),
    and is left alone with k_n = 0; the tool stays within a micrometre throughout."""
    package = importlib.import_module("generated.panda")
    x0 = package.forward_kinematics(READY)[:3, 3]
    hold = ToolCircle(tuple(x0), 1e-9, 0.0)            # frequency 0: a fixed point
    jac = package.jacobian_local_world_aligned(READY)[3:]
    qd0 = 0.2 * np.linalg.svd(jac)[2][3]                # a unit null direction, 0.2 rad/s
    t = np.array([100, 250, 500])                       # samples at dt = 1 ms
    for kn in (10.0, 0.0):
        gains = TaskGains(c=0.2, beta=1.0, k=2.0, phi=0.001, switching="sat", null_damping=kn)
        run = simulate_task(package, READY, qd0, hold, gains, dt=1e-3, duration=0.5)
        speed = np.linalg.norm(run.qd[t], axis=1)
        np.testing.assert_allclose(speed, 0.2 * np.exp(-kn * run.t[t]), rtol=0.03)
        assert run.max_error() < 1e-6


def test_generated_for_serial_arms_with_a_tool():
    assert has_task_law(load_robot("panda")) and has_task_law(load_robot("qianjiang3"))
    assert not has_task_law(load_robot("planar2"))       # n = 2
    assert not has_task_law(load_robot("general7"))      # no tool frame
    assert not has_task_law(load_robot("allegro_hand"))  # a tree
    assert not has_task_law(load_robot("solo12"))        # a floating base
    assert not hasattr(importlib.import_module("generated.planar2"), "task_fntsm_torque")


@pytest.mark.parametrize(("change", "message"), [
    ({"c": (1.0, 2.0)}, r"^TaskGains\.c: expected 3 values \(x, y, z\) or a scalar"),
    ({"k": -1.0}, r"^TaskGains\.k: every value must be > 0"),
    ({"p": 4}, r"^TaskGains\.p: must be a positive odd integer"),
    ({"p": 7, "q": 3}, r"^TaskGains\.p: need q < p < 2q"),
    ({"r": 1.0}, r"^TaskGains\.r: must be a finite number > 1"),
    ({"switching": "sat"}, r"^TaskGains\.phi: switching 'sat' needs every phi > 0"),
    ({"switching": "mass-scaled"}, r"^TaskGains\.switching: must be one of sign, sat"),
    ({"damping": -0.1}, r"^TaskGains\.damping: must be a finite number >= 0"),
    ({"null_damping": float("nan")}, r"^TaskGains\.null_damping: must be a finite number"),
    ({"beta": "x"}, r"^TaskGains\.beta: expected a number or a sequence of 3 numbers"),
])
def test_bad_gains_are_one_line_errors(change, message):
    fields = {"c": 0.2, "beta": 1.0, "k": 2.0, **change}
    with pytest.raises(ValueError, match=message) as info:
        TaskGains(**fields).vector()
    assert "\n" not in str(info.value)


def test_bad_circles_are_one_line_errors():
    for fields, message in (({"radius": 0.0}, "ToolCircle.radius"),
                            ({"frequency": -1.0}, "ToolCircle.frequency"),
                            ({"plane": "xx"}, "ToolCircle.plane"),
                            ({"centre": (0.0, 1.0)}, "ToolCircle.centre")):
        args = {"centre": (0.0, 0.0, 0.5), "radius": 0.05, "frequency": 0.5, **fields}
        with pytest.raises(ValueError, match=f"^{message}") as info:
            ToolCircle(**args)
        assert "\n" not in str(info.value)


def test_circle_derivatives():
    """ẋ and ẍ of ToolCircle are the derivatives of x (central differences)."""
    circle = ToolCircle((0.1, 0.2, 0.3), 0.07, 0.4, "xz", phase=0.3)
    t, h = np.linspace(0.0, 2.0, 7), 1e-5
    x, xd, xdd = circle(t)
    plus, minus = circle(t + h), circle(t - h)
    np.testing.assert_allclose(xd, (plus[0] - minus[0]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(xdd, (plus[1] - minus[1]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(x - (0.1, 0.2, 0.3), axis=1), 0.07)
    np.testing.assert_allclose(x[:, 1], 0.2)
