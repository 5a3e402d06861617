"""Frames on request: ``[[frame]]`` rows of a TOML description and ``--frame LINK`` of a URDF.

Each frame is rigidly attached to one moving link; its forward kinematics, three
Jacobians and J̇q̇ are generated as ``forward_kinematics_<name>``,
``jacobian_<world|local|local_world_aligned>_<name>`` and ``jacobian_dot_qd_<name>``
(:mod:`codegen.emit.kinematics_programs`). A row::

    [[frame]]
    name = "wrist"           # [A-Za-z][A-Za-z0-9_]*, unique, not "tool" nor world_aligned*
    link = "link4"           # the link the frame moves with
    position = [0, 0, 0.1]   # optional offset (default 0) ...
    rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]   # ... and rotation (default identity)

The offset is expressed as the format's ``[tool]`` is: in the base frame at home (POE),
in the link's DH frame (DH), in the link's URDF frame (URDF-based TOML; without an
offset the frame is the URDF link's origin, Pinocchio's frame of that link).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import sympy as sp

from codegen import validation as v
from codegen.names import IDENTIFIER
from codegen.robot import Frame

Matrix = sp.ImmutableMatrix
#: Frame names the generated function names would collide with: "tool" (the tool
#: frame's functions have no suffix) and world_aligned* (jacobian_local_<name> would be
#: jacobian_local_world_aligned...).
RESERVED = ("tool",)
RESERVED_PREFIX = "world_aligned"


@dataclass(frozen=True)
class FrameRequest:
    """A frame asked for: its ``name``, the ``link`` it moves with, an ``offset`` (4×4, in
    the format's reference frame of that link), the ``key`` and the file (``source``;
    None: the one loaded) that asked, for errors."""

    name: str
    link: str
    offset: Matrix
    key: str
    source: str | None = None


def check_frame_name(source: str, key: str, name: object, seen: set[str]) -> str:
    """A frame name usable in every generated language's function names, and unique."""
    if not isinstance(name, str) or not IDENTIFIER.match(name):
        raise v.error(source, key, f"frame name {v.quote(name)} is not a letter followed by "
                                   "up to 63 letters, digits or _; rename it")
    if name in RESERVED or name.startswith(RESERVED_PREFIX):
        raise v.error(source, key, f"frame name {v.quote(name)} is reserved (the tool frame's "
                                   "functions are unsuffixed; world_aligned* would collide "
                                   "with jacobian_local_world_aligned); rename it")
    if name in seen:
        raise v.error(source, key, f"duplicate frame name {v.quote(name)}; give each frame "
                                   "its own name")
    seen.add(name)
    return name


def check_count(source: str, key: str, count: int) -> None:
    """At most :data:`codegen.validation.MAX_FRAMES` frames (checked before any work)."""
    if count > v.MAX_FRAMES:
        raise v.error(source, key, f"{count} frames asked for; at most {v.MAX_FRAMES} are "
                                   "generated (each adds five functions to compile); ask "
                                   "only for the frames you call")


def frame_rows(doc, data: Any) -> list[FrameRequest]:
    """The ``[[frame]]`` rows of a TOML document (``doc`` a
    :class:`codegen.loaders.toml_document.Document`), names checked, links not yet."""
    if not isinstance(data, list):
        raise doc.error("frame", "expected [[frame]] tables (an array of tables)")
    check_count(doc.source, "frame", len(data))
    seen: set[str] = set()
    requests = []
    for i, row in enumerate(data):
        key = f"frame[{i}]"
        spec = doc.table(row, key, {"name", "link"}, {"position", "rotation"})
        name = check_frame_name(doc.source, f"{key}.name", spec["name"], seen)
        if not isinstance(spec["link"], str):
            raise doc.error(f"{key}.link", f"expected a link name, got {v.quote(spec['link'])}")
        position = doc.vector(spec.get("position", [0, 0, 0]), f"{key}.position")
        rotation = doc.optional_rotation(spec, key)
        offset = Matrix(sp.BlockMatrix([[rotation, position], [sp.zeros(1, 3), sp.eye(1)]]))
        requests.append(FrameRequest(name, spec["link"], offset, f"{key}.link", doc.source))
    return requests


def cli_requests(source: str, links: Iterable[str]) -> list[FrameRequest]:
    """``--frame LINK`` options: frames at the URDF links' origins, named after the link,
    or ``NAME=LINK`` (a link whose name is no identifier, e.g. ``tip=link_3.0_tip``)."""
    links = list(links)
    check_count(source, "--frame", len(links))
    seen: set[str] = set()
    requests = []
    for item in links:
        name, _, link = item.rpartition("=") if "=" in item else (item, "", item)
        key = f"--frame {item}"
        if not IDENTIFIER.match(name) and name == link:
            raise v.error(source, key, f"frame name {v.quote(name)} is not a letter followed "
                                       "by up to 63 letters, digits or _; name the frame: "
                                       f"--frame NAME={link}")
        name = check_frame_name(source, key, name, seen)
        requests.append(FrameRequest(name, link, Matrix(sp.eye(4)), key))
    return requests


def attach(source: str, requests: Iterable[FrameRequest],
           links: Mapping[str, tuple[int, Matrix]], offchain: str = "") -> tuple[Frame, ...]:
    """The :class:`Frame` of each request; ``links`` maps a link name to (the index of the
    joint that moves it, its reference pose at home in the base frame). An unknown link
    is an error naming the key and the links there are (``offchain``: why some are not)."""
    requests = list(requests)
    check_count(source, "frame", len(requests))
    frames = []
    for request in requests:
        if request.link not in links:
            raise v.error(request.source or source, request.key, f"no link {v.quote(request.link)}"
                                               f"{offchain}; links: "
                                               f"{v.listing(sorted(links), 10)}")
        index, reference = links[request.link]
        frames.append(Frame(request.name, index, Matrix(reference * request.offset)))
    return tuple(frames)
