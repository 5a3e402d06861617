"""The project as a user installs it: a wheel built from the checkout, in a fresh venv.

The wheel must carry everything generation and import need (templates, shipped robots,
generated packages' sources); its top-level names are exactly ``codegen``, ``sim`` and
``generated``; a foreign package of one of those names first on ``sys.path`` fails
with one line naming its path and the fix. The installed ``kanegen`` runs outside the
checkout, and what it generates imports from any working directory and agrees with the
checkout's values and with a closed-form mass matrix.

Slow (about a minute: one wheel build, one venv, two generations and compilations),
but with no network: the venv reuses the test environment's dependencies.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
#: Not part of a clean checkout: never copied into the build.
_IGNORE_ANYWHERE = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.pyc", "*.so", "*.o",
                                         "*.egg-info", ".pytest_cache", ".ruff_cache",
                                         ".hypothesis")
#: Build products of the checkout's top level only (a folder of that name deeper down is not one).
_TOP_LEVEL_ONLY = {"build", "dist", "out"}


def IGNORE(folder: str, names: list[str]) -> set[str]:
    """What a clean clone does not have: caches anywhere, build products at the top."""
    top = {n for n in names if n in _TOP_LEVEL_ONLY} if Path(folder) == REPO else set()
    return set(_IGNORE_ANYWHERE(folder, names)) | top
#: A planar two-link arm (joints about z, links along x), so M has a closed form.
MASSES, LENGTH, COMS, INERTIAS = (3.0, 2.0), 0.7, (0.3, 0.25), (0.2, 0.1)
URDF = textwrap.dedent(f"""\
    <robot name="arm">
      <link name="base"/>
      <joint name="shoulder" type="revolute">
        <parent link="base"/><child link="upper"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
        <limit lower="-3" upper="3" effort="50" velocity="5"/>
      </joint>
      <link name="upper">
        <inertial><origin xyz="{COMS[0]} 0 0"/><mass value="{MASSES[0]}"/>
          <inertia ixx="0.05" iyy="{INERTIAS[0]}" izz="{INERTIAS[0]}" ixy="0" ixz="0" iyz="0"/>
        </inertial>
      </link>
      <joint name="elbow" type="revolute">
        <parent link="upper"/><child link="fore"/><origin xyz="{LENGTH} 0 0"/>
        <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/>
      </joint>
      <link name="fore">
        <inertial><origin xyz="{COMS[1]} 0 0"/><mass value="{MASSES[1]}"/>
          <inertia ixx="0.02" iyy="{INERTIAS[1]}" izz="{INERTIAS[1]}" ixy="0" ixz="0" iyz="0"/>
        </inertial>
      </link>
    </robot>
    """)
STATES = [[0.3, -1.1], [2.0, 0.4], [-0.7, 2.9]]


def planar_mass_matrix(q2: float) -> np.ndarray:
    """M(q) of the arm above, by hand: links' COM velocities in the plane."""
    (m1, m2), l1, (r1, r2), (i1, i2) = MASSES, LENGTH, COMS, INERTIAS
    m12 = i2 + m2 * (r2**2 + l1 * r2 * np.cos(q2))
    return np.array([[i1 + i2 + m1 * r1**2 + m2 * (l1**2 + r2**2 + 2 * l1 * r2 * np.cos(q2)),
                      m12], [m12, i2 + m2 * r2**2]])


def run(cmd: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    result = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, f"{cmd} failed:\n{result.stdout}\n{result.stderr}"
    return result


def user_env(tmp: Path) -> dict[str, str]:
    """The environment of a user: no PYTHONPATH to the checkout, a cache of their own."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "KANEGEN_"))}
    return env | {"KANEGEN_CACHE": str(tmp / "cache"), "PYTHONDONTWRITEBYTECODE": "1"}


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """``pip wheel --no-deps`` of a copy of the checkout (as a clean clone has it)."""
    tmp = tmp_path_factory.mktemp("wheel")
    source = tmp / "source"
    shutil.copytree(REPO, source, ignore=IGNORE)
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", tmp / "dist",
           source]
    # The build backend comes from this environment when it is recent enough (no index
    # needed), otherwise from pip's isolated build environment.
    if int(metadata.version("setuptools").split(".")[0]) >= 77:
        cmd.insert(4, "--no-build-isolation")
    run(cmd, tmp, user_env(tmp))
    (path,) = (tmp / "dist").glob("kanegen-*.whl")
    return path


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv with the wheel installed and this environment's packages below it."""
    tmp = tmp_path_factory.mktemp("venv")
    root = tmp / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", root], tmp, user_env(tmp))
    python = root / "bin" / "python"
    site = run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
               tmp, user_env(tmp)).stdout.strip()
    # Plain path lines (not processed as site dirs, so an editable kanegen of this
    # environment stays out): the wheel's own site-packages comes first.
    deps = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    (Path(site) / "kanegen_test_dependencies.pth").write_text("\n".join(deps) + "\n")
    run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
         "--quiet", wheel], tmp, user_env(tmp))
    return root


def test_wheel_carries_templates_harnesses_robots_and_generated_sources(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    templates = {p.relative_to(REPO / "templates").as_posix()
                 for p in (REPO / "templates").rglob("*") if p.is_file()
                 and "__pycache__" not in p.parts}
    assert templates, "no templates in the checkout"
    assert {f"codegen/templates/{t}" for t in templates} <= names
    harnesses = {p.relative_to(REPO).as_posix()   # the bench's, beside the bench
                 for p in (REPO / "sim" / "bench" / "templates").iterdir()}
    assert harnesses and harnesses <= names
    robots = {f"codegen/robots/{p.name}" for p in (REPO / "codegen" / "robots").iterdir()}
    assert robots <= names
    generated = {p.relative_to(REPO).as_posix()
                 for p in (REPO / "generated").rglob("*") if p.is_file()
                 and p.suffix in (".py", ".c", ".h", ".json", ".casadi", ".txt")}
    assert generated <= names
    assert not [n for n in names if n.endswith((".pyc", ".so", ".o"))]


def test_wheel_top_level_names_are_codegen_sim_generated(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert top == {"codegen", "sim", "generated"}
    (top_level,) = [n for n in names if n.endswith(".dist-info/top_level.txt")]
    assert set(zipfile.ZipFile(wheel).read(top_level).decode().split()) == top


def test_installed_kanegen_generates_and_imports_outside_the_checkout(venv, tmp_path):
    work, elsewhere, pkgs = tmp_path / "work", tmp_path / "elsewhere", tmp_path / "pkgs"
    work.mkdir()
    elsewhere.mkdir()
    (work / "arm.urdf").write_text(URDF)
    env = user_env(tmp_path)
    kanegen = venv / "bin" / "kanegen"
    run([kanegen, "generate", "planar2", "--out", pkgs], work, env)
    run([kanegen, "generate", "--urdf", "arm.urdf", "--out", pkgs], work, env)
    assert {"planar2", "arm"} <= {p.name for p in pkgs.iterdir()}
    # Without --out, installed: ./<robot>/ of the current folder, not site-packages.
    run([kanegen, "generate", "--urdf", "arm.urdf", "--no-casadi", "--no-compile"], work, env)
    assert (work / "arm" / "manifest.json").is_file()
    script = textwrap.dedent(f"""\
        import json, sys
        sys.path.insert(0, {str(pkgs)!r})
        import codegen, sim, planar2, arm
        from codegen import paths
        import generated.planar2 as shipped
        states = {STATES!r}
        print(json.dumps({{
            "files": [codegen.__file__, sim.__file__, planar2.__file__, shipped.__file__,
                      str(paths.TEMPLATES)],
            "checkout": paths.CHECKOUT, "templates": paths.TEMPLATES.is_dir(),
            "backends": [planar2.BACKEND, arm.BACKEND, shipped.BACKEND],
            "planar2": [planar2.mass_matrix(q).tolist() for q in states],
            "shipped": [shipped.mass_matrix(q).tolist() for q in states],
            "arm": [arm.mass_matrix(q).tolist() for q in states]}}))
        """)
    out = json.loads(run([venv / "bin" / "python", "-c", script], elsewhere,
                         env).stdout.splitlines()[-1])
    for path in out["files"]:
        assert not Path(path).resolve().is_relative_to(REPO), path   # nothing from here
    assert out["backends"] == ["c", "c", "c"]
    assert out["checkout"] is False and out["templates"] is True   # the installed layout

    from generated.planar2 import mass_matrix  # the checkout's

    for k, q in enumerate(STATES):
        np.testing.assert_allclose(out["planar2"][k], mass_matrix(q), rtol=1e-12, atol=0)
        np.testing.assert_allclose(out["shipped"][k], mass_matrix(q), rtol=1e-12, atol=0)
        np.testing.assert_allclose(out["arm"][k], planar_mass_matrix(q[1]), rtol=1e-12,
                                   atol=1e-14)


def foreign(tmp_path: Path, name: str) -> Path:
    """A folder holding another project's top-level package ``name``."""
    folder = tmp_path / "foreign"
    (folder / name).mkdir(parents=True)
    (folder / name / "__init__.py").write_text('"""Somebody else\'s package."""\n')
    return folder


@pytest.mark.parametrize("module", ["sim.loader", "generated.planar2"])
def test_runtime_names_a_foreign_codegen_and_the_fix(tmp_path, module):
    folder = foreign(tmp_path, "codegen")
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(folder), str(REPO)])}
    result = subprocess.run([sys.executable, "-c", f"import {module}"], cwd=tmp_path,
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("sim.ForeignPackageError: ")
    assert str(folder / "codegen" / "__init__.py") in last
    assert "own virtual environment" in last and "rename" in last


def test_cli_names_a_foreign_sim_and_the_fix(tmp_path):
    folder = foreign(tmp_path, "sim")
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(folder), str(REPO)])}
    result = subprocess.run([sys.executable, "-m", "codegen.cli", "--help"], cwd=tmp_path,
                            env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1
    assert result.stdout == ""
    (line,) = result.stderr.strip().splitlines()   # one line, no traceback
    assert line.startswith("kanegen: the module 'sim' imported from ")
    assert str(folder / "sim" / "__init__.py") in line and "own virtual environment" in line


def test_paths_of_the_checkout(tmp_path):
    from codegen import paths

    assert paths.CHECKOUT and paths.ROOT == REPO
    assert paths.TEMPLATES == REPO / "templates" and paths.GENERATED == REPO / "generated"
    assert (paths.ROBOTS / "planar2.toml").is_file()
    assert paths.default_output() == paths.GENERATED
    inside = paths.ROBOTS / "planar2.toml"
    assert paths.project_relative(inside) == "codegen/robots/planar2.toml"
    assert paths.resolve_source(paths.project_relative(inside)) == inside
    outside = tmp_path / "arm.urdf"
    assert paths.project_relative(outside) == str(outside.resolve())
    assert paths.resolve_source(paths.project_relative(outside)) == outside.resolve()
