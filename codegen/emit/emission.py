"""What every backend's generator gets: one package's programs and manifest."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from codegen.emit.program import Program
from codegen.manifest import Manifest
from codegen.robot import Robot


@dataclass(frozen=True)
class Emission:
    """One package to print.

    Attributes
    ----------
    manifest
        The package's typed manifest (names, shapes, docs of every function).
    programs
        The straight-line programs, in the order of ``manifest.functions``.
    robot
        The validated robot (what the manifest does not say: its joint terms).
    """

    manifest: Manifest
    programs: tuple[Program, ...]
    robot: Robot


def write_files(folder: Path, files: Mapping[str, str]) -> None:
    """Write each ``name: text`` of ``files`` into ``folder`` (UTF-8)."""
    for name, text in files.items():
        (Path(folder) / name).write_text(text, encoding="utf-8")
