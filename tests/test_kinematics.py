"""Tool-frame kinematics against Pinocchio (built independently), the POE numeric path
and finite differences: pose, the three Jacobians and J̇q̇, to 1e-9.

Pinocchio's Motion order is [v; ω]; ours is [ω; v]: :func:`ours_order` maps its rows.
URDF robots are checked against Pinocchio's own URDF parser with the tip link's frame;
TOML robots and random chains against :func:`sim.pinocchio_model.pinocchio_model` with
the tool frame added at its home placement in the last joint's frame.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
from conftest import SHIPPED
from hypothesis import HealthCheck, given, settings
from random_robots import chains, random_robot_dict
from tolerances import assert_close

from codegen.kinematics import FRAMES, frame_kinematics
from codegen.loaders import SHIPPED as SHIPPED_SPECS
from codegen.loaders import load_robot, shipped_path
from codegen.loaders.poe_toml import robot_from_dict
from codegen.robot import Robot
from codegen.symbols import joint_symbols, trig_definitions
from sim import kinematics as numeric_kinematics
from sim.kinematics import pinocchio_tool_model

PIN_FRAMES = {"world": pin.ReferenceFrame.WORLD, "local": pin.ReferenceFrame.LOCAL,
              "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED}


def ours_order(motion: np.ndarray) -> np.ndarray:
    """Pinocchio's [v; ω] rows as [ω; v]."""
    return np.concatenate([motion[3:], motion[:3]])


@functools.cache
def evaluator(robot: Robot):
    """f(q, qd, p) -> (pose 4×4, {frame: J 6×n}, J̇q̇ 6) from the symbolic expressions."""
    n = robot.dof
    q, qd, _ = joint_symbols(n)
    kin = frame_kinematics(robot, q, qd)
    definitions = [*trig_definitions(robot.resolved(), q), *kin.definitions]
    params = [p.symbol for p in robot.runtime_parameters]
    outputs = [list(kin.pose), *(list(kin.jacobians[f]) for f in FRAMES), list(kin.bias)]
    f = sp.lambdify([list(q), list(qd), params], outputs, modules="numpy",
                    cse=lambda e: (definitions, e))

    def call(qv, qdv, p):
        values = [np.array(v, dtype=float) for v in f(qv, qdv, p)]
        jac = {frame: values[1 + k].reshape(6, n) for k, frame in enumerate(FRAMES)}
        return values[0].reshape(4, 4), jac, values[-1]
    return call


def defaults(robot: Robot) -> np.ndarray:
    return np.array([p.value for p in robot.runtime_parameters])


def pinocchio_reference(model, frame_id: int, q, qd) -> tuple:
    data = model.createData()
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    pose = data.oMf[frame_id].homogeneous
    jac = {}
    for name, rf in PIN_FRAMES.items():
        j = np.asarray(pin.computeFrameJacobian(model, data, q, frame_id, rf)).reshape(6, -1)
        jac[name] = np.vstack([j[3:], j[:3]])
    pin.forwardKinematics(model, data, q, qd, np.zeros(model.nv))
    acc = pin.getFrameClassicalAcceleration(model, data, frame_id,
                                            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return pose, jac, ours_order(acc.vector)


@functools.cache
def urdf_model(name: str):
    """Pinocchio's URDF parser on a shipped URDF, locked joints reduced, the tip's frame."""
    spec = SHIPPED_SPECS[name]
    model = pin.buildModelFromUrdf(str(shipped_path(name)))
    locked = [model.getJointId(j) for j in spec.lock]
    if locked:
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    return model, model.getFrameId(spec.tip)


def check(robot: Robot, model, frame_id: int, rng, states: int = 4) -> None:
    f = evaluator(robot)
    p = defaults(robot)
    for _ in range(states):
        q, qd = rng.uniform(-np.pi, np.pi, size=(2, robot.dof))
        pose, jac, bias = f(q, qd, p)
        ref_pose, ref_jac, ref_bias = pinocchio_reference(model, frame_id, q, qd)
        assert_close(pose, ref_pose, 1e-9, f"{robot.name} pose")
        for frame in FRAMES:
            assert_close(jac[frame], ref_jac[frame], 1e-9, f"{robot.name} J {frame}")
        assert_close(bias, ref_bias, 1e-9, f"{robot.name} Jdot qd")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_robots_agree_with_pinocchio(name, rng):
    robot = load_robot(name)
    if SHIPPED_SPECS[name].file.endswith(".urdf") and SHIPPED_SPECS[name].tip is not None:
        model, frame_id = urdf_model(name)
    else:
        model, frame_id = pinocchio_tool_model(robot)
    check(robot, model, frame_id, rng)


def with_tool(seed: int, dof: int) -> Robot:
    doc = random_robot_dict(seed, dof)
    rng = np.random.default_rng(seed + 1)
    from sim.bench.synthetic import random_rotation

    doc["tool"] = {"position": rng.uniform(-0.5, 0.5, 3).tolist(),
                   "rotation": random_rotation(rng).tolist()}
    return robot_from_dict(doc, source=f"<random seed={seed} with tool>")


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains)
def test_random_chains_agree_with_pinocchio_and_the_poe_path(chain):
    seed, dof = chain
    robot = with_tool(seed, dof)
    model, frame_id = pinocchio_tool_model(robot)
    rng = np.random.default_rng(seed)
    check(robot, model, frame_id, rng, states=2)
    numbers = robot.numeric()
    q, qd = rng.uniform(-np.pi, np.pi, size=(2, dof))
    pose, jac, bias = evaluator(robot)(q, qd, defaults(robot))
    assert_close(pose, numeric_kinematics.forward_kinematics(numbers, q), 1e-9, "POE pose")
    for frame in FRAMES:
        assert_close(jac[frame], numeric_kinematics.jacobian(numbers, q, frame), 1e-9,
                     f"POE J {frame}")
    assert_close(bias, numeric_kinematics.jacobian_dot_qd(numbers, q, qd), 1e-9, "POE Jdot qd")


def test_planar2_with_other_parameters_agrees_with_pinocchio(rng):
    robot = load_robot("planar2")
    overrides = {p.name: p.value * rng.uniform(0.5, 2.0) for p in robot.runtime_parameters}
    model, frame_id = pinocchio_tool_model(robot, overrides)
    p = np.array([robot.values(overrides)[p.name] for p in robot.runtime_parameters])
    q, qd = rng.uniform(-np.pi, np.pi, size=(2, 2))
    pose, jac, bias = evaluator(robot)(q, qd, p)
    ref_pose, ref_jac, ref_bias = pinocchio_reference(model, frame_id, q, qd)
    assert_close(pose, ref_pose, 1e-9, "pose")
    assert_close(jac["local"], ref_jac["local"], 1e-9, "J local")
    assert_close(bias, ref_bias, 1e-9, "Jdot qd")


def _twist_of_pose_rate(g: np.ndarray, gdot: np.ndarray) -> np.ndarray:
    """[ω; ṗ] in base axes from ġ: ω̂ = Ṙ Rᵀ."""
    w_hat = gdot[:3, :3] @ g[:3, :3].T
    return np.array([w_hat[2, 1], w_hat[0, 2], w_hat[1, 0], *gdot[:3, 3]])


@pytest.mark.parametrize("name", ["puma560", "ur5", "general7"])
def test_finite_differences(name, rng):
    """J q̇ = d/dt g (central differences along q̇), J̇q̇ = d/dt (J q̇) along q̇."""
    robot = load_robot(name)
    f, p = evaluator(robot), defaults(robot)
    q, qd = rng.uniform(-np.pi, np.pi, size=(2, robot.dof))
    h = 1e-6
    plus, minus = f(q + h * qd, qd, p), f(q - h * qd, qd, p)
    pose, jac, bias = f(q, qd, p)
    twist = _twist_of_pose_rate(pose, (plus[0] - minus[0]) / (2 * h))
    assert_close(jac["local_world_aligned"] @ qd, twist, 1e-7, "J qd vs d/dt pose")
    rate = (plus[1]["local_world_aligned"] @ qd - minus[1]["local_world_aligned"] @ qd) / (2 * h)
    assert_close(bias, rate, 1e-6, "Jdot qd vs d/dt (J qd)")
    # the three frames are one twist: world = Ad_g local, lwa = world shifted to p
    rot, pos = pose[:3, :3], pose[:3, 3]
    local = jac["local"]
    assert_close(jac["local_world_aligned"], np.vstack([rot @ local[:3], rot @ local[3:]]),
                 1e-12, "lwa = R local")
    assert_close(jac["world"][3:], jac["local_world_aligned"][3:]
                 + np.cross(pos, jac["world"][:3].T).T, 1e-12, "world v = v_p + p x w")


@pytest.mark.parametrize("name", ["planar2", "panda"])
def test_generated_backends_agree_with_pinocchio(name, rng):
    """The shipped package's C, numpy, CasADi VM and CasADi C, one state and batched."""
    import importlib

    pkg = importlib.import_module(f"generated.{name}")
    robot = load_robot(name)
    if SHIPPED_SPECS[name].file.endswith(".urdf") and SHIPPED_SPECS[name].tip is not None:
        model, frame_id = urdf_model(name)
    else:
        model, frame_id = pinocchio_tool_model(robot)
    casadi_vm, casadi_c = pkg.PACKAGE.casadi_functions, pkg.PACKAGE.casadi_c
    man = pkg.PACKAGE.manifest
    qs, qds = rng.uniform(-np.pi, np.pi, size=(2, 3, robot.dof))
    for k in range(3):
        ref_pose, ref_jac, ref_bias = pinocchio_reference(model, frame_id, qs[k], qds[k])
        refs = {"forward_kinematics": ref_pose, "jacobian_dot_qd": ref_bias,
                **{f"jacobian_{f}": ref_jac[f] for f in FRAMES}}
        for fname, ref in refs.items():
            args = [qs[k]] + ([qds[k]] if fname == "jacobian_dot_qd" else [])
            takes_p = "p" in man.function(fname).input_names
            vm_args = args + ([np.array(man.param_defaults)] if takes_p else [])
            values = {"c": getattr(pkg, fname)(*args),
                      "numpy": getattr(pkg.PACKAGE.numpy, fname)(*args),
                      "casadi-c": getattr(casadi_c, fname)(*args),
                      "casadi": np.array(casadi_vm[fname](*vm_args)).reshape(ref.shape)}
            for backend, value in values.items():
                assert_close(value, ref, 1e-9, f"{name} {fname} {backend}")
    batched = pkg.jacobian_dot_qd(qs, qds)
    assert batched.shape == (3, 6)
    assert_close(batched[1], pkg.jacobian_dot_qd(qs[1], qds[1]), 1e-15, "batch")
    assert pkg.forward_kinematics(qs).shape == (3, 4, 4)


def test_jacobian_convenience_names_the_frame(rng):
    import importlib

    pkg = importlib.import_module("generated.planar2")
    q = rng.uniform(-1, 1, 2)
    for frame in FRAMES:
        np.testing.assert_array_equal(pkg.jacobian(q, frame), getattr(pkg, f"jacobian_{frame}")(q))
    np.testing.assert_array_equal(pkg.jacobian(q, l1=0.5), pkg.jacobian_local_world_aligned(
        q, l1=0.5))
    with pytest.raises(ValueError, match="frame must be one of world, local"):
        pkg.jacobian(q, "base")
