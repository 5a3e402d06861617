"""Generated folders: up to date, deterministic, atomic, strict C99, stale detection."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading

import pytest
from conftest import ALL_SHIPPED as SHIPPED
from generation import (
    GENERATED,
    REPO,
    diff_folders,
    folder_bytes,
    generate_into,
    import_generated,
)

from codegen.emit import generate as generate_module
from codegen.loaders import load_robot
from sim.loader import StaleGenerationError, read_manifest

#: One shipped robot per code path of the generator (a chain with friction, a DH table, a
#: chain with derivatives, a tree, a floating base with contacts and their derivatives):
#: the robots regenerated under other CPU kernels. Every shipped robot is regenerated once
#: by the up-to-date check; a second time for each under other kernels would double the
#: suite's longest work for no new code path.
CPU_KERNEL_ROBOTS = ("planar2_friction", "puma560_dh", "panda", "allegro_hand", "solo12")


@pytest.mark.parametrize("name", SHIPPED)
def test_checked_in_generated_code_is_up_to_date(name, tmp_path):
    """Each robot generated anew (one test each, so that the workers share them) gives the
    checked-in bytes."""
    checked_in = GENERATED / name
    assert checked_in.is_dir(), f"generated/{name} is missing: run `make generate`"
    generate_into(tmp_path, name)
    diff = diff_folders(folder_bytes(checked_in), folder_bytes(tmp_path / name))
    assert not diff, f"generated/{name} is out of date; run `make generate`.\n{diff}"


def test_output_is_identical_whatever_the_hash_seed(tmp_path):
    """Two other PYTHONHASHSEED values give the checked-in bytes (which the up-to-date
    check proves are this process's)."""
    script = ("import sys; from pathlib import Path; from codegen.emit import generate; "
              "from codegen.loaders import load_robot; "
              "generate(load_robot(sys.argv[1]), Path(sys.argv[2]))")
    for seed, name in (("1", "qianjiang3"), ("12345", "puma560")):
        out = tmp_path / seed
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-c", script, name, str(out)], check=True, env=env,
                       cwd=REPO)
        assert diff_folders(folder_bytes(GENERATED / name), folder_bytes(out / name)) == ""


def _other_cpu_kernels() -> dict[str, str]:
    """An environment in which numpy and OpenBLAS compute with other kernels than this
    process's: numpy's SIMD dispatch off (every optional feature this CPU has), OpenBLAS
    on its generic kernel with one thread."""
    from numpy._core._multiarray_umath import __cpu_baseline__, __cpu_features__

    optional = sorted(k for k, on in __cpu_features__.items()
                      if on and k not in __cpu_baseline__)
    return dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(optional),
                OPENBLAS_CORETYPE="Prescott", OPENBLAS_NUM_THREADS="1",
                OMP_NUM_THREADS="1")


@pytest.mark.parametrize("name", CPU_KERNEL_ROBOTS)
def test_output_is_identical_whatever_the_cpu_kernels(name, tmp_path):
    """A robot generated with other numpy SIMD and OpenBLAS kernels (and threads) gives the
    checked-in bytes: no number of the generated code depends on the CPU
    (codegen.portable)."""
    script = ("import sys; from pathlib import Path; sys.path.insert(0, 'tests'); "
              "from generation import generate_into; "
              "generate_into(Path(sys.argv[1]), sys.argv[2])")
    subprocess.run([sys.executable, "-c", script, str(tmp_path), name], check=True,
                   env=_other_cpu_kernels(), cwd=REPO)
    diff = diff_folders(folder_bytes(GENERATED / name), folder_bytes(tmp_path / name))
    assert not diff, f"{name} depends on the CPU's kernels:\n{diff}"


def test_interrupted_generation_leaves_previous_folder_intact(tmp_path, monkeypatch):
    generate_into(tmp_path, "planar2", backends=())
    before = folder_bytes(tmp_path / "planar2")

    def explode(*args, **kwargs):
        raise KeyboardInterrupt("injected")

    import codegen.emit.pipeline as pipeline

    monkeypatch.setattr(pipeline, "programs_of", explode)
    with pytest.raises(KeyboardInterrupt):
        generate_module(load_robot("planar2"), tmp_path)
    assert folder_bytes(tmp_path / "planar2") == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar2"], "staging left behind"


def test_interrupted_emission_midway_leaves_previous_folder_intact(tmp_path, monkeypatch):
    """An error after some files are already written (here: in the CasADi stage)."""
    generate_into(tmp_path, "planar2")
    before = folder_bytes(tmp_path / "planar2")
    import codegen.emit.backends.casadi.generator as casadi_backend

    def explode(*args, **kwargs):
        raise RuntimeError("injected")

    monkeypatch.setattr(casadi_backend, "write_casadi", explode)
    with pytest.raises(RuntimeError, match="injected"):
        generate_into(tmp_path, "planar2")
    assert folder_bytes(tmp_path / "planar2") == before


def test_the_build_runs_while_casadi_prints_and_is_found_after_the_swap(tmp_path,
                                                                        monkeypatch):
    """generate(build=...) starts the build on the staging folder once its C is written
    (before the CasADi stage), waits for it before the swap, and the build of the
    written folder then takes it from the cache (its key: the included headers only)."""
    from sim import toolchain
    from sim.loader import compile_folder, imported_extension, read_manifest

    monkeypatch.setenv(toolchain.CACHE_ENV, str(tmp_path / "cache"))
    import codegen.emit.backends.casadi.generator as casadi_backend

    seen: dict = {}
    started, casadi_began = threading.Event(), threading.Event()
    write_casadi = casadi_backend.write_casadi

    def casadi_stage(programs, man, staging):
        seen["casadi started"] = seen.get("building") if started.wait(60) else None
        casadi_began.set()
        write_casadi(programs, man, staging)

    def recording_build(folder):   # on its thread, it sees the CasADi stage begin
        seen["building"] = folder
        started.set()
        seen["overlapped"] = casadi_began.wait(60)
        seen["C written"] = all((folder / s).is_file()
                                for s in imported_extension(read_manifest(folder)).sources)
        compile_folder(folder)
        seen["folder still there"] = folder.is_dir()

    monkeypatch.setattr(casadi_backend, "write_casadi", casadi_stage)
    report = generate_module(load_robot("planar2"), tmp_path / "out", build=recording_build)
    assert seen["C written"] and seen["overlapped"] and seen["folder still there"]
    assert seen["casadi started"] == seen["building"] != report.folder   # the staging
    assert "compile" in report.seconds
    extension = imported_extension(read_manifest(report.folder))
    artefact = toolchain.ensure_built(report.folder, extension.module, extension.sources)
    assert not artefact.compiled   # the build of the staging folder, from the cache


#: Robots whose C is also compiled strictly at -O1, for the warnings that need the
#: optimiser's data flow (-Wmaybe-uninitialized and the like): every package is printed by
#: the same printer and templates, and -O1 costs gcc 5-30 times -O0 on the large ones.
STRICT_O1 = ("planar2", "qianjiang3", "panda_friction")


@pytest.mark.parametrize("name", SHIPPED)
def test_generated_c_compiles_strictly(name, tmp_path):
    """C99, -Wall -Wextra -pedantic -Werror: at -O0 for every robot (the front end's
    warnings), at -O1 too for :data:`STRICT_O1`."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    levels = ("-O0", "-O1") if name in STRICT_O1 else ("-O0",)
    sources = read_manifest(GENERATED / name).c_sources
    for source in (*sources, f"{name}_simulate.c", f"{name}_casadi_adapter.c"):
        if not (GENERATED / name / source).exists():   # no control laws: no kernel
            continue
        for level in levels:
            subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", level,
                            "-c", str(GENERATED / name / source), "-o",
                            str(tmp_path / "out.o")], check=True)


def test_generated_c_has_no_mutable_static_state():
    for name in SHIPPED:
        for file in (f"{name}.c", "kg_sincos.h", f"{name}_simulate.c"):
            if not (GENERATED / name / file).exists():
                continue
            text = (GENERATED / name / file).read_text()
            statics = [line for line in text.splitlines() if line.startswith("static")]
            # the only statics: the inline trig kernels, the kernel's helpers, the pieces
            # of a large function (codegen/emit/backends/c/chunks.py)
            pattern = r"static (inline |KG_PIECE )?(int|void|double) (kg|sim)_\w+\(.*"
            assert all(re.fullmatch(pattern, line) for line in statics), \
                f"{name}/{file} declares static data: {statics}"
            assert "malloc" not in text


def test_stale_folder_is_detected(tmp_path):
    spec = tmp_path / "specs" / "tiny.toml"
    spec.parent.mkdir()
    spec.write_text((REPO / "codegen/robots/planar2.toml").read_text().replace(
        'name = "planar2"', 'name = "tiny"'))
    generate_module(load_robot(spec), tmp_path / "pkgs", backends=())
    module = import_generated(tmp_path / "pkgs", "tiny")
    assert module.DOF == 2
    spec.write_text(spec.read_text().replace("value = 60.0", "value = 61.0"))
    with pytest.raises(StaleGenerationError, match="make generate"):
        import_generated(tmp_path / "pkgs", "tiny")


def test_a_folder_of_another_layout_is_stale_not_a_traceback(tmp_path):
    """A folder written by a kanegen whose extension had other C files (one SIMD unit
    fewer, say) is reported as stale in one line, not a FileNotFoundError."""
    generate_module(load_robot("planar2"), tmp_path / "pkgs", backends=())
    (tmp_path / "pkgs" / "planar2" / "planar2_simd_1.c").unlink()
    with pytest.raises(StaleGenerationError, match=r"another kanegen version \(no "
                                                   r"planar2_simd_1\.c\); run `kanegen"):
        import_generated(tmp_path / "pkgs", "planar2")


def test_a_changed_urdf_under_a_urdf_based_toml_is_detected(tmp_path):
    """The staleness hash covers the URDF a URDF-based TOML reads, not only the TOML."""
    inertial = ('<inertial><mass value="1.0"/><origin xyz="0.1 0 0"/><inertia ixx="0.01" '
                'ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>')
    urdf = tmp_path / "specs" / "arm.urdf"
    urdf.parent.mkdir()
    urdf.write_text(f"""<robot name="r"><link name="a">{inertial}</link>
      <link name="b">{inertial}</link>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/>
      <axis xyz="0 0 1"/><dynamics damping="0.5"/></joint></robot>""")
    spec = tmp_path / "specs" / "arm.toml"
    spec.write_text('name = "arm"\nurdf = "arm.urdf"\n')
    generate_module(load_robot(spec), tmp_path / "pkgs", backends=())
    written = json.loads((tmp_path / "pkgs" / "arm" / "manifest.json").read_text())
    assert written["depends"] == [str(urdf.resolve())]
    assert import_generated(tmp_path / "pkgs", "arm").DOF == 1
    urdf.write_text(urdf.read_text().replace('damping="0.5"', 'damping="0.6"'))
    with pytest.raises(StaleGenerationError, match=r"arm\.urdf changed"):
        import_generated(tmp_path / "pkgs", "arm")


def test_without_a_compiler_the_numpy_module_is_used_with_one_warning(tmp_path):
    generate_module(load_robot("planar2"), tmp_path / "pkgs", backends=())
    script = """
import sys, warnings
import numpy as np
sys.path.insert(0, sys.argv[1])
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import planar2
from sim.loader import NumpyFallbackWarning
fallback = [w for w in caught if issubclass(w.category, NumpyFallbackWarning)]
assert planar2.BACKEND == "numpy", planar2.BACKEND
assert len(fallback) == 1, [str(w.message) for w in caught]
assert "no working C compiler" in str(fallback[0].message)
import json
print(json.dumps(planar2.mass_matrix(np.array([0.3, -0.2]), m2=50.0).tolist()))
"""
    env = dict(os.environ, KANEGEN_CC=str(tmp_path / "no-such-cc"),
               KANEGEN_CACHE=str(tmp_path / "cache"))
    result = subprocess.run([sys.executable, "-c", script, str(tmp_path / "pkgs")], env=env,
                            cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    import numpy as np

    import generated.planar2 as compiled

    expected = compiled.mass_matrix(np.array([0.3, -0.2]), m2=50.0)
    np.testing.assert_allclose(json.loads(result.stdout), expected, rtol=1e-14)
