"""The contact set of a generated floating package: its frames and types, as declared.

A package generated with ``[[contact]]`` declarations (``--contact``, ``Shipped.contacts``)
lists them in its manifest (``contacts``: frame and type, in the row order of
``contact_jacobian``: a point contact's 3 rows, the frame origin's velocity in the frame's
axes; a 6d contact's 6, its body twist [ω; v]); :meth:`ContactSet.of` reads them there.
The kinematics of every frame on request (``forward_kinematics_<frame>``) give the world
quantities. :meth:`ContactSet.named` takes them from the caller instead, checked against
the package.

World quantities use the frames' rotations R (world ← contact) from
``forward_kinematics_<frame>``: a point contact's force on the robot in world axes is
R λ, a 6d contact's is R λ[3:6] (λ = [moment; force] in the contact frame).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from codegen.manifest import Manifest

__all__ = ["UP", "ContactSet"]

#: The ground normal by default: the world's z axis.
UP = (0.0, 0.0, 1.0)

_ROWS = {"point": 3, "6d": 6}


@dataclass(frozen=True)
class ContactSet:
    """The contacts of one package: frame names, types, and their rows of ``contact_jacobian``.

    Attributes
    ----------
    package : module
        The generated package (compiled or numpy).
    frames : tuple of str
        The contact frames, in ``contact_jacobian``'s row order.
    kinds : tuple of str
        ``"point"`` or ``"6d"`` per frame.
    """

    package: ModuleType
    frames: tuple[str, ...]
    kinds: tuple[str, ...]

    @classmethod
    def of(cls, package: ModuleType) -> ContactSet:
        """The contact set of ``package``, from its manifest's ``contacts``."""
        name = _robot(package)
        contacts = _manifest(package).contacts
        if not hasattr(package, "contact_jacobian") or not contacts:
            raise ValueError(f"{name} declares no contacts (no contact_jacobian in its "
                             "manifest); generate it with [[contact]] entries or --contact "
                             "FRAME")
        return cls.named(package, dict(contacts))

    @classmethod
    def named(cls, package: ModuleType, contacts: dict[str, str] | list[str]) -> ContactSet:
        """The contact set given as frame names (all points) or ``{frame: "point" | "6d"}``,
        checked against ``package.contact_jacobian``'s row count."""
        pairs = (contacts.items() if isinstance(contacts, dict)
                 else [(frame, "point") for frame in contacts])
        frames, kinds = zip(*pairs, strict=True) if pairs else ((), ())
        contact_set = cls(package, tuple(frames), tuple(kinds))
        bad = [k for k in kinds if k not in _ROWS]
        missing = [f for f in frames if not hasattr(package, f"forward_kinematics_{f}")]
        rows = np.asarray(package.contact_jacobian(_generic_state(package))).shape[0]
        if bad or missing or contact_set.rows != rows:
            raise ValueError(f"{_robot(package)}: contacts {dict(pairs)} do not match the "
                             f"package (types {bad or 'ok'}, frames without kinematics "
                             f"{missing or 'none'}, {contact_set.rows} rows for "
                             f"contact_jacobian's {rows}); pass its frames in declaration order")
        return contact_set

    @property
    def rows(self) -> int:
        """m, the number of constraint rows (3 per point, 6 per 6d contact)."""
        return sum(_ROWS[k] for k in self.kinds)

    def poses(self, q: np.ndarray) -> np.ndarray:
        """The contact frames' poses in the world, (*batch, k, 4, 4)."""
        return np.stack([np.asarray(getattr(self.package, f"forward_kinematics_{f}")(q))
                         for f in self.frames], axis=-3)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """The contact frames' origins in the world, (*batch, k, 3) [m]."""
        return self.poses(q)[..., :3, 3]

    def world_forces(self, q: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """The contact forces on the robot in world axes, (*batch, k, 3) [N]: R λ of a
        point contact, R λ[3:6] of a 6d contact (its moment is left out)."""
        rotations = self.poses(q)[..., :3, :3]
        lam = np.asarray(lam)
        forces, r = [], 0
        for kind in self.kinds:
            start = r if kind == "point" else r + 3
            forces.append(lam[..., start:start + 3])
            r += _ROWS[kind]
        return np.einsum("...kij,...kj->...ki", rotations, np.stack(forces, axis=-2))

    def friction_ratio(self, q: np.ndarray, lam: np.ndarray,
                       normal: Sequence[float] = UP) -> np.ndarray:
        """|f_t| / f_n per contact, (*batch, k), for a ground of unit ``normal`` (world):
        f_n = f·n, f_t = f − f_n n. Inside a friction cone of coefficient μ iff f_n > 0 and
        the ratio ≤ μ (a non-positive f_n gives inf)."""
        normal = np.asarray(normal, dtype=float)
        force = self.world_forces(q, lam)
        f_n = force @ normal
        tangential = np.linalg.norm(force - f_n[..., None] * normal, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(f_n > 0, tangential / np.where(f_n > 0, f_n, 1.0), np.inf)


def _manifest(package: ModuleType) -> Manifest:
    """The manifest of a generated package or of one of its modules (read beside it)."""
    manifest = getattr(getattr(package, "PACKAGE", None), "manifest", None)
    return manifest if manifest is not None else Manifest.read(Path(package.__file__).parent)


def _robot(package: ModuleType) -> str:
    manifest = getattr(getattr(package, "PACKAGE", None), "manifest", None)
    return manifest.robot if manifest is not None else package.__name__


def _generic_state(package: ModuleType) -> np.ndarray:
    """A fixed configuration with no symmetry (seeded), a unit quaternion."""
    q = np.asarray(package.neutral(), dtype=float).copy()
    rng = np.random.default_rng(20261224)
    quaternion = rng.normal(size=4)
    q[3:7] = quaternion / np.linalg.norm(quaternion)
    q[:3] = rng.uniform(-0.5, 0.5, 3)
    q[7:] = rng.uniform(-1.0, 1.0, q.size - 7)
    return q
