"""``kanegen show``: a 3D drawing of a robot's kinematic skeleton, to check a description
by looking (matplotlib, Agg canvas, no pyplot state; no meshes).

Two panels, home (q = 0) and the given configuration, each with: the skeleton as one
polyline a branch, base → joint points → the branch's last joint (a serial chain: one,
ending at the tool origin; a tree: one a leaf, the last joint's ending at the tool, the
others drawn thinner); every joint axis as a segment through its
point (revolute solid, prismatic dashed), numbered; every link's COM as a purple square with its
frame (x red, y green, z blue); the tool frame, larger; the frames on request
(``Robot.frames``), named. Positions come from the numeric POE path
(:mod:`sim.kinematics`): joint j's point is its home point moved by
e^{ξ̂₁q₁}⋯e^{ξ̂ⱼ₋₁qⱼ₋₁}, the COM frames g_sl_i(q), the tool g(q), a frame on link i
e^{ξ̂₁q₁}⋯e^{ξ̂ᵢqᵢ} g_f(0). For a URDF file the command takes ``--tip`` (the chain's end
and tool frame), ``--lock`` and ``--frame`` as ``generate --urdf`` does. The PNG is written
atomically (a temporary file in the same folder, then renamed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sympy as sp
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from codegen.robot import Robot
from sim import numeric
from sim.atomic import atomic_write
from sim.kinematics import forward_kinematics, prefixes

DPI = 110
AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")


#: The largest |q| drawn: a revolute joint's angle [rad] and a prismatic joint's travel [m]
#: (beyond them the drawing's limits lose every link).
MAX_ANGLE = 1e4
MAX_TRAVEL = 1e3


class ConfigurationError(ValueError):
    """A configuration given to ``show`` is not usable (wrong length, not finite)."""


@dataclass(frozen=True)
class Skeleton:
    """What one panel draws, in the base frame: joint points and unit axes (n, 3),
    COM frames (n, 4, 4), the tool pose (4, 4), each joint's axis line style (its kind's,
    :attr:`codegen.joints.base.JointKind.line_style`), the poses (4, 4) of the frames
    on request by name, and the parent array λ (:attr:`codegen.robot.Robot.parent_array`)."""

    points: np.ndarray
    axes: np.ndarray
    coms: np.ndarray
    tool: np.ndarray
    styles: tuple[str, ...]
    frames: dict[str, np.ndarray]
    parents: tuple[int, ...]

    def _path(self, joint: int) -> list[int]:
        """κ(joint): the joints from the base to ``joint``, base first."""
        path = []
        while joint >= 0:
            path.append(joint)
            joint = self.parents[joint]
        return path[::-1]

    @property
    def chain(self) -> np.ndarray:
        """The tool's polyline: base origin, the points of the last joint's support κ(n−1)
        (a serial chain: every joint), tool origin."""
        return np.vstack([np.zeros(3), self.points[self._path(len(self.points) - 1)],
                          self.tool[:3, 3]])

    @property
    def branches(self) -> list[np.ndarray]:
        """The other leaves' polylines (none on a serial chain): base origin, then the
        points of κ(leaf), for each joint that carries no other, in order."""
        carriers = set(self.parents)
        return [np.vstack([np.zeros(3), self.points[self._path(j)]])
                for j in range(len(self.points) - 1) if j not in carriers]


def check_configuration(robot: Robot, q: Sequence[float] | None) -> np.ndarray:
    """``q`` as an array (zeros for None); raises :class:`ConfigurationError`, one line."""
    if q is None:
        return np.zeros(robot.dof)
    values = np.asarray(q, dtype=float).ravel()
    if values.size != robot.dof:
        raise ConfigurationError(
            f"--q has {values.size} values but {robot.name} has {robot.dof} joints "
            f"({', '.join(j.name for j in robot.joints)}); give {robot.dof} comma-separated "
            "values in rad (m for prismatic joints)")
    bad = [str(v) for v in values if not math.isfinite(v)]
    if bad:
        raise ConfigurationError(f"--q has the non-finite value {bad[0]}; give finite numbers")
    for joint, value in zip(robot.joints, values, strict=True):
        angle = joint.kind.trigonometric   # an angle coordinate (else a travel)
        bound, unit = (MAX_ANGLE, "rad") if angle else (MAX_TRAVEL, "m")
        if abs(value) > bound:
            raise ConfigurationError(f"--q {joint.name}: {value:g} {unit} is beyond ±{bound:g} "
                                     f"{unit}; give {'an angle' if angle else 'a travel'} "
                                     "within it")
    return values


def skeleton(robot: Robot, q: np.ndarray, overrides=None) -> Skeleton:
    """The skeleton of ``robot`` at ``q`` (parameters at their defaults, or ``overrides``)."""
    numbers = robot.numeric(overrides)
    values = {p.symbol: sp.Float(v, 17) for p, v in
              zip(robot.parameters, robot.values(overrides).values(), strict=True)}
    poses = prefixes(numbers, q)
    parents = robot.parent_array
    points, axes = [], []
    for j, joint in enumerate(robot.joints):
        g = poses[parents[j] + 1]   # joint j moves with the link it is mounted on
        axis = np.array(sp.Matrix(joint.axis).xreplace(values).evalf(17), dtype=float).ravel()
        axes.append(g[:3, :3] @ (axis / np.linalg.norm(axis)))
        if joint.kind.has_point:   # else the axis is drawn through the parent's point
            home = np.array(sp.Matrix(joint.point).xreplace(values).evalf(17),
                            dtype=float).ravel()
            points.append(g[:3, :3] @ home + g[:3, 3])
        else:
            points.append(points[parents[j]] if parents[j] >= 0 else np.zeros(3))
    frames = {f.name: poses[f.link + 1] @ np.array(sp.Matrix(f.home).xreplace(values)
                                                   .evalf(17), dtype=float)
              for f in robot.frames}
    return Skeleton(np.array(points), np.array(axes), numeric.link_poses(numbers, q),
                    forward_kinematics(numbers, q),
                    tuple(j.kind.line_style for j in robot.joints), frames, parents)


def _scale(skeletons: Sequence[Skeleton]) -> float:
    extent = np.vstack([s.chain for s in skeletons] + [s.points for s in skeletons]
                       + [s.coms[:, :3, 3] for s in skeletons])
    return max(float(np.ptp(extent, axis=0).max()), 0.2)


def _triad(ax, pose: np.ndarray, length: float, width: float, gid: str) -> None:
    for k in range(3):
        tip = pose[:3, 3] + length * pose[:3, k]
        ax.plot(*zip(pose[:3, 3], tip, strict=True), color=AXIS_COLORS[k], lw=width, gid=gid)


def _panel(ax, robot: Robot, s: Skeleton, title: str, size: float, tag: str) -> None:
    chain = s.chain
    ax.plot(chain[:, 0], chain[:, 1], chain[:, 2], color="0.25", lw=2.0, marker="o", ms=3,
            gid=f"chain-{tag}")
    for k, branch in enumerate(s.branches):
        ax.plot(branch[:, 0], branch[:, 1], branch[:, 2], color="0.45", lw=1.5, marker="o",
                ms=2.5, gid=f"branch-{tag}-{k}")
    half = 0.12 * size
    for j, (point, axis) in enumerate(zip(s.points, s.axes, strict=True)):
        ends = np.array([point - half * axis, point + half * axis])
        ax.plot(ends[:, 0], ends[:, 1], ends[:, 2], color="tab:orange", lw=2.5,
                ls=s.styles[j], gid=f"axis-{tag}-{j}")
        ax.text(*(point + 1.15 * half * axis), f"{j + 1}", color="tab:orange", fontsize=8)
    for pose in s.coms:
        ax.scatter(*pose[:3, 3], color="tab:purple", marker="s", s=16, depthshade=False)
        _triad(ax, pose, 0.06 * size, 1.0, f"com-{tag}")
    _triad(ax, s.tool, 0.15 * size, 2.5, f"tool-{tag}")
    ax.text(*s.tool[:3, 3], " tool", fontsize=8)
    for name, pose in s.frames.items():
        _triad(ax, pose, 0.1 * size, 1.8, f"frame-{tag}-{name}")
        ax.text(*pose[:3, 3], f" {name}", fontsize=7)
    drawn = np.vstack([chain, s.points])
    centre = (drawn.max(axis=0) + drawn.min(axis=0)) / 2
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - 0.6 * size, c + 0.6 * size)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(title, fontsize=9)


def figure(robot: Robot, q: np.ndarray) -> tuple[Figure, tuple[Skeleton, Skeleton]]:
    """The two-panel figure (home, ``q``) and the skeletons it draws."""
    home, moved = skeleton(robot, np.zeros(robot.dof)), skeleton(robot, q)
    fig = Figure(figsize=(11, 5.5), layout="constrained")
    FigureCanvasAgg(fig)
    size = _scale([home, moved])
    qtext = ", ".join(f"{v:.3g}" for v in q)
    for k, (s, title, tag) in enumerate(((home, "home, q = 0", "home"),
                                         (moved, f"q = [{qtext}]", "q"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        _panel(ax, robot, s, title, size, tag)
    fig.suptitle(f"{robot.name}: joint axes (orange, numbered; dashed = prismatic), link COMs "
                 "(purple) with their frames, tool frame (x red, y green, z blue)", fontsize=10)
    return fig, (home, moved)


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically."""
    return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=DPI))


def show(robot: Robot, q: Sequence[float] | None, path: Path) -> tuple[Path, Skeleton]:
    """Check ``q``, draw, write ``path``; returns the path and the skeleton at ``q``."""
    values = check_configuration(robot, q)
    fig, (_, moved) = figure(robot, values)
    return save(fig, path), moved
