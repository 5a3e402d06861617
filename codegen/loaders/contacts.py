"""Contacts declared at generation time: ``[[contact]]`` rows of a TOML description,
``--contact FRAME[=point|6d]`` of a URDF and a shipped robot's ``contacts``.

A contact names a **frame on request** (``[[frame]]`` / ``--frame``): it is required, not
added, so a TOML file lists the frame once as a ``[[frame]]`` and once as a contact. The
one exception is the command line, where ``--contact FRAME`` also asks for ``--frame
FRAME`` (the URDF link's origin, named after the link) when no ``--frame`` names it. A
row::

    [[contact]]
    frame = "FL_FOOT"    # a frame on request
    type = "point"       # "point" (3D, the origin held still) or "6d" (the whole frame)

Contacts need a floating base (their functions are the ``contacts`` family,
:mod:`codegen.emit.contact_programs`); unknown frames, unknown types and duplicates are
one-line errors naming the file, the key and the fix.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

from codegen import validation as v
from codegen.robot import CONTACT_TYPES, Robot


@dataclass(frozen=True)
class ContactRequest:
    """A contact asked for: its ``frame``, its ``type``, the ``key`` and the file
    (``source``; None: the one loaded) that asked, for errors."""

    frame: str
    type: str
    key: str
    source: str | None = None


def _check_type(source: str, key: str, kind: object) -> str:
    if kind not in CONTACT_TYPES:
        raise v.error(source, key, f"contact type {v.quote(kind)} is not one of "
                                   f"{', '.join(CONTACT_TYPES)}; use \"point\" (3D) or "
                                   "\"6d\"")
    return str(kind)


def contact_rows(doc, data: Any) -> list[ContactRequest]:
    """The ``[[contact]]`` rows of a TOML document (``doc`` a
    :class:`codegen.loaders.toml_document.Document`), types checked, frames not yet."""
    if not isinstance(data, list):
        raise doc.error("contact", "expected [[contact]] tables (an array of tables) with "
                                   "frame and type")
    requests = []
    for i, row in enumerate(data):
        key = f"contact[{i}]"
        spec = doc.table(row, key, {"frame", "type"}, set())
        if not isinstance(spec["frame"], str):
            raise doc.error(f"{key}.frame", f"expected a frame name, got "
                                            f"{v.quote(spec['frame'])}")
        kind = _check_type(doc.source, f"{key}.type", spec["type"])
        requests.append(ContactRequest(spec["frame"], kind, f"{key}.frame", doc.source))
    return requests


def cli_requests(source: str, items: Iterable[str]) -> list[ContactRequest]:
    """``--contact FRAME[=point|6d]`` options (default type: point)."""
    requests = []
    for item in items:
        frame, _, kind = item.partition("=")
        key = f"--contact {item}"
        requests.append(ContactRequest(frame, _check_type(source, key, kind or "point"), key))
    return requests


def frame_requests(source: str, frames: Iterable[str], contacts: Iterable[ContactRequest]
                   ) -> list:
    """The ``--frame`` requests of ``frames`` (NAME=LINK or LINK items), then one
    ``--frame FRAME`` for each contact's frame that none of them names (its errors keyed
    by the ``--contact`` that asked)."""
    from codegen.loaders.frames import cli_requests

    frames = list(frames)
    named = {item.rpartition("=")[0] if "=" in item else item for item in frames}
    added: dict[str, str] = {}
    for request in contacts:
        if request.frame not in named:
            added.setdefault(request.frame, request.key)
    requests = cli_requests(source, [*frames, *added])
    return [*requests[:len(frames)],
            *(replace(r, key=added[r.name]) for r in requests[len(frames):])]


def attach(robot: Robot, requests: Iterable[ContactRequest]) -> Robot:
    """``robot`` with the contacts ``requests``; an unknown frame, a duplicate or a fixed
    base is an error naming the key and the fix."""
    requests = list(requests)
    if not requests:
        return robot
    source = robot.source
    names = [f.name for f in robot.frames]
    seen: set[str] = set()
    for request in requests:
        where = request.source or source
        if not robot.floating:
            raise v.error(where, request.key, "contacts need a floating base; add [base] "
                                              "with type = \"floating\" (TOML) or --floating "
                                              "(URDF), or drop the contact")
        if request.frame not in names:
            known = v.listing(names, 10) if names else "none"
            raise v.error(where, request.key, f"no frame on request {v.quote(request.frame)}; "
                                              "add it as a [[frame]] (or --frame) first; "
                                              f"frames: {known}")
        if request.frame in seen:
            raise v.error(where, request.key, f"duplicate contact on frame "
                                              f"{v.quote(request.frame)}; declare each frame's "
                                              "contact once")
        seen.add(request.frame)
    return replace(robot, contacts=tuple((r.frame, r.type) for r in requests))
