"""Where example-robot-data's URDFs are installed (its ``robots/`` folder), for the tests
that load them unmodified."""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path

import pytest


@functools.cache
def robots_folder() -> Path | None:
    """example-robot-data's installed ``robots/`` folder, None without the package."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    for file in dist.files or ():
        path = file.as_posix()
        if path.endswith("/robots/ur_description/urdf/ur5_robot.urdf"):
            return Path(dist.locate_file(file)).parents[2]
    return None


def upstream(relative: str) -> Path:
    """example-robot-data's installed ``robots/<relative>``, or a skip."""
    folder = robots_folder()
    if folder is None or not (folder / relative).is_file():
        pytest.skip(f"example-robot-data's robots/{relative} is not installed")
    return folder / relative
