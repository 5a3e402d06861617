"""The import rules of DESIGN.md: arrows run one way.

- The generator (``codegen``) never imports ``sim``; the one exception is the command
  line, the package ``codegen/cli/``, which sees everything, and which no module outside
  it imports.
- The runtime (:data:`RUNTIME`, its one definition: what ``import generated.<robot>``
  loads) imports neither SymPy, Jinja, CasADi nor a generator module; the light tools on
  it (:data:`LIGHT_TOOLS`: the simulation kernel) load only the runtime and the numeric
  gains besides.
- The generator's parts (``codegen.<module>``, ``codegen.<subpackage>``) form no cycle.

Checked twice: by importing in a fresh interpreter and reading ``sys.modules`` (what
really loads, lazy imports included), and by scanning the source's import statements
(what could load, any branch).
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: The runtime, what a generated package imports at run time (with its packages'
#: ``__init__``; ``*`` is one more name): the loader, the toolchain (compiler, cache,
#: extension import), atomic writes of cache entries, and the stdlib-only contract modules
#: of ``codegen`` it reads: the typed manifest, the project's folders, the output folder's
#: locks, the backend registry
#: and each backend's descriptor (its ``__init__``, not its generator part). Besides, each
#: package carries the plain runtime files of ``templates/runtime/``
#: (:data:`codegen.templating.RUNTIME`).
RUNTIME = ("sim.loader", "sim.package_hints", "sim.toolchain", "sim.toolchain.*", "sim.atomic",
           "codegen.manifest", "codegen.paths", "codegen.folder_lock", "codegen.emit.backends",
           "codegen.emit.backends.*")
#: Runtime modules that only a call loads, not the package's import (the cache pruning's
#: option check); the same rules as :data:`RUNTIME`.
ON_CALL = ("sim.limits",)
#: Tools that run on the runtime alone, with the numeric gains (numpy) besides; the
#: runtime may call them (a package's RK4 attributes are sim.rk4's, a floating base's
#: manifold compositions sim.rk4_manifold's, numpy alone).
LIGHT_TOOLS = {"sim.simulate": ("codegen.gains", "sim.batch", "sim.trajectory"),
               "sim.rk4": ("sim.rk4_manifold",)}
#: Heavy generator-side dependencies the runtime must not load.
FORBIDDEN = ("sympy", "jinja2", "casadi")
#: The package whose import is the runtime's, and its parents.
PACKAGE = "generated.planar2"
#: The one package of codegen allowed to import sim.
CLI = "codegen.cli"


def matches(name: str, pattern: str) -> bool:
    """Whether module ``name`` is ``pattern``, whose ``*`` stands for one name."""
    parts, wanted = name.split("."), pattern.split(".")
    return len(parts) == len(wanted) and all(w in ("*", p) for p, w in zip(parts, wanted,
                                                                           strict=True))


def parent(name: str, pattern: str) -> bool:
    """Whether ``name`` is a package above ``pattern`` (its ``__init__`` runs first)."""
    return pattern.startswith(f"{name}.")


def within(name: str, patterns) -> bool:
    """Whether module ``name`` is one of ``patterns`` or a package above one."""
    return any(matches(name, p) or parent(name, p) for p in patterns)


def project_modules(loaded: list[str]) -> set[str]:
    return {m for m in loaded if m.split(".")[0] in ("codegen", "sim", "generated")}


def in_cli(name: str) -> bool:
    """Whether the dotted module ``name`` is the command line or one of its modules."""
    return name == CLI or name.startswith(f"{CLI}.")


def loaded_after(statement: str) -> list[str]:
    """The modules in ``sys.modules`` after running ``statement`` in a new interpreter."""
    code = f"import json, sys\n{statement}\nprint(json.dumps(sorted(sys.modules)))"
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get(
        "PYTHONPATH", "")])}
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.splitlines()[-1])


def test_a_generated_package_loads_exactly_the_runtime():
    loaded = loaded_after(f"import {PACKAGE}")
    assert sorted({m.split(".")[0] for m in loaded} & set(FORBIDDEN)) == []
    outside = sorted(m for m in project_modules(loaded)
                     if not within(m, (*RUNTIME, *ON_CALL, PACKAGE)))
    assert outside == [], f"importing {PACKAGE} loads {outside}, outside the runtime"
    assert [r for r in RUNTIME if not any(matches(m, r) for m in loaded)] == [], \
        "a runtime module it does not load"


def test_runtime_sources_import_no_symbolic_stack_and_no_generator_module():
    """Any branch: a lazy import of the generator by the runtime would show here."""
    found = modules("codegen") | modules("sim")
    runtime = (*RUNTIME, *ON_CALL)
    sources = {name: path for name, path in found.items() if within(name, runtime)}
    assert {"sim.loader", "codegen.emit.backends.c"} <= set(sources)
    offenders = {name: sorted(n for n in imported_names(path) if n.split(".")[0] in FORBIDDEN
                              or (n in found and not within(n, (*runtime, *LIGHT_TOOLS))))
                 for name, path in sources.items()}
    assert {k: v for k, v in offenders.items() if v} == {}


def modules(package: str) -> dict[str, Path]:
    """Every module of ``package`` (a folder of the checkout) by dotted name."""
    found = {}
    for path in sorted((REPO / package).rglob("*.py")):
        parts = path.relative_to(REPO).with_suffix("").parts
        found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return found


def runtime_modules() -> list[str]:
    """The modules of the checkout that :data:`RUNTIME` names (no parent packages)."""
    return sorted(name for name in modules("codegen") | modules("sim")
                  if any(matches(name, p) for p in (*RUNTIME, *ON_CALL)))


@pytest.mark.parametrize("module", [*runtime_modules(), *LIGHT_TOOLS])
def test_runtime_and_light_tools_load_no_symbolic_stack_and_no_generator_module(module):
    loaded = loaded_after(f"import {module}")
    allowed = (*RUNTIME, *ON_CALL, module, *LIGHT_TOOLS.get(module, ()))
    offenders = sorted({m.split(".")[0] for m in loaded if m.split(".")[0] in FORBIDDEN}
                       | {m for m in project_modules(loaded) if not within(m, allowed)})
    assert offenders == [], f"importing {module} loads {offenders}"


def imported_names(path: Path) -> set[str]:
    """Dotted names of every import statement in ``path`` (any depth, any branch), with
    ``from a import b`` giving ``a`` and ``a.b``; relative imports are not used here."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    return names


def test_codegen_never_imports_sim_except_the_cli():
    offenders = {name: sorted(n for n in imported_names(path) if n.split(".")[0] == "sim")
                 for name, path in modules("codegen").items() if not in_cli(name)}
    assert {k: v for k, v in offenders.items() if v} == {}
    users = [name for name, path in modules("codegen").items() | modules("sim").items()
             if not in_cli(name) and any(in_cli(n) for n in imported_names(path))]
    assert users == [], f"{users} import the CLI, which sees sim: import what it uses instead"


def test_generator_modules_load_no_sim():
    names = [name for name in modules("codegen") if not in_cli(name)]
    loaded = loaded_after("\n".join(f"import {name}" for name in names))
    assert [m for m in loaded if m.split(".")[0] == "sim"] == []


def component(name: str) -> str:
    """The part of the generator a module belongs to: ``codegen.emit.pipeline`` →
    ``codegen.emit`` (importing a submodule runs its package's ``__init__``)."""
    return ".".join(name.split(".")[:2])


def test_generator_parts_form_no_cycle():
    found = modules("codegen")
    graph: dict[str, set[str]] = {}
    for name, path in found.items():
        targets = {component(n) for n in imported_names(path) if n in found}
        graph.setdefault(component(name), set()).update(targets - {component(name)})
    cycles = []

    def visit(node: str, trail: list[str]) -> None:
        for nxt in sorted(graph.get(node, ())):
            if nxt in trail:
                cycles.append(" -> ".join([*trail[trail.index(nxt):], nxt]))
            elif nxt not in done:
                visit(nxt, [*trail, nxt])
        done.add(node)

    done: set[str] = set()
    for start in sorted(graph):
        if start not in done:
            visit(start, [start])
    assert cycles == []
