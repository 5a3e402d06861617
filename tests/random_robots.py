"""Random valid serial chains and kinematic trees for property tests, built as TOML-like
documents (trees: the chain's document with a parent array set on the robot)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import strategies as st

from codegen.loaders.poe_toml import robot_from_dict
from codegen.robot import Robot
from sim.bench.synthetic import random_rotation


def random_inertia(rng: np.random.Generator) -> np.ndarray:
    """R diag(a, b, c) Rᵀ with principal moments obeying the triangle inequality."""
    a, b = rng.uniform(0.05, 1.0, size=2)
    c = rng.uniform(abs(a - b) + 0.01, a + b - 0.01) if a + b - 0.01 > abs(a - b) + 0.01 else a
    rot = random_rotation(rng)
    inertia = rot @ np.diag([a, b, c]) @ rot.T
    return (inertia + inertia.T) / 2


def random_robot_dict(seed: int, dof: int, prismatic_share: float = 0.3) -> dict:
    """A valid robot document with random axes, offsets, frames and inertias."""
    rng = np.random.default_rng(seed)
    joints = []
    for i in range(dof):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        if rng.random() < 0.3:  # some exact, axis-aligned axes, as real robots have
            axis = np.eye(3)[rng.integers(3)]
        joint = {"name": f"j{i}", "type": "revolute", "axis": axis.tolist()}
        if rng.random() < prismatic_share:
            joint["type"] = "prismatic"
        else:
            joint["point"] = rng.uniform(-0.5, 0.5, size=3).tolist()
        joint["link"] = {
            "name": f"l{i}",
            "mass": float(rng.uniform(0.5, 5.0)),
            "com": rng.uniform(-0.5, 0.5, size=3).tolist(),
            "rotation": random_rotation(rng).tolist(),
            "inertia": random_inertia(rng).tolist(),
        }
        joints.append(joint)
    return {"name": f"random{seed}", "gravity": [0.0, 0.0, -9.81], "joints": joints}


def random_robot(seed: int, dof: int) -> Robot:
    return robot_from_dict(random_robot_dict(seed, dof), source=f"<random seed={seed}>")


#: Hypothesis strategy: (seed, dof) pairs for 1 to 7 joints.
chains = st.tuples(st.integers(0, 2**32 - 1), st.integers(1, 7))


def random_parents(rng: np.random.Generator, dof: int) -> tuple[int, ...]:
    """A random parent array λ in depth-first order: joint i continues the branch of joint
    i − 1 (λ(i) = i − 1) with probability ½, else hangs on the base (−1) or on any joint of
    the path κ(i − 1) from the base to joint i − 1, each equally likely; so every subtree is
    a contiguous range (Pinocchio's order). For dof ≥ 2 it branches: a draw that is a
    serial chain gets its last joint moved onto the base."""
    parents: list[int] = []
    for i in range(dof):
        path = [-1]
        j = i - 1
        while j >= 0:
            path.append(j)
            j = parents[j]
        parents.append(i - 1 if rng.random() < 0.5 else int(rng.choice(path)))
    if dof >= 2 and parents == list(range(-1, dof - 1)):
        parents[-1] = -1
    return tuple(parents)


def random_gravity(rng: np.random.Generator) -> list[float]:
    """A gravity vector of random direction and magnitude in [1, 15] m/s²."""
    direction = rng.normal(size=3)
    return (direction / np.linalg.norm(direction) * rng.uniform(1.0, 15.0)).tolist()


def random_tree(seed: int, dof: int, prismatic_share: float = 0.3) -> Robot:
    """A valid random kinematic tree of ``dof`` joints: the joints, axes, points, COM frames
    and full inertias of :func:`random_robot_dict` (revolute and prismatic joints, general
    and axis-aligned axes, random COM rotations, principal moments obeying the triangle
    inequality), a random gravity (:func:`random_gravity`) and ``parents`` from
    :func:`random_parents` (branching for dof ≥ 2, often several joints on the base)."""
    rng = np.random.default_rng([seed, dof, 29])
    doc = random_robot_dict(seed, dof, prismatic_share)
    doc["name"] = f"random_tree{seed}"
    doc["gravity"] = random_gravity(rng)
    robot = robot_from_dict(doc, source=f"<random tree seed={seed}>")
    return replace(robot, parents=random_parents(rng, dof))


#: Hypothesis strategy: (seed, dof) pairs for random trees of 2 to 8 joints.
trees = st.tuples(st.integers(0, 2**32 - 1), st.integers(2, 8))
