"""Tool-frame kinematics on the numeric path (POE with numpy), and the tool frame in
Pinocchio's model: the references of the benchmark and of ``kanegen show``.

Conventions as :mod:`codegen.kinematics`: twists [ω; v]; Jacobians ``world`` (spatial),
``local`` (body), ``local_world_aligned`` ([ω; ṗ] in base axes); J̇q̇ = [α; p̈] at q̈ = 0
in base axes. Computed here from the screws directly (Murray, Li & Sastry §3.4):
J_s columns ξ'ⱼ = Ad_{g_{j−1}} ξⱼ with g_{j−1} = e^{ξ̂₁q₁}⋯e^{ξ̂ⱼ₋₁qⱼ₋₁}, their rates
ξ̇'ⱼ = [V_{j−1}, ξ'ⱼ] with V_{j−1} = Σ_{k<j} ξ'ₖq̇ₖ, and p̈ = A_v + A_ω × p + ω × ṗ for
the spatial acceleration A = J̇_s q̇.
"""

from __future__ import annotations

import numpy as np

from codegen.robot import NumericRobot, Robot
from sim.numeric import ad, adjoint, exp_twist, hat, inverse

__all__ = ["forward_kinematics", "jacobian", "jacobian_dot_qd", "jacobian_local",
           "jacobian_local_world_aligned", "jacobian_world", "pinocchio_tool_model",
           "prefixes", "tool_placement"]


def tool_home(robot: NumericRobot) -> np.ndarray:
    """The tool frame at home, or the last link's COM frame when there is none."""
    return robot.tool if robot.tool is not None else robot.homes[-1]


def prefixes(robot: NumericRobot, q: np.ndarray) -> list[np.ndarray]:
    """g_0 = 1, g_j = e^{ξ̂₁q₁}⋯e^{ξ̂ⱼqⱼ} for j = 0..n."""
    out = [np.eye(4)]
    for screw, angle in zip(robot.screws, q, strict=True):
        out.append(out[-1] @ exp_twist(screw, angle))
    return out


def forward_kinematics(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """4×4 tool pose g(q) = e^{ξ̂₁q₁}⋯e^{ξ̂ₙqₙ} g_t(0)."""
    return prefixes(robot, q)[-1] @ tool_home(robot)


def _spatial(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    poses = prefixes(robot, q)
    return np.array([adjoint(poses[j]) @ robot.screws[j] for j in range(robot.dof)]).T


def jacobian(robot: NumericRobot, q: np.ndarray, frame: str = "local_world_aligned"
             ) -> np.ndarray:
    """6×n Jacobian of the tool frame in ``frame`` (world, local, local_world_aligned)."""
    spatial = _spatial(robot, q)
    g = forward_kinematics(robot, q)
    if frame == "world":
        return spatial
    if frame == "local":
        return adjoint(inverse(g)) @ spatial
    if frame == "local_world_aligned":
        shift = np.eye(6)
        shift[3:, :3] = -hat(g[:3, 3])        # v_p = v + ω × p
        return shift @ spatial
    raise ValueError(f"unknown frame {frame!r}; frames: world, local, local_world_aligned")


def jacobian_world(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """The reference of the generated ``jacobian_world``: :func:`jacobian` in ``world``."""
    return jacobian(robot, q, "world")


def jacobian_local(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """The reference of the generated ``jacobian_local``: :func:`jacobian` in ``local``."""
    return jacobian(robot, q, "local")


def jacobian_local_world_aligned(robot: NumericRobot, q: np.ndarray) -> np.ndarray:
    """The reference of ``jacobian_local_world_aligned``: :func:`jacobian` in that frame."""
    return jacobian(robot, q, "local_world_aligned")


def jacobian_dot_qd(robot: NumericRobot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """J̇q̇ = [α; p̈] of the tool frame at q̈ = 0, base axes."""
    spatial = _spatial(robot, q)
    velocity = np.zeros(6)
    acceleration = np.zeros(6)
    for j in range(robot.dof):
        acceleration += ad(velocity) @ spatial[:, j] * qd[j]
        velocity += spatial[:, j] * qd[j]
    p = forward_kinematics(robot, q)[:3, 3]
    w = velocity[:3]
    pdot = velocity[3:] + np.cross(w, p)
    linear = acceleration[3:] + np.cross(acceleration[:3], p) + np.cross(w, pdot)
    return np.concatenate([acceleration[:3], linear])


def tool_placement(robot: Robot, overrides=None) -> np.ndarray:
    """The tool frame's 4×4 placement in the last joint's frame of
    :func:`sim.pinocchio_model.pinocchio_model` (from that model's home placements)."""
    from sim.pinocchio_model import joint_numbers

    joints, _ = joint_numbers(robot, overrides)
    home = np.eye(4)
    for j in joints:
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = j.rotation, j.translation
        home = home @ step
    return inverse(home) @ tool_home(robot.numeric(overrides))


def pinocchio_tool_model(robot: Robot, overrides=None):
    """(model, frame id): :func:`sim.pinocchio_model.pinocchio_model` with the tool frame
    added as an operational frame of the last joint."""
    import pinocchio as pin

    from sim.pinocchio_model import pinocchio_model

    model = pinocchio_model(robot, overrides)
    placement = tool_placement(robot, overrides)
    frame = pin.Frame("tool", model.njoints - 1, pin.SE3(placement[:3, :3], placement[:3, 3]),
                      pin.FrameType.OP_FRAME)
    return model, model.addFrame(frame)
