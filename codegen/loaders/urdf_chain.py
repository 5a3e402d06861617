"""The moving joints of a parsed URDF tree: rigid bodies, the whole tree or the path
root → tip, their inertias.

:class:`ChainBuilder` groups each moving link with the links hanging from it through
rigid (fixed or locked) joints, on every branch; it keeps every moving joint in
depth-first order with its parent array (:meth:`ChainBuilder.moving_tree`), or the path of
moving joints from the root to a tip (:meth:`ChainBuilder.chain`, dropping the subtrees
off it with a :class:`URDFWarning`); floating and planar joints and kept mimic joints are
errors, the tree's graph is checked by :mod:`codegen.loaders.urdf_graph`; and
:func:`combined_body` gives a body's mass, COM and inertia about the COM in the moving
link's frame (masses added, each inertia rotated and shifted by the parallel-axis
theorem). Used by :mod:`codegen.loaders.urdf`; every error is a :class:`URDFError` naming
the file, the joint or link and the fix.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable

import numpy as np

from codegen import portable
from codegen import validation as v
from codegen.loaders.urdf_graph import depth_first, root_link
from codegen.loaders.urdf_xml import UNSUPPORTED, Tree, URDFError, UrdfJoint

__all__ = ["ChainBuilder", "URDFWarning", "combined_body", "snap_pose"]


class URDFWarning(UserWarning):
    """Part of a URDF tree was dropped (off the root → tip chain)."""


class ChainBuilder:
    """The rigid bodies and the moving joints of a URDF tree (``lock``: joints held rigid)."""

    def __init__(self, tree: Tree, lock: Iterable[str]):
        self.tree = tree
        self.lock = set(lock)
        self.bodies: dict[str, str] = {}  # body_of, memoized
        unknown = sorted(self.lock - tree.joints.keys())
        if unknown:
            raise self.error(f"joint {unknown[0]!r}", "cannot be locked: no such joint; "
                             f"joints: {v.listing(sorted(tree.joints))}")

    def error(self, where: str, message: str) -> URDFError:
        return URDFError(f"{self.tree.source}: {where}: {message}")

    def rigid(self, joint: UrdfJoint) -> bool:
        return joint.type == "fixed" or joint.name in self.lock

    def root(self) -> str:
        """The one root link, the tree checked (:func:`codegen.loaders.urdf_graph.root_link`)."""
        return root_link(self.tree)

    def body_of(self, link: str) -> str:
        """The moving link (or the root) that ``link`` is rigidly attached to."""
        walked = []
        while link not in self.bodies and link in self.tree.parent \
                and self.rigid(self.tree.parent[link]):
            walked.append(link)
            link = self.tree.parent[link].parent
        body = self.bodies.get(link, link)
        for name in walked:
            self.bodies[name] = body
        return body

    def rigid_members(self, body: str) -> list[tuple[str, np.ndarray]]:
        """The links rigidly attached to ``body`` (itself first), with poses in its frame."""
        members, stack = [], [(body, np.eye(4))]
        while stack:
            link, pose = stack.pop()
            members.append((link, pose))
            for joint in sorted(self.tree.children.get(link, []), key=lambda j: j.name,
                                reverse=True):
                if self.rigid(joint):
                    stack.append((joint.child, snap_pose(portable.matmul(pose, joint.transform))))
        return members

    def leaf_bodies(self, root: str) -> list[str]:
        bodies = {self.body_of(n) for n in self.tree.links}
        moving_parents = {self.body_of(j.parent) for j in self.tree.joints.values()
                          if not self.rigid(j)}
        return sorted(b for b in bodies if b not in moving_parents and b != root)

    def chain(self, tip: str | None) -> tuple[list[UrdfJoint], str]:
        root = self.root()
        if tip is None:
            leaves = self.leaf_bodies(root)
            if len(leaves) != 1:
                found = v.listing(leaves) or "none"
                raise self.error("tip", f"the tree has {len(leaves)} leaf bodies ({found}); "
                                        "choose the chain's end with tip=<link> (--tip LINK)")
            tip = leaves[0]
        if tip not in self.tree.links:
            raise self.error(f"tip {tip!r}", "is not a link of the tree; links: "
                                             f"{v.listing(sorted(self.tree.links))}")
        path, link = [], tip
        while link in self.tree.parent:
            joint = self.tree.parent[link]
            if not self.rigid(joint):
                path.append(joint)
            link = joint.parent
        path.reverse()
        if not path:
            raise self.error(f"tip {tip!r}", f"no moving joint between the root {root!r} and "
                                             "the tip; choose another tip")
        v.check_dof(self.tree.source, f"tip {tip!r}", len(path))
        self.check_supported(path)
        self.warn_dropped(path)
        return path, tip

    def moving_tree(self) -> tuple[list[UrdfJoint], tuple[int, ...]]:
        """Every moving joint, depth first from the root (Pinocchio's order,
        :func:`codegen.loaders.urdf_graph.depth_first`), and its parent array λ: λ(i) is
        the index of the joint moving the body joint i is mounted on, −1 for the root's."""
        root = self.root()
        joints: list[UrdfJoint] = []
        parents: list[int] = []
        index = {root: -1}   # moving body -> index of the joint moving it
        for joint in depth_first(self.tree, root):
            if not self.rigid(joint):
                parents.append(index[self.body_of(joint.parent)])
                index[joint.child] = len(joints)
                joints.append(joint)
        v.check_dof(self.tree.source, "robot", len(joints))
        self.check_supported(joints)
        return joints, tuple(parents)

    def moving_joints(self, tip: str | None
                      ) -> tuple[list[UrdfJoint], tuple[int, ...], str | None]:
        """The joints to keep, their parent array λ and the tip (None for a tree): the
        chain root → ``tip``, or without one the whole tree (the chain to the one leaf body
        when it has one: the result of :meth:`chain`, tip included)."""
        if tip is None and len(self.leaf_bodies(self.root())) > 1:
            joints, parents = self.moving_tree()
            return joints, parents, None
        path, tip = self.chain(tip)
        return path, tuple(range(-1, len(path) - 1)), tip

    def check_supported(self, joints: list[UrdfJoint]) -> None:
        """Every kept joint has one degree of freedom of its own (no floating, planar or
        mimic joint)."""
        for joint in joints:
            where = f"joint {joint.name!r}"
            if joint.type == "floating":
                raise self.error(where, "a floating joint is supported only as the one joint "
                                        "of a massless root link (e.g. 'world') to the base "
                                        "link; make it so, or make it fixed and load with "
                                        "floating=True (--floating)")
            if joint.type in UNSUPPORTED:
                raise self.error(where, f"{joint.type} joints are not supported (one degree of "
                                        "freedom per joint); lock it or make it fixed")
            if joint.mimic:
                raise self.error(where, "<mimic> joints are not supported; remove the mimic "
                                        "tag or lock the joint")

    def warn_dropped(self, path: list[UrdfJoint]) -> None:
        kept = {self.body_of(path[0].parent)} | {j.child for j in path}
        on_path = {j.name for j in path}
        dropped = sorted(j.name for j in self.tree.joints.values()
                         if not self.rigid(j) and j.name not in on_path
                         and self.body_of(j.parent) in kept)
        if dropped:
            warnings.warn(
                f"{self.tree.source}: dropped the subtrees of joints {v.listing(dropped)} "
                "(off the chain root → tip); their inertia does not count. Lock them to keep "
                "their mass.", URDFWarning, stacklevel=5)


def snap_pose(g: np.ndarray) -> np.ndarray:
    out = g.copy()
    out[:3, :3] = v.snap(g[:3, :3])
    out[:3, 3] = v.snap(g[:3, 3])
    return out


def combined_body(builder: ChainBuilder, body: str, joint: str, where: str | None = None
                  ) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of a moving link and its rigid attachments,
    all in the moving link's frame.

    As the URDF specification and Pinocchio's parser have it, a link without
    ``<inertial>`` is massless, and an inertia may be singular (a point mass, a thin
    rod: positive semi-definite); one beyond the triangle inequality (no rigid body's)
    is kept with a :class:`URDFWarning`, as Pinocchio keeps it (MuJoCo refuses it). A
    moving body of total mass 0 (the virtual links between the joints of a spherical or
    universal joint written as revolute ones) is (0, 0, 0): kept, with a
    :class:`URDFWarning`, when a massive body is carried beyond it, else an error (the
    joint would move no mass; both in :func:`codegen.loaders.urdf.robot_from_urdf`).
    ``where`` names the body in messages (default: the link and ``joint`` moving it).
    """
    tree = builder.tree
    where = where or f"link {body!r} (moved by joint {joint!r})"
    parts = []
    for name, pose in builder.rigid_members(body):
        inertial = tree.links[name].inertial
        if inertial is None or inertial.mass == 0:
            continue
        rotation = v.snap(portable.matmul(pose[:3, :3], inertial.rotation))
        com = v.snap(portable.matmul(pose[:3, :3], inertial.xyz) + pose[:3, 3])
        parts.append((inertial.mass, com, portable.chain(rotation, inertial.inertia, rotation.T)))
    if not parts:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    if len(parts) == 1:
        mass, com, inertia = parts[0]
    else:
        mass = sum(m for m, _, _ in parts)
        com = sum(m * c for m, c, _ in parts) / mass
        inertia = np.zeros((3, 3))
        for m, c, tensor in parts:
            d = c - com
            inertia += tensor + m * (portable.dot(d, d) * np.eye(3) - np.outer(d, d))
    inertia = (inertia + inertia.T) / 2
    scale = max(np.abs(inertia).max(), 1e-300)
    inertia[np.abs(inertia) < v.SNAP * scale] = 0.0
    v.check_inertia(tree.source, f"{where} <inertial>", inertia, semidefinite=True,
                    triangle=False)
    gap = v.triangle_gap(inertia)
    if gap is not None:   # Pinocchio's parser takes it; MuJoCo's refuses it
        warnings.warn(f"{tree.source}: {where} <inertial> violates the triangle inequality "
                      f"({gap}): no rigid body has this inertia; kept as the file gives it, "
                      "as Pinocchio does (fix the file for identification or simulation you "
                      "trust)", URDFWarning, stacklevel=5)
    return mass, v.snap(com), inertia
