"""The package of a description file under benchmark (``kanegen bench --robot FILE``).

A description given as a file is never confused with a shipped robot of the same
name: it is generated into a temporary folder of its own (removed at exit) and
imported there as a package under a module name of its own, so that its numpy module
and CasADi files load beside it exactly as ``generated.<robot>``'s do.
"""

from __future__ import annotations

import atexit
import functools
import importlib.util
import shutil
import sys
import tempfile
from pathlib import Path
from types import ModuleType
from typing import Any

from codegen.robot import Robot


def import_folder(folder: Path, module_name: str) -> ModuleType:
    """Import the generated folder ``folder`` as the package ``module_name``."""
    spec = importlib.util.spec_from_file_location(
        module_name, folder / "__init__.py", submodule_search_locations=[str(folder)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[module_name]
        raise
    return module


@functools.cache
def generate_package(robot: Robot) -> Any:
    """Generate ``robot`` (with its CasADi files) into a fresh temporary folder, compile
    and import it; its :class:`sim.loader.GeneratedPackage`.

    The package is checked and timed like a shipped one, generated once per process
    (every round of the benchmark reuses it); the folder is removed at exit.
    """
    from codegen.emit import generate

    root = Path(tempfile.mkdtemp(prefix="kanegen-bench-robot-"))
    atexit.register(shutil.rmtree, root, True)
    report = generate(robot, root, backends=("casadi",), parallel=True)
    return import_folder(report.folder, f"kanegen_bench_{root.name.replace('-', '_')}").PACKAGE
