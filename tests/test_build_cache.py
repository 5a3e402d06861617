"""The build cache and toolchain under hostile conditions (issue 11 item 2, issue 12 classes
2, 3 and 7): corrupt entries are rebuilt before anything is loaded, unsafe entries are
refused, malformed variables give one line naming them, C that does not compile is an
error with the compiler's message, and one key recipe serves every artefact."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from sim import toolchain
from sim.toolchain import cache
from sim.toolchain import key as recipe_module

PROJECT = Path(__file__).resolve().parents[1]
PLANAR2 = PROJECT / "generated" / "planar2"

ANSWER_C = """\
#define PY_SSIZE_T_CLEAN
#include <Python.h>
static PyObject *answer(PyObject *self, PyObject *args)
{
    (void)self; (void)args;
    return PyLong_FromLong(42);
}
static PyMethodDef methods[] = {{"answer", answer, METH_NOARGS, "42."}, {NULL, NULL, 0, NULL}};
static struct PyModuleDef def = {PyModuleDef_HEAD_INIT, "_kg_answer", NULL, -1, methods,
                                 NULL, NULL, NULL, NULL};
PyMODINIT_FUNC PyInit__kg_answer(void) { return PyModule_Create(&def); }
"""

#: Builds and imports the answer module in a fresh process; prints "<answer> <compiled>".
IMPORT_ANSWER = f"""
import sys
from sim import toolchain
mod = toolchain.build_module("_kg_answer", [toolchain.SourceText("_kg_answer.c", {ANSWER_C!r})])
print(mod.answer(), mod.__kanegen_build__.compiled)
"""

LIB_C = "int kg_twice(int x) { return 2 * x; }\n"


@pytest.fixture(autouse=True)
def cache_dir(tmp_path, monkeypatch):
    """A fresh cache per test, the default compiler."""
    root = tmp_path / "cache"
    monkeypatch.setenv(toolchain.CACHE_ENV, str(root))
    for var in (toolchain.CC_ENV, toolchain.CXX_ENV):
        monkeypatch.delenv(var, raising=False)
    return root


@pytest.fixture(autouse=True)
def _need_compiler():
    try:
        toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(f"no C compiler: {exc}")


def run_python(code: str, cache_dir: Path, **env: str) -> subprocess.CompletedProcess:
    environ = {**os.environ, "PYTHONPATH": str(PROJECT), toolchain.CACHE_ENV: str(cache_dir), **env}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=environ, timeout=300, check=False)


def shared_lib(**options) -> toolchain.Artefact:
    return toolchain.cached_build("kg_twice", [toolchain.SourceText("kg_twice.c", LIB_C)],
                              kind=toolchain.Kind.SHARED, flags=["-O2"], **options)


# ---------------------------------------------------------------------------
# Corrupt entries are detected before loading and rebuilt
# ---------------------------------------------------------------------------


CORRUPTIONS = {
    "truncated": lambda data: data[: len(data) // 3],
    "zero-byte": lambda data: b"",
    "garbage": lambda data: os.urandom(len(data)),   # same size: only the SHA-256 tells
}


@pytest.mark.parametrize("corruption", sorted(CORRUPTIONS))
def test_corrupt_extension_is_rebuilt_not_loaded(cache_dir, corruption):
    first = run_python(IMPORT_ANSWER, cache_dir)
    assert first.returncode == 0, first.stderr
    assert first.stdout.split() == ["42", "True"]
    [artefact] = [p for p in cache_dir.rglob("_kg_answer*") if p.suffix == ".so"]
    artefact.write_bytes(CORRUPTIONS[corruption](artefact.read_bytes()))
    # a truncated library given to dlopen dies with SIGBUS (returncode -7): it must be
    # verified and rebuilt first
    second = run_python(IMPORT_ANSWER, cache_dir)
    assert second.returncode == 0, (second.returncode, second.stderr)
    assert second.stdout.split() == ["42", "True"]
    assert toolchain.verify(artefact, cache.read_record(artefact)["key"]) is None
    third = run_python(IMPORT_ANSWER, cache_dir)
    assert third.stdout.split() == ["42", "False"]     # and then trusted again


def test_corrupt_simulation_kernel_is_rebuilt(cache_dir):
    code = ("from sim.simulate import Simulator\n"
            "s = Simulator('planar2')\nprint(s.library)\n")
    first = run_python(code, cache_dir)
    assert first.returncode == 0, first.stderr
    library = Path(first.stdout.split()[-1])
    assert library.is_relative_to(cache_dir)
    library.write_bytes(library.read_bytes()[:4096])
    second = run_python(code, cache_dir)
    assert second.returncode == 0, (second.returncode, second.stderr)
    assert Path(second.stdout.split()[-1]) == library
    assert library.stat().st_size > 4096


@pytest.mark.parametrize("damage", ["no checksum file", "checksum file of another build",
                                    "unreadable checksum file"])
def test_entry_without_a_valid_checksum_is_rebuilt(damage):
    art = shared_lib()
    record = cache.checksum_file(art.path)
    if damage == "no checksum file":
        record.unlink()
    elif damage == "checksum file of another build":
        record.write_text(record.read_text().replace(art.key, "0" * 64))
    else:
        record.write_text("{not json")
    assert toolchain.verify(art.path, art.key) == damage
    again = shared_lib()
    assert again.compiled and again.path == art.path
    assert toolchain.verify(art.path, art.key) is None
    assert not shared_lib().compiled


def test_a_killed_builds_leftovers_are_removed_on_rebuild():
    art = shared_lib()
    leftover = art.path.parent / f".{art.path.name}.abc123.tmp"
    leftover.write_bytes(b"half a library")
    art.path.unlink()
    assert shared_lib().compiled
    assert not leftover.exists()


# ---------------------------------------------------------------------------
# Unsafe entries and roots are refused
# ---------------------------------------------------------------------------


def _refused(exc: pytest.ExceptionInfo, path: Path, why: str) -> None:
    message = str(exc.value)
    assert "\n" not in message
    assert str(path) in message and why in message and toolchain.CACHE_ENV in message


def test_world_writable_entry_is_refused():
    art = shared_lib()
    os.chmod(art.path, 0o666)
    with pytest.raises(toolchain.UnsafeCache) as exc:
        shared_lib()
    _refused(exc, art.path, "writable by others (mode 666)")
    os.chmod(art.path, 0o755)
    os.chmod(art.path.parent, 0o777)
    with pytest.raises(toolchain.UnsafeCache) as exc:
        shared_lib()
    _refused(exc, art.path.parent, "mode 777")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="needs root")
def test_entry_of_another_user_is_refused():
    import pwd

    nobody = pwd.getpwnam("nobody").pw_uid
    art = shared_lib()
    os.chown(art.path, nobody, -1)
    with pytest.raises(toolchain.UnsafeCache) as exc:
        shared_lib()
    _refused(exc, art.path, f"owned by uid {nobody}")
    os.chown(art.path, os.geteuid(), -1)
    os.chown(cache.checksum_file(art.path), nobody, -1)
    with pytest.raises(toolchain.UnsafeCache):
        shared_lib()


def test_unsafe_cache_root_is_refused(cache_dir):
    cache_dir.mkdir()
    os.chmod(cache_dir, 0o777)
    with pytest.raises(toolchain.UnsafeCache) as exc:
        shared_lib()
    _refused(exc, cache_dir, "mode 777")
    with pytest.raises(toolchain.UnsafeCache):
        toolchain.check_environment()
    assert list(cache_dir.iterdir()) == []       # nothing was built into it


def test_new_cache_folders_are_not_group_writable(cache_dir):
    old = os.umask(0o002)
    try:
        art = shared_lib()
    finally:
        os.umask(old)
    for path in (cache_dir, art.path.parent.parent, art.path.parent, art.path,
                 cache.checksum_file(art.path)):
        assert path.stat().st_mode & 0o022 == 0, path


# ---------------------------------------------------------------------------
# Environment variables: one line naming the variable, before any work
# ---------------------------------------------------------------------------


def _kanegen(tmp_path: Path, *args: str, **env: str) -> subprocess.CompletedProcess:
    environ = {**os.environ, "PYTHONPATH": str(PROJECT), **env}
    return subprocess.run([sys.executable, "-m", "codegen.cli", *args], capture_output=True,
                          text=True, env=environ, timeout=300, check=False, cwd=tmp_path)


@pytest.mark.parametrize("below", [False, True])
def test_cache_variable_naming_a_file(tmp_path, monkeypatch, below):
    file = tmp_path / "a-file"
    file.write_text("x")
    value = str(file / "sub" if below else file)
    monkeypatch.setenv(toolchain.CACHE_ENV, value)
    with pytest.raises(toolchain.ConfigurationError) as exc:
        shared_lib()
    message = str(exc.value)
    assert "\n" not in message and f"{toolchain.CACHE_ENV}={value}" in message
    assert "not a folder" in message
    out = tmp_path / "out"
    proc = _kanegen(tmp_path, "generate", "planar2", "--no-casadi", "--out", str(out),
                    **{toolchain.CACHE_ENV: value})
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines() == [f"Error: {message}"]
    assert "Traceback" not in proc.stderr and not out.exists()     # before any work


@pytest.mark.parametrize("variable", [toolchain.CC_ENV, toolchain.CXX_ENV])
def test_compiler_variable_with_an_unbalanced_quote(tmp_path, monkeypatch, variable):
    value = 'gcc "-O2'
    monkeypatch.setenv(variable, value)
    with pytest.raises(toolchain.ConfigurationError) as exc:
        toolchain.check_environment()
    message = str(exc.value)
    assert "\n" not in message and variable in message and "quot" in message
    if variable == toolchain.CC_ENV:
        # not "no compiler": no silent numpy fallback either
        with pytest.raises(toolchain.ConfigurationError):
            shared_lib()
    out = tmp_path / "out"
    for args in (["generate", "planar2", "--out", str(out)], ["paper", "--out", str(out)]):
        proc = _kanegen(tmp_path, *args, **{variable: value})
        assert proc.returncode == 1, proc.stderr
        assert proc.stderr.strip().splitlines() == [f"Error: {message}"]
        assert not out.exists()


def test_empty_compiler_variable(monkeypatch):
    monkeypatch.setenv(toolchain.CC_ENV, "  ")
    with pytest.raises(toolchain.ConfigurationError, match=rf"{toolchain.CC_ENV}='  ' names no"):
        toolchain.compiler_command()


# ---------------------------------------------------------------------------
# Compile failures are errors with the compiler's message; no compiler falls back
# ---------------------------------------------------------------------------


def test_broken_source_shows_the_compilers_message():
    with pytest.raises(toolchain.CompilationFailed) as exc:
        toolchain.cached_build("kg_broken", [toolchain.SourceText("kg_broken.c", "int f( {\n")],
                           kind=toolchain.Kind.SHARED)
    message = str(exc.value)
    assert message.startswith("compiling shared kg_broken failed (exit status ")
    assert "kg_broken.c:1:" in message and "error" in message
    assert not isinstance(exc.value, toolchain.CompilerUnavailable)


def test_long_compiler_output_is_trimmed():
    source = "".join(f"int f{i}(void) {{ return undeclared{i}; }}\n" for i in range(100))
    with pytest.raises(toolchain.CompilationFailed) as exc:
        toolchain.cached_build("kg_noisy", [toolchain.SourceText("kg_noisy.c", source)],
                           kind=toolchain.Kind.SHARED)
    shown = str(exc.value).splitlines()
    assert len(shown) <= toolchain.errors.SHOWN_LINES + 3 and shown[-1].endswith("more lines)")
    assert len(exc.value.stderr.splitlines()) > toolchain.errors.SHOWN_LINES


def _copy_planar2(tmp_path: Path) -> Path:
    folder = tmp_path / "planar2"
    shutil.copytree(PLANAR2, folder, ignore=shutil.ignore_patterns("__pycache__"))
    return folder


def test_loader_raises_on_c_that_does_not_compile(tmp_path):
    from sim import loader

    folder = _copy_planar2(tmp_path)
    c_file = folder / "planar2.c"
    c_file.write_text(c_file.read_text() + "\nthis is not C;\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", loader.NumpyFallbackWarning)
        with pytest.raises(toolchain.CompilationFailed, match=r"planar2\.c") as exc:
            loader.load_package("kg_planar2_broken", str(folder / "__init__.py"))
        with pytest.raises(toolchain.CompilationFailed):
            loader.compile_folder(folder)
    assert "this is not C" in exc.value.stderr


def test_loader_falls_back_to_numpy_only_without_a_compiler(tmp_path, monkeypatch):
    from sim import loader

    folder = _copy_planar2(tmp_path)
    monkeypatch.setenv(toolchain.CC_ENV, "/nonexistent/kanegen-cc")
    with pytest.warns(loader.NumpyFallbackWarning, match="not found"):
        package = loader.load_package("kg_planar2_nocc", str(folder / "__init__.py"))
    assert package.backend == "numpy"
    assert loader.compile_folder(folder) is False


# ---------------------------------------------------------------------------
# One key recipe for every artefact
# ---------------------------------------------------------------------------


def test_cpu_part_of_the_key_has_the_cpu_flags():
    flags = recipe_module.cpuinfo(("flags", "Features"))
    if flags is None:
        pytest.skip("no /proc/cpuinfo flags")
    assert flags in recipe_module.cpu_id()
    assert recipe_module.cpuinfo(("model name",)) in recipe_module.cpu_id()


def test_key_changes_with_cpu_compiler_and_flags(monkeypatch):
    cmd = toolchain.compiler_command()
    sources = [toolchain.SourceText("a.c", LIB_C)]
    base = toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O2"], sources)
    assert toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O2"], sources) == base
    assert toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O3"], sources) != base
    assert toolchain.build_key(toolchain.Kind.EXECUTABLE, cmd, ["-O2"], sources) != base
    assert toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O2"],
                               [toolchain.SourceText("a.c", "")]) != base
    assert toolchain.build_key(toolchain.Kind.SHARED, [*cmd, "-m64"], ["-O2"], sources) != base
    cpu = recipe_module.cpu_id()
    monkeypatch.setattr(recipe_module, "cpu_id", lambda: cpu + " avx512f")
    assert toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O2"], sources) != base
    monkeypatch.setattr(recipe_module, "cpu_id", lambda: cpu)
    identity = recipe_module.compiler_identity(cmd)
    monkeypatch.setattr(recipe_module, "compiler_identity", lambda c: identity + " (upgraded)")
    assert toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O2"], sources) != base


def test_key_hashes_the_headers_the_sources_include(tmp_path):
    """Included headers (conditionally too, through other headers, by either include
    form, the first -I folder that has the name) enter the key; no other header does."""
    first, second = tmp_path / "first", tmp_path / "second"
    first.mkdir()
    second.mkdir()
    source = first / "a.c"
    source.write_text('#include "x.h"\n#if 0\n  #  include "cond.h"\n#endif\n'
                      "#include <stdio.h>\nint a;\n")
    files = {first / "x.h": "#include <deep.h>\n", first / "cond.h": "",
             second / "deep.h": "", second / "x.h": "", first / "other.h": "",
             second / "cond.h": ""}
    for path, text in files.items():
        path.write_text(text)
    cmd = toolchain.compiler_command()

    def key() -> str:
        return toolchain.build_key(toolchain.Kind.SHARED, cmd, ["-O2"], [source],
                               header_dirs=[first, second])

    base = key()
    for path, counts in [(first / "x.h", True), (first / "cond.h", True),
                         (second / "deep.h", True), (first / "other.h", False),
                         (second / "x.h", False), (second / "cond.h", False)]:
        path.write_text(path.read_text() + "/* changed */\n")
        assert (key() != base) == counts, path
        path.write_text(files[path])
        assert key() == base


def test_extension_kernel_and_harness_share_the_recipe(monkeypatch, tmp_path):
    """Every artefact goes through cached_build's build_key: the extension, the simulation
    kernel, a bench harness; a different CPU gives each a new key (and entry)."""
    from sim import simulate
    from sim.bench import native
    from sim.loader import load_package, read_manifest

    calls: list[tuple[str, str]] = []
    recipe = cache.build_key

    def spy(kind, *args, **kwargs):
        key = recipe(kind, *args, **kwargs)
        calls.append((kind.value, key))
        return key

    monkeypatch.setattr(cache, "build_key", spy)
    manifest = read_manifest(PLANAR2)

    def build_all() -> list[str]:
        calls.clear()
        package = load_package("kg_planar2_recipe", str(PLANAR2 / "__init__.py"))
        ext = package.c.__kanegen_build__
        kernel = simulate.build_kernel(PLANAR2, manifest)
        harness = native.executable("kg_hello", 'int main(void) { return 0; }\n', ".c", ["-O1"])
        assert [k for k, _ in calls] == ["extension", "shared", "executable"]
        for (_, key), path in zip(calls, (ext.path, kernel, harness.path), strict=True):
            assert path.parent.name == key[:24]
        return [key for _, key in calls]

    before = build_all()
    cpu = recipe_module.cpu_id()
    monkeypatch.setattr(recipe_module, "cpu_id", lambda: cpu + " (another CPU)")
    after = build_all()
    assert all(a != b for a, b in zip(before, after, strict=True))


def test_harness_not_cached_and_run(tmp_path):
    from sim.bench import native

    source = '#include <stdio.h>\nint main(void) { printf("{\\"x\\": 7}"); return 0; }\n'
    with pytest.raises(toolchain.NotCached, match="kg_json is not cached"):
        native.executable("kg_json", source, ".c", ["-O1"], compile_allowed=False)
    exe = native.executable("kg_json", source, ".c", ["-O1"])
    assert exe.compiled and native.run_json([exe.path]) == {"x": 7}
    again = native.executable("kg_json", source, ".c", ["-O1"], compile_allowed=False)
    assert again.path == exe.path and not again.compiled


# ---------------------------------------------------------------------------
# Several translation units: compiled apart (in parallel), per-unit flags, one link
# ---------------------------------------------------------------------------

UNIT_A = "int kg_unit_b(void);\nint kg_sum(void) { return UNIT + kg_unit_b(); }\n"
UNIT_B = "int kg_unit_b(void) { return 10 * UNIT; }\n"


def _units(unit_flags) -> toolchain.Artefact:
    return toolchain.cached_build("kg_units", [toolchain.SourceText("a.c", UNIT_A),
                                           toolchain.SourceText("b.c", UNIT_B)],
                              kind=toolchain.Kind.SHARED, flags=["-O2", "-DUNIT=1"],
                              unit_flags=unit_flags)


def test_units_are_compiled_apart_with_their_own_flags_and_linked():
    import ctypes

    same = _units(None)
    own = _units({"b.c": ["-UUNIT", "-DUNIT=3"]})   # b.c alone sees UNIT = 3
    assert same.key != own.key   # the unit flags are part of the key
    assert ctypes.CDLL(str(same.path)).kg_sum() == 1 + 10
    assert ctypes.CDLL(str(own.path)).kg_sum() == 1 + 30
    assert {p.name for p in own.path.parent.glob(".*")} <= {".lock"}   # no object left


def test_a_failing_unit_is_the_compilers_message():
    with pytest.raises(toolchain.CompilationFailed) as exc:
        toolchain.cached_build("kg_units_bad", [toolchain.SourceText("a.c", UNIT_A),
                                            toolchain.SourceText("b.c", "int broken(")],
                           kind=toolchain.Kind.SHARED, flags=["-DUNIT=1"])
    assert "b.c" in str(exc.value)


def _wrapper(tmp_path: Path, name: str, on_param: str) -> Path:
    """A compiler command that logs its arguments, then on a ``--param`` argument runs
    ``on_param`` (shell) instead of the real compiler."""
    real = toolchain.compiler_command()
    script = tmp_path / name
    script.write_text(f"#!/bin/sh\necho \"$@\" >> {tmp_path / (name + '.log')}\n"
                      f"case \"$*\" in *--param*) {on_param} ;; esac\n"
                      f"exec {' '.join(real)} \"$@\"\n")
    script.chmod(0o755)
    return script


@pytest.mark.parametrize("on_param", ["exit 1",                       # an old GCC
                                      "echo 'warning: unused' >&2"])  # Clang-like
def test_pass_limits_are_left_out_where_the_compiler_does_not_take_them(tmp_path, on_param):
    cc = _wrapper(tmp_path, "cc_without_params", on_param)
    assert toolchain.pass_limit_flags([str(cc)]) == ()
    lib = shared_lib(cc=str(cc))   # builds: no --param reaches the compile
    assert lib.compiled
    runs = (tmp_path / "cc_without_params.log").read_text().splitlines()
    assert "--param" in runs[0] and "kg_twice.c" in runs[-1]   # the probe ... the build
    assert not any("--param" in line for line in runs[1:])


def test_pass_limits_reach_a_gcc_build(tmp_path):
    cc = _wrapper(tmp_path, "cc_logged", ":")
    if "__clang__" in subprocess.run([str(cc), "-dM", "-E", "-x", "c", os.devnull],
                                     capture_output=True, text=True, check=True).stdout:
        pytest.skip("the C compiler is Clang")
    assert toolchain.pass_limit_flags([str(cc)]) == toolchain.GCC_PASS_LIMITS
    plain = shared_lib()
    limited = shared_lib(cc=str(cc))
    assert limited.compiled and limited.key != plain.key   # the wrapper and flags: a new key
    build_line = (tmp_path / "cc_logged.log").read_text().splitlines()[-1]
    assert "kg_twice.c" in build_line
    assert all(flag in build_line.split() for flag in toolchain.GCC_PASS_LIMITS)
