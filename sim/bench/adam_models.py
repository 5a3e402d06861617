"""adam's KinDynComputations beside kanegen's jax and torch modules: one robot, both sides.

adam (``adam-robotics`` 0.5.0, "Automatic Differentiation for rigid-body-dynamics
AlgorithMs") computes every quantity of a floating-base model from a URDF and a list of
joint names; kanegen's modules are the generated straight lines. This module builds
both for a shipped robot and states the map between their conventions once
(:class:`Pair`), for the parity test (``tests/test_adam_parity.py``) and the benchmark
(:mod:`sim.bench.adam`).

Conventions, kanegen -> adam:

- adam's velocity representation is ``BODY_FIXED_REPRESENTATION``: the base velocity
  [v_b; ω_b] in the base frame, linear first, which is Pinocchio's free-flyer (LOCAL)
  velocity and kanegen's. So M, h = C v + G, G and q̈ of the two agree entry by entry on a
  floating base, with no transformation.
- Floating base: kanegen's q = [p; quaternion (x, y, z, w); s] becomes adam's base
  transform H = [[R(quat), p], [0, 1]] (the base frame in the world) and joint positions
  s; kanegen's v = [v_b; ω_b; ṡ] becomes adam's base velocity v[:6] and joint velocities
  v[6:]. adam's ``aba`` takes the joint torques only: kanegen's τ with a zero base wrench.
- Fixed base (panda): adam models every robot on a floating base; H = identity and a
  zero base velocity, and kanegen's quantities are adam's joint blocks (M[6:, 6:],
  h[6:], G[6:], J[:, 6:]). adam has no fixed-base forward dynamics (its ``aba`` lets the
  base move): q̈ is ``solve(M[6:, 6:], τ - h[6:])`` of adam's own M and h.
- Frame Jacobians: adam's body-fixed ``jacobian(frame)`` is the frame's twist in its own
  coordinates with rows [v; ω]; kanegen's ``jacobian_local`` has rows [ω; v]
  (:func:`kanegen_rows`).
- Gravity: adam's gravity vector [0, 0, -g, 0, 0, 0] with kanegen's runtime ``g``
  (its default).

Two workarounds for adam 0.5.0 on this stack, both outside the quantities compared:

- Its motion subspace of a prismatic joint stacks arrays of shapes (1,) and (3,) and
  fails for every backend, even for a joint left out of the list; panda's fingers are
  locked at 0 by kanegen, so :func:`adam_urdf` makes the locked joints ``fixed`` (the
  same rigid body).
- adam pins ``jax<=0.6.0``; on jax 0.10.2 its ``asarray(x, device=<cpu device>)``
  fails on tracers (``'SingleDeviceSharding' object has no attribute 'spec'``), so
  ``jax.jit``/``jax.vmap`` of its functions fail. The jax factory's device is set to
  None (JAX's default device, the same CPU) after construction.
"""

from __future__ import annotations

import contextlib
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from codegen.emit import generate
from codegen.loaders import SHIPPED, codegen_options, load_robot, shipped_path

#: Robots of the comparison -> the frame whose Jacobian is compared (a fixed-base tool
#: frame; a floating robot's frame on request).
FRAMES = {"panda": "panda_hand_tcp", "solo12": "FL_FOOT"}
#: The quantities compared (kanegen's function names; the frame's Jacobian and forward
#: kinematics are ``jacobian``/``forward_kinematics`` here).
FUNCTIONS = ("mass_matrix", "nonlinear_effects", "gravity", "jacobian", "forward_dynamics")
#: Function -> the state inputs it takes, in kanegen's order.
INPUTS = {"mass_matrix": ("q",), "nonlinear_effects": ("q", "v"), "gravity": ("q",),
          "jacobian": ("q",), "forward_kinematics": ("q",), "center_of_mass": ("q",),
          "forward_dynamics": ("q", "v", "tau")}


def adam_urdf(robot: str) -> str:
    """The shipped URDF of ``robot`` as text, its locked joints made ``fixed`` (they are
    held at 0 by kanegen; adam 0.5.0 cannot build a prismatic joint)."""
    tree = ET.parse(shipped_path(robot))
    locked = set(SHIPPED[robot].lock)
    for joint in tree.getroot().iter("joint"):
        if joint.get("name") in locked:
            joint.set("type", "fixed")
    return ET.tostring(tree.getroot(), encoding="unicode")


@contextlib.contextmanager
def _quiet_urdf_parser() -> Iterator[None]:
    """urdf_parser_py prints one line per attribute it does not know (panda's
    ``<dynamics D= K= ...>``); silenced while adam reads the file."""
    from urdf_parser_py.xml_reflection import core

    before = core.on_error
    core.on_error = lambda message: None
    try:
        yield
    finally:
        core.on_error = before


def adam_jax(robot: str, joints: list[str], g: float):
    """adam's jax KinDynComputations of ``robot`` (float64, body-fixed velocities)."""
    import jax.numpy as jnp
    from adam import Representations
    from adam.jax import KinDynComputations

    with _quiet_urdf_parser():
        kd = KinDynComputations(adam_urdf(robot), joints,
                                gravity=jnp.asarray([0.0, 0.0, -g, 0.0, 0.0, 0.0]))
    kd.rbdalgos.math.factory._device = None   # jax 0.10.2: see the module's docstring
    kd.set_frame_velocity_representation(Representations.BODY_FIXED_REPRESENTATION)
    return kd


def adam_torch(robot: str, joints: list[str], g: float):
    """adam's pytorch KinDynComputations of ``robot`` (float64 on the CPU, body-fixed)."""
    import torch
    from adam import Representations
    from adam.pytorch import KinDynComputations

    with _quiet_urdf_parser():
        kd = KinDynComputations(adam_urdf(robot), joints, device=torch.device("cpu"),
                                dtype=torch.float64,
                                gravity=torch.tensor([0.0, 0.0, -g, 0.0, 0.0, 0.0],
                                                       dtype=torch.float64))
    kd.set_frame_velocity_representation(Representations.BODY_FIXED_REPRESENTATION)
    return kd


def generate_modules(root: Path, robot: str, derivatives: bool | None = None
                     ) -> tuple[ModuleType, ModuleType]:
    """(jax module, torch module) of ``robot`` generated into ``root/robot/`` (written only
    if absent) with its shipped options, or with the derivative functions or not
    (``derivatives``: their ``custom_jvp``/``autograd.Function`` wrappers change no value),
    imported from their files."""
    folder = root / robot
    if not (folder / f"{robot}_jax.py").is_file() or not (folder / f"{robot}_torch.py").is_file():
        if derivatives is None:
            derivatives = codegen_options(robot)["derivatives"]
        generate(load_robot(robot), root, backends=("jax", "torch"), derivatives=derivatives)
    return (module_from_file(folder / f"{robot}_jax.py"),
            module_from_file(folder / f"{robot}_torch.py"))


def module_from_file(path: Path) -> ModuleType:
    """Import one generated module from its file (no package import, no C build)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(f"{path.stem}_adam_bench", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def quaternion_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) in (x, y, z, w) order."""
    x, y, z, w = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    rows = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def kanegen_rows(adam_jacobian: np.ndarray) -> np.ndarray:
    """adam's Jacobian rows [v; ω] in kanegen's order [ω; v]."""
    return np.concatenate([adam_jacobian[..., 3:, :], adam_jacobian[..., :3, :]], axis=-2)


@dataclass(frozen=True)
class States:
    """Random states of one robot, both sides' inputs: kanegen's q (..., nq), v (..., nv),
    τ (..., nv; a floating base's wrench zero) and adam's H (..., 4, 4), s, base
    velocity (..., 6), ṡ and joint torques."""

    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    H: np.ndarray
    s: np.ndarray
    base_velocity: np.ndarray
    sd: np.ndarray
    joint_tau: np.ndarray

    def kanegen(self, function: str) -> tuple[np.ndarray, ...]:
        """kanegen's inputs of ``function`` (:data:`INPUTS`) at these states."""
        return tuple(getattr(self, name) for name in INPUTS[function])


def draw_states(rng: np.random.Generator, n: int, floating: bool, batch: tuple[int, ...] = ()
                ) -> States:
    """Joint values and rates uniform in [-1.5, 1.5], torques in [-1, 1]; a floating base
    at a normal position with a random unit quaternion and a uniform velocity."""
    s = rng.uniform(-1.5, 1.5, (*batch, n))
    sd = rng.uniform(-1.5, 1.5, (*batch, n))
    joint_tau = rng.uniform(-1.0, 1.0, (*batch, n))
    H = np.broadcast_to(np.eye(4), (*batch, 4, 4)).copy()
    if not floating:
        return States(s, sd, joint_tau, H, s, np.zeros((*batch, 6)), sd, joint_tau)
    p = rng.normal(size=(*batch, 3))
    quat = rng.normal(size=(*batch, 4))
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    base_velocity = rng.uniform(-1.0, 1.0, (*batch, 6))
    H[..., :3, :3] = quaternion_matrix(quat)
    H[..., :3, 3] = p
    q = np.concatenate([p, quat, s], axis=-1)
    v = np.concatenate([base_velocity, sd], axis=-1)
    tau = np.concatenate([np.zeros((*batch, 6)), joint_tau], axis=-1)
    return States(q, v, tau, H, s, base_velocity, sd, joint_tau)


@dataclass(frozen=True)
class Pair:
    """One robot: kanegen's jax and torch modules and adam's two KinDynComputations."""

    robot: str
    floating: bool
    dof: int
    frame: str
    kanegen_jax: ModuleType
    kanegen_torch: ModuleType
    adam_jax: Any
    adam_torch: Any

    def kanegen_function(self, framework: str, function: str) -> Callable:
        """kanegen's function of ``framework`` ("jax", "torch") by its name here."""
        module = self.kanegen_jax if framework == "jax" else self.kanegen_torch
        suffix = f"_{self.frame}" if self.floating else ""
        name = {"jacobian": f"jacobian_local{suffix}",
                "forward_kinematics": f"forward_kinematics{suffix}"}.get(function, function)
        return getattr(module, name)

    def adam_function(self, framework: str, function: str) -> Callable:
        """adam's counterpart of kanegen's ``function``, taking adam's inputs
        (:meth:`adam_inputs`) and giving kanegen's shape (a fixed base's joint block;
        the Jacobian's rows still [v; ω])."""
        kd = self.adam_jax if framework == "jax" else self.adam_torch
        frame = self.frame
        whole = {
            "mass_matrix": kd.mass_matrix,
            "nonlinear_effects": kd.bias_force,
            "gravity": kd.gravity_term,
            "jacobian": lambda H, s: kd.jacobian(frame, H, s),
            "forward_kinematics": lambda H, s: kd.forward_kinematics(frame, H, s),
            "center_of_mass": kd.CoM_position,
        }
        if function == "forward_dynamics":
            if self.floating:
                return kd.aba
            solve = _solver(framework)

            def forward_dynamics(H, s, base_velocity, sd, tau):
                M = kd.mass_matrix(H, s)[..., 6:, 6:]
                h = kd.bias_force(H, s, base_velocity, sd)[..., 6:]
                return solve(M, tau - h)

            return forward_dynamics
        f = whole[function]
        if self.floating or function in ("forward_kinematics", "center_of_mass"):
            return f
        if function == "mass_matrix":
            return lambda *args: f(*args)[..., 6:, 6:]
        if function == "jacobian":
            return lambda *args: f(*args)[..., :, 6:]
        return lambda *args: f(*args)[..., 6:]

    @staticmethod
    def adam_inputs(function: str, states: States) -> tuple[np.ndarray, ...]:
        """adam's inputs of ``function`` at ``states``."""
        if function in ("mass_matrix", "gravity", "jacobian", "forward_kinematics",
                        "center_of_mass"):
            return states.H, states.s
        if function == "nonlinear_effects":
            return states.H, states.s, states.base_velocity, states.sd
        return states.H, states.s, states.base_velocity, states.sd, states.joint_tau


def _solver(framework: str) -> Callable:
    """``solve(A, b)`` of batched matrices and vectors in ``framework``."""
    if framework == "jax":
        import jax.numpy as jnp

        return lambda A, b: jnp.linalg.solve(A, b[..., None])[..., 0]
    import torch

    return lambda A, b: torch.linalg.solve(A, b)


def make_pair(root: Path, robot: str, derivatives: bool | None = None) -> Pair:
    """Generate ``robot``'s jax and torch modules into ``root`` (if absent;
    ``derivatives`` as :func:`generate_modules`) and build adam's models of it (see the
    module docstring for the conventions)."""
    if robot not in FRAMES:
        raise ValueError(f"no adam comparison of {robot!r}: choose one of {', '.join(FRAMES)}")
    jax_module, torch_module = generate_modules(root, robot, derivatives)
    floating = SHIPPED[robot].floating
    joints = _joints(root, robot)
    g = float(dict(zip(jax_module.PARAMETERS, jax_module.DEFAULTS, strict=True))["g"])
    return Pair(robot, floating, len(joints), FRAMES[robot], jax_module, torch_module,
                adam_jax(robot, joints, g), adam_torch(robot, joints, g))


def _joints(root: Path, robot: str) -> list[str]:
    """The joint names of the generated package's manifest, in kanegen's order."""
    import json

    manifest = json.loads((root / robot / "manifest.json").read_text(encoding="utf-8"))
    return list(manifest["joints"])
