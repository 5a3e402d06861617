"""Objects shared between builds (:mod:`sim.toolchain.objects`): a unit compiled by one
multi-unit build is copied, not compiled, by the next build that compiles the same
preprocessed text with the same code-generation flags, whatever its include path; a
change in an included header, in a code-generation flag or a macro compiles it again;
the results run; the objects are cache entries that pruning ages out."""

from __future__ import annotations

import os
import subprocess
import time

import pytest

from sim import toolchain
from sim.toolchain import objects, prune

HEADER = "static inline int kg_base(void) { return 40; }\n"
UNIT = '#include "base.h"\nint kg_answer(void) { return kg_base() + VALUE; }\n'
MAIN = ('#include <stdio.h>\nint kg_answer(void);\n'
        'int main(void) { (void)kg_name; printf("%d\\n", kg_answer()); return 0; }\n')
VALUE = "-DVALUE=2"


@pytest.fixture(autouse=True)
def cache_dir(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv(toolchain.CACHE_ENV, str(root))
    for var in (toolchain.CC_ENV, toolchain.CXX_ENV):
        monkeypatch.delenv(var, raising=False)
    try:
        toolchain.compiler_command(None)
    except toolchain.CompilerUnavailable as exc:   # pragma: no cover - no compiler
        pytest.skip(str(exc))
    return root


@pytest.fixture()
def compiled(monkeypatch):
    """The sources compiled, by file name, as the units run the compiler."""
    names: list[str] = []
    real = objects.run_compiler

    def counting(argv, what, timeout):
        names.append(os.path.basename(argv[argv.index("-c") + 1]))
        return real(argv, what, timeout)

    monkeypatch.setattr(objects, "run_compiler", counting)
    return names


def sources(tmp_path, header: str = HEADER):
    folder = tmp_path / "src"
    folder.mkdir(exist_ok=True)
    (folder / "base.h").write_text(header)
    (folder / "answer.c").write_text(UNIT)
    return folder, folder / "answer.c"


def run(artefact) -> str:
    return subprocess.run([str(artefact.path)], capture_output=True, text=True,
                          check=True).stdout.strip()


def build(name, folder, unit, flags, include_dirs=()):
    main = f"static const char *kg_name = \"{name}\";\n{MAIN}"   # a unit of its own
    return toolchain.cached_build(name, [toolchain.SourceText(f"{name}_main.c", main), unit],
                                  kind=toolchain.Kind.EXECUTABLE, flags=flags,
                                  include_dirs=[folder, *include_dirs])


def test_a_unit_is_compiled_once_for_two_builds(tmp_path, compiled):
    folder, unit = sources(tmp_path)
    other = tmp_path / "unrelated"
    other.mkdir()
    first = build("first", folder, unit, ["-O2", VALUE])
    assert sorted(compiled) == ["answer.c", "first_main.c"] and run(first) == "42"
    compiled.clear()
    # another artefact, another include path the unit does not use: the object is copied
    second = build("second", folder, unit, ["-O2", VALUE], include_dirs=[other])
    assert compiled == ["second_main.c"] and run(second) == "42"


@pytest.mark.parametrize(("change", "expected"), [
    ("header", "43"),       # the included header changed
    ("flags", "42"),        # a code-generation flag changed
    ("macro", "45"),        # a macro the unit reads changed
])
def test_what_changes_the_object_compiles_it_again(tmp_path, compiled, change, expected):
    folder, unit = sources(tmp_path)
    build("first", folder, unit, ["-O2", VALUE])
    compiled.clear()
    flags = ["-O2", VALUE]
    if change == "header":
        sources(tmp_path, HEADER.replace("40", "41"))
    elif change == "flags":
        flags = ["-O1", VALUE]
    else:
        flags = ["-O2", "-DVALUE=5"]
    again = build("again", folder, unit, flags)
    assert "answer.c" in compiled and run(again) == expected


def test_the_objects_are_entries_that_pruning_ages_out(tmp_path, cache_dir):
    folder, unit = sources(tmp_path)
    build("first", folder, unit, ["-O2", VALUE])
    names = {e.name for e in prune.entries(cache_dir)}
    assert objects.ENTRY in names and "first" in names
    prune.prune(0.0, cache_dir, now=time.time() + 86400.0)
    assert objects.ENTRY not in {e.name for e in prune.entries(cache_dir)}


def test_a_duplicate_flag_keeps_its_last_place():
    assert objects._last_wins(["-O3", "-fPIC", "-O1", "-fPIC", "-O3"]) == ["-O1", "-fPIC",
                                                                           "-O3"]
