"""The backend registry (codegen/emit/backends/): one unit per backend, one list of them.

- Every backend is selected through the registry: no backend name compared, switched on
  or passed as a flag of its own in the pipeline, the manifest, the loader or the CLI
  (an AST check), and the loader has no attribute per backend.
- The registry's default entries write exactly the files of the checked-in package, with
  their bytes, each file by one backend (a runtime file of the shared table by each
  backend it names); what a runtime descriptor of a default backend says a package holds
  is there. A backend written only when named (JAX, PyTorch) writes files of its own,
  none of them checked in.
- Selection (``--backend``, ``--casadi/--no-casadi``) and the languages' contracts.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest
from click.testing import CliRunner
from generation import import_generated

from codegen import escape, names
from codegen.cli import main
from codegen.emit import backends, generate
from codegen.emit.backends.protocol import CompiledExtension, FunctionFiles, PythonModule
from codegen.emit.emission import Emission
from codegen.emit.pipeline import package_manifest, programs_of
from codegen.joint_terms import with_joint_terms
from codegen.loaders import load_robot
from codegen.manifest import FILE_NAME, Manifest
from codegen.recursive import derive
from codegen.templating import RUNTIME

REPO = Path(__file__).resolve().parents[1]
#: The modules that must select backends through the registry only.
SELECTORS = ("codegen/emit/pipeline.py", "codegen/manifest.py", "sim/loader.py",
             *sorted(p.relative_to(REPO).as_posix()
                     for p in (REPO / "codegen" / "cli").glob("*.py")))
#: What the checked-in packages hold beside the backends' files (Python's caches).
NOT_WRITTEN = {"__pycache__"}


def backend_words() -> set[str]:
    """Every backend's name and view name."""
    found = set(backends.names())
    for b in backends.BACKENDS:
        found |= set(b.views(Manifest("robot")))
    return found


def selections(path: Path) -> list[str]:
    """Where ``path`` selects a backend by itself: a comparison with a backend's name,
    a keyword argument or parameter named as a backend, a string constant naming one."""
    words = backend_words()
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        where = f"{path.name}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Compare):
            operands = [node.left, *node.comparators]
            found += [f"{where}: compares with {o.value!r}" for o in operands
                      if isinstance(o, ast.Constant) and o.value in words]
        elif isinstance(node, ast.keyword) and node.arg in words:
            found.append(f"{where}: keyword {node.arg}=")
        elif isinstance(node, ast.arg) and node.arg in words:
            found.append(f"{where}: parameter {node.arg}")
        elif isinstance(node, ast.Constant) and node.value in words:
            found.append(f"{where}: the string {node.value!r}")
    return found


def test_no_backend_is_selected_outside_the_registry():
    found = [s for rel in SELECTORS for s in selections(REPO / rel)]
    assert found == []


def test_the_selection_check_finds_what_it_looks_for(tmp_path):
    source = tmp_path / "pipeline.py"
    source.write_text('if backend == "casadi":\n    generate(robot, casadi=True)\n'
                      'def f(numpy): return "c_loop"\n')
    assert {s.split(": ", 1)[1] for s in selections(source)} == {
        "compares with 'casadi'", "the string 'casadi'", "keyword casadi=", "parameter numpy"}


def test_the_loader_has_no_attribute_per_backend():
    from sim.loader import GeneratedPackage

    assert backend_words().isdisjoint(vars(GeneratedPackage))


# -- the files --------------------------------------------------------------------


@pytest.fixture(scope="module")
def planar2_files(tmp_path_factory) -> dict[str, dict[str, bytes]]:
    """Each registered backend's files of planar2, written alone into a folder of its own."""
    model = with_joint_terms(derive(load_robot("planar2")))   # as the pipeline derives
    programs = programs_of(model)
    emission = Emission(package_manifest(model.robot, programs), tuple(programs), model.robot)
    out = {}
    for b in backends.BACKENDS:
        folder = tmp_path_factory.mktemp(b.name)
        backends.generator(b).write(emission, folder)
        out[b.name] = {p.name: p.read_bytes() for p in folder.iterdir()}
    return out


#: The backends of the checked-in packages (``make generate``: no ``--backend``).
DEFAULT = tuple(b.name for b in backends.selection(None))


def test_the_registry_writes_the_checked_in_package(planar2_files):
    folder = REPO / "generated" / "planar2"
    checked_in = {p.name for p in folder.iterdir()} - NOT_WRITTEN
    written = set().union(*(planar2_files[b] for b in DEFAULT)) | {FILE_NAME}
    assert written == checked_in
    others = set().union(*(f for b, f in planar2_files.items() if b not in DEFAULT))
    assert others and not others & checked_in
    for files in (planar2_files[b] for b in DEFAULT):
        for name, data in files.items():
            assert data == (folder / name).read_bytes(), name


def test_each_file_is_one_backends_but_the_shared_runtime_files(planar2_files):
    shared = {f.name: set(f.backends) for f in RUNTIME}
    owners: dict[str, set[str]] = {}
    for backend, files in planar2_files.items():
        for name in files:
            owners.setdefault(name, set()).add(backend)
    several = {name: who for name, who in owners.items() if len(who) > 1}
    assert several == {"kg_common.h": {"c", "casadi"}} == {
        n: b for n, b in shared.items() if len(b) > 1}
    for name, who in owners.items():
        if name in shared:
            assert who <= shared[name], name


def test_the_files_are_the_backends_of_before(planar2_files):
    """The file set of each entry, as the pipeline hard-coded it before the registry (and
    kg_rls.h since the kernel has adaptive FNTSM)."""
    man = Manifest.read(REPO / "generated" / "planar2")
    c_files = {"planar2.h", "planar2.c", "planar2_simd.h", "planar2_python.c",
               "planar2_simulate.c", "CMakeLists.txt",
               *(f"planar2_simd_{k}.c" for k in range(3)),
               "kg_common.h", "kg_sincos.h", "kg_tanh.h", "kg_extension.h", "kg_simd.h",
               "kg_simulate_batch.h", "kg_rls.h"}
    assert set(planar2_files["c"]) == c_files
    assert set(planar2_files["numpy"]) == {"planar2_numpy.py", "__init__.py", "kg_numpy.py"}
    assert set(planar2_files["casadi"]) == {
        *(f"planar2_{name}.casadi" for name in man.function_names), "planar2_casadi.c",
        "planar2_casadi.h", "planar2_casadi_adapter.c", "planar2_casadi_adapter.h",
        "planar2_casadi_python.c", "kg_common.h"}
    assert set(planar2_files["jax"]) == {"planar2_jax.py"}
    assert set(planar2_files["torch"]) == {"planar2_torch.py"}


@pytest.mark.parametrize("robot", sorted(p.name for p in (REPO / "generated").iterdir()
                                          if (p / FILE_NAME).is_file()))
def test_every_view_of_every_shipped_package_is_there(robot):
    folder = REPO / "generated" / robot
    man = Manifest.read(folder)
    for name, (b, view) in backends.views(man).items():
        if b.name not in DEFAULT:
            continue
        if isinstance(view, CompiledExtension):
            files = view.sources
        elif isinstance(view, PythonModule):
            files = (f"{view.module}.py",)
        else:
            assert isinstance(view, FunctionFiles)
            files = tuple(view.pattern.format(robot=robot, name=f) for f in man.function_names)
        assert [f for f in files if not (folder / f).is_file()] == [], name


def test_the_runtime_loads_every_view():
    package = importlib.import_module("generated.planar2").PACKAGE
    views = backends.views(package.manifest)
    assert set(views) == {"c", "numpy", "casadi_functions", "casadi_c", "jax", "torch"}
    assert package.numpy.__name__ == "generated.planar2.planar2_numpy"
    assert sorted(package.casadi_functions) == sorted(package.function_names)
    assert package.casadi_c.__name__ == "_planar2_casadi"
    with pytest.raises(AttributeError, match=r"no jax files \(planar2_jax.py is missing\); "
                       r"generate them with `kanegen generate planar2 --backend jax`"):
        package.jax  # noqa: B018
    with pytest.raises(AttributeError, match=r"no torch files \(planar2_torch.py is missing\); "
                       r"generate them with `kanegen generate planar2 --backend torch`"):
        package.torch  # noqa: B018
    with pytest.raises(AttributeError, match="no backend view 'tensorflow'"):
        package.tensorflow  # noqa: B018


# -- selection -------------------------------------------------------------------


def test_selection():
    def chosen(*args):
        return [b.name for b in backends.selection(*args)]

    assert chosen() == ["c", "numpy", "casadi"]
    assert chosen(()) == ["c", "numpy"]
    assert chosen(["casadi"]) == chosen(None, {"casadi": True}) == ["c", "numpy", "casadi"]
    assert chosen(None, {"casadi": False}) == chosen(["casadi"], {"casadi": False}) == [
        "c", "numpy"]
    assert chosen(None, {"casadi": None}) == ["c", "numpy", "casadi"]
    assert chosen(["jax"]) == ["c", "numpy", "jax"]
    assert chosen(["casadi", "jax"]) == ["c", "numpy", "casadi", "jax"]
    assert chosen(["torch"]) == ["c", "numpy", "torch"]
    assert chosen(["torch", "jax"]) == ["c", "numpy", "jax", "torch"]
    with pytest.raises(KeyError, match="no backend 'rust'; known: c, numpy, casadi, jax, torch"):
        backends.selection(["rust"])
    with pytest.raises(ValueError, match="'numpy' is written for every package"):
        backends.selection(None, {"numpy": False})
    assert backends.imported().name == "c" and backends.fallback().name == "numpy"


@pytest.mark.parametrize(("flags", "casadi_files"), [
    ([], True), (["--no-casadi"], False), (["--backend", "numpy"], False),
    (["--backend", "casadi"], True), (["--backend", "casadi", "--no-casadi"], False)])
def test_generate_backend_flags(tmp_path, flags, casadi_files):
    result = CliRunner().invoke(main, ["generate", "planar2", "--out", str(tmp_path),
                                       "--no-compile", *flags])
    assert result.exit_code == 0, result.output
    folder = tmp_path / "planar2"
    assert (folder / "planar2_mass_matrix.casadi").is_file() is casadi_files
    assert (folder / "planar2_casadi.c").is_file() is casadi_files
    assert (folder / "planar2.c").is_file() and (folder / "planar2_numpy.py").is_file()


def test_a_view_of_a_backend_not_generated_names_the_flag(tmp_path):
    """A package written without CasADi: its CasADi views say how to generate them (not
    CasADi's "could not open" error)."""
    generate(load_robot("planar2"), tmp_path, backends=("numpy",))
    package = import_generated(tmp_path, "planar2").PACKAGE
    for view in ("casadi_functions", "casadi_c"):
        with pytest.raises(AttributeError, match=r"no casadi files \(planar2_.* is missing\); "
                           r"generate them with `kanegen generate planar2 --backend casadi`"):
            getattr(package, view)
    assert package.numpy.mass_matrix([0.1, 0.2]).shape == (2, 2)


def test_an_unknown_backend_is_a_usage_error(tmp_path):
    result = CliRunner().invoke(main, ["generate", "planar2", "--out", str(tmp_path),
                                       "--backend", "rust"])
    assert result.exit_code == 2 and "'rust' is not one of" in result.output


# -- languages ---------------------------------------------------------------------


@pytest.mark.parametrize("backend", backends.BACKENDS, ids=lambda b: b.name)
def test_every_language_has_reserved_words_and_escapes(backend):
    for language in backend.languages:
        assert language in names.RESERVED and language in escape.LANGUAGES
        assert [w for w in sorted(names.RESERVED[language]) if names.clash(w) is None] == []
        assert set(escape.LANGUAGES[language]) <= set(escape.FILTERS)
