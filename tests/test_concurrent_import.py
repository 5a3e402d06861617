"""A package regenerated while other processes import it: each importer sees the old
package or the new one, never a mix (issue 34).

A writer process swaps two generations of planar2 (without and with the derivative
functions: 18 and 20 functions) into one output folder as fast as it can, through the
writer of ``kanegen generate`` (:func:`codegen.emit.writer.atomic_folder`); meanwhile
fresh interpreters import the package and check that its names, its manifest, its
docstring and its compiled functions are one generation. Before the importers took the
shared lock of :func:`sim.loader.load_package`, 60 of 91 such imports failed here
(the old ``__init__.py`` with the new manifest: AttributeError, or names of the other).
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from codegen.emit.writer import atomic_folder
from codegen.manifest import Manifest
from tests.generation import GENERATED, REPO, generate_into

CHECK = r"""
import sys
sys.path.insert(0, sys.argv[1])
import planar2 as package
names = package.PACKAGE.manifest.function_names
assert set(package.__all__) - {"BACKEND", "DOF", "PACKAGE", "jacobian"} == set(names), "names"
assert all(f"    {name}(" in package.__doc__ for name in names), "docstring"
assert package.DOF == package.PACKAGE.manifest.dof == 2
for name in names:
    assert callable(getattr(package, name)), name
if "inverse_dynamics_derivatives" in names:
    package.inverse_dynamics_derivatives([0.1, 0.2], [0.3, 0.4], [0.5, 0.6])
package.mass_matrix([0.1, 0.2])
print(len(names))
"""


def put(variant: Path, out: Path) -> None:
    with atomic_folder(out / "planar2") as staging:
        for file in variant.iterdir():
            if file.is_file():
                shutil.copy2(file, staging / file.name)


def swap_forever(variants: list[Path], out: Path, stop) -> None:
    k = 0
    while not stop.is_set():
        put(variants[k % 2], out)
        k += 1


def import_once(out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-c", CHECK, str(out)], capture_output=True,
                          text=True, env=env, timeout=300)


@pytest.fixture(scope="module")
def variants(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("variants")
    generate_into(root / "with", "planar2", derivatives=True, backends=())
    return [GENERATED / "planar2", root / "with" / "planar2"]


def test_importers_see_one_generation_while_it_is_swapped(variants, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for variant in variants:   # each compiled once, outside the race
        put(variant, out)
        assert import_once(out).returncode == 0
    stop = multiprocessing.get_context("spawn").Event()
    writer = multiprocessing.get_context("spawn").Process(
        target=swap_forever, args=(variants, out, stop))
    writer.start()
    seen, failures = set(), []
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline or (len(seen) < 2 and time.monotonic() < deadline + 40):
            result = import_once(out)
            if result.returncode:
                failures.append(result.stderr.strip().splitlines()[-1])
            else:
                seen.add(result.stdout.strip())
    finally:
        stop.set()
        writer.join(30)
    assert not failures, f"{len(failures)} imports failed: {failures[:3]}"
    counts = {str(len(Manifest.read(v).functions)) for v in variants}
    assert len(counts) == 2 and seen == counts, seen   # both generations were imported


def test_a_view_loaded_after_a_regeneration_is_refused(variants, tmp_path):
    """The CasADi view, loaded on first use after the folder was regenerated, would
    come from the new generation: StaleGenerationError instead, naming the fix."""
    out = tmp_path / "out"
    out.mkdir()
    put(variants[0], out)
    script = CHECK.split("names =")[0] + (
        "from sim.loader import StaleGenerationError\n"
        "import shutil, pathlib\n"
        "from codegen.emit.writer import atomic_folder\n"
        f"source = pathlib.Path({str(variants[1])!r})\n"
        "with atomic_folder(pathlib.Path(sys.argv[1]) / 'planar2') as staging:\n"
        "    for f in source.iterdir():\n"
        "        if f.is_file():\n"
        "            shutil.copy2(f, staging / f.name)\n"
        "try:\n"
        "    package.PACKAGE.numpy\n"
        "except StaleGenerationError as exc:\n"
        "    print(exc)\n")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    result = subprocess.run([sys.executable, "-c", script, str(out)], capture_output=True,
                            text=True, env=env, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "was regenerated after planar2 was imported" in result.stdout
