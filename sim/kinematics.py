"""Frame kinematics on the numeric path (POE with numpy), and the tool frame in
Pinocchio's model: the references of the benchmark and of ``kanegen show``.

A frame is rigidly attached to link ``link`` (0-based) with pose ``home`` at q = 0: by
default the tool frame on the last link (:func:`tool_home`); a link given without a
``home``, its COM frame.

Conventions as :mod:`codegen.kinematics`: twists [ω; v]; Jacobians ``world`` (spatial),
``local`` (body), ``local_world_aligned`` ([ω; ṗ] in base axes); J̇q̇ = [α; p̈] at q̈ = 0
in base axes. Computed here from the screws directly (Murray, Li & Sastry §3.4), over the
joints κ(link) that support the link (a tree's other columns are 0): J_s columns
ξ'ⱼ = Ad_{g_λ(j)} ξⱼ with g_λ(j) = Π_{k ∈ κ(λ(j))} e^{ξ̂ₖqₖ}, their rates
ξ̇'ⱼ = [V_λ(j), ξ'ⱼ] with V_λ(j) = Σ_{k ∈ κ(λ(j))} ξ'ₖq̇ₖ, and p̈ = A_v + A_ω × p + ω × ṗ
for the spatial acceleration A = J̇_s q̇.
"""

from __future__ import annotations

import numpy as np

from codegen.robot import NumericRobot, Robot
from sim.numeric import ad, adjoint, hat, inverse, joint_prefixes, spatial_screws, support

__all__ = ["forward_kinematics", "jacobian", "jacobian_dot_qd", "jacobian_local",
           "jacobian_local_world_aligned", "jacobian_world", "pinocchio_tool_model",
           "prefixes", "tool_placement"]


def tool_home(robot: NumericRobot) -> np.ndarray:
    """The tool frame at home, or the last link's COM frame when there is none."""
    return robot.tool if robot.tool is not None else robot.homes[-1]


def _frame(robot: NumericRobot, link: int | None, home: np.ndarray | None
           ) -> tuple[int, np.ndarray]:
    """(link, home) with the defaults: no link, the last with :func:`tool_home`; a link
    without ``home``, its COM frame."""
    if link is None:
        return robot.dof - 1, tool_home(robot) if home is None else home
    return link, robot.homes[link] if home is None else home


def prefixes(robot: NumericRobot, q: np.ndarray) -> list[np.ndarray]:
    """g_0 = 1, g_{i+1} = Π_{j ∈ κ(i)} e^{ξ̂ⱼqⱼ} (base first) for i = 0..n−1: link i's
    motion; on a serial chain g_j = e^{ξ̂₁q₁}⋯e^{ξ̂ⱼqⱼ}."""
    return list(joint_prefixes(robot, q))


def forward_kinematics(robot: NumericRobot, q: np.ndarray, link: int | None = None,
                       home: np.ndarray | None = None) -> np.ndarray:
    """4×4 pose g(q) = Π_{j ∈ κ(link)} e^{ξ̂ⱼqⱼ} g(0) of the frame (default the tool's)."""
    link, home = _frame(robot, link, home)
    return joint_prefixes(robot, q)[link + 1] @ home


def _spatial(robot: NumericRobot, q: np.ndarray, link: int) -> np.ndarray:
    """6×n spatial Jacobian of link ``link``: columns ξ'ⱼ for j ∈ κ(link), else 0."""
    path = support(robot, link)
    out = np.zeros((6, robot.dof))
    out[:, path] = spatial_screws(robot, q)[path].T
    return out


def jacobian(robot: NumericRobot, q: np.ndarray, frame: str = "local_world_aligned",
             link: int | None = None, home: np.ndarray | None = None) -> np.ndarray:
    """6×n Jacobian of the frame (default the tool's) in ``frame`` (world, local,
    local_world_aligned)."""
    link, home = _frame(robot, link, home)
    spatial = _spatial(robot, q, link)
    g = forward_kinematics(robot, q, link, home)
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


def jacobian_dot_qd(robot: NumericRobot, q: np.ndarray, qd: np.ndarray,
                    link: int | None = None, home: np.ndarray | None = None) -> np.ndarray:
    """J̇q̇ = [α; p̈] of the frame (default the tool's) at q̈ = 0, base axes."""
    link, home = _frame(robot, link, home)
    spatial = _spatial(robot, q, link)
    velocity = np.zeros(6)
    acceleration = np.zeros(6)
    for j in support(robot, link):
        acceleration += ad(velocity) @ spatial[:, j] * qd[j]
        velocity += spatial[:, j] * qd[j]
    p = forward_kinematics(robot, q, link, home)[:3, 3]
    w = velocity[:3]
    pdot = velocity[3:] + np.cross(w, p)
    linear = acceleration[3:] + np.cross(acceleration[:3], p) + np.cross(w, pdot)
    return np.concatenate([acceleration[:3], linear])


def tool_placement(robot: Robot, overrides=None) -> np.ndarray:
    """The tool frame's 4×4 placement in the last joint's frame of
    :func:`sim.pinocchio_model.pinocchio_model` (from that model's home placements)."""
    from sim.pinocchio_model import home_placements, joint_numbers

    joints, _ = joint_numbers(robot, overrides)
    return inverse(home_placements(joints)[-1]) @ tool_home(robot.numeric(overrides))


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
