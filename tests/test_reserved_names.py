"""Names that clash with modules or call keywords (issue 34, item 3): a robot named like a
standard-library module or a package kanegen imports would generate a package shadowing
it on import; a runtime parameter named like a keyword of the runtime's calls could not
be passed. Each is refused with one line naming the key."""

from __future__ import annotations

import inspect
import sys

import pytest
from descriptions import base_document, dumps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codegen.loaders.poe_toml import load_poe
from codegen.names import CALL_KEYWORDS, IDENTIFIER, IMPORTED_MODULES
from codegen.validation import RobotSpecError

#: Standard-library modules that are valid robot names otherwise ([a-z][a-z0-9_]*).
STDLIB = sorted(n for n in sys.stdlib_module_names
                if IDENTIFIER.match(n) and n == n.lower() and n[0].isalpha())


def _refused(tmp_path, document: dict, key: str, fragment: str) -> None:
    path = tmp_path / "robot.toml"
    path.write_text(dumps(document), encoding="utf-8")
    with pytest.raises(RobotSpecError) as info:
        load_poe(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {key}: "), message
    assert fragment in message, message


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(name=st.sampled_from(STDLIB))
def test_a_robot_named_like_a_stdlib_module_is_refused(tmp_path, name):
    document = base_document()
    document["name"] = name
    _refused(tmp_path, document, "name", f"'{name}' is reserved")


@pytest.mark.parametrize("name", sorted(IMPORTED_MODULES))
def test_a_robot_named_like_an_imported_package_is_refused(tmp_path, name):
    document = base_document()
    document["name"] = name
    _refused(tmp_path, document, "name", f"'{name}' is reserved")


@pytest.mark.parametrize("name", sorted(CALL_KEYWORDS))
def test_a_parameter_named_like_a_call_keyword_is_refused(tmp_path, name):
    document = base_document()
    document["parameters"][name] = 1.0
    _refused(tmp_path, document, f"parameters.{name}", f"'{name}' is reserved")


def test_the_call_keywords_are_the_runtimes():
    """Each reserved call keyword is one the runtime really takes: the generated numpy
    functions' ``p`` and ``out``, the C extension's ``threads`` (its keyword parser), and
    :mod:`sim.rk4`'s ``package`` and ``**params``."""
    from pathlib import Path

    import sim.rk4
    from generated.planar2 import planar2_numpy

    numpy_keywords = set(inspect.signature(planar2_numpy.mass_matrix).parameters)
    assert {"p", "out"} <= numpy_keywords
    extension = Path(__file__).resolve().parents[1] / "templates" / "runtime" / "kg_extension.h"
    assert 'kg_is_name(s, len, "threads")' in extension.read_text()
    step = inspect.signature(sim.rk4.rk4_step).parameters
    assert "package" in step and any(p.kind is p.VAR_KEYWORD and p.name == "params"
                                     for p in step.values())
    assert CALL_KEYWORDS == {"p", "out", "threads", "package", "params"}


def test_the_imported_packages_include_kanegens_dependencies():
    """Every top-level module the project's own code imports (found by scanning
    codegen/ and sim/) is in IMPORTED_MODULES or the standard library."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    found = set()
    for path in [*root.joinpath("codegen").rglob("*.py"), *root.joinpath("sim").rglob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    missing = sorted(found - IMPORTED_MODULES - set(sys.stdlib_module_names))
    assert not missing, missing
