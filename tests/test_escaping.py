"""Text from a description is inert in every generated file (issue 12, class 1).

The escaping functions keep the text's value where the language has escapes (Python
strings and docstrings, C strings, JSON) and keep it on its line and closed where
it has none (C comments, Markdown). A robot whose description, parameter docs and
units, joint names and source path carry ``\"\"\"``-breakouts with Python code, ``*/``,
trigraphs, backslashes, newlines, NUL, quotes and unicode generates a package that
imports in a fresh process with the C backend, runs none of that code, shows the
text unchanged in its docstrings, and whose C compiles with ``-Werror``.
"""

from __future__ import annotations

import ast
import dataclasses
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from generation import REPO
from hypothesis import given, settings
from hypothesis import strategies as st

from codegen.emit import generate
from codegen.escape import (
    c_comment,
    c_string,
    json_string,
    markdown,
    python_docstring,
    python_string,
)
from codegen.loaders import load_robot
from sim import toolchain

MARK = "KANEGEN_PWNED"


def payload(where: str) -> str:
    """Text that, pasted raw, would run Python code creating ``MARK`` or break the C."""
    return (f'{where} """\nimport pathlib; pathlib.Path("{MARK}").write_text("x")\n"""'
            f" ''' */ #error {where} /* ??/\n\\ end\\\n"
            f' "quoted" \'single\' \\n \\x00 \x00 \t\r \u2028 \u202e é ✓ 𝔐 %s %n \\')


HOSTILE = [payload("x"), '"""', '"', "\\", "*/", "/*", "??/", "?" * 5, "a\\\nb", "\x00",
           "\udc80", "\u2028", "", "end with a quote\"", "end\\"]


@pytest.mark.parametrize("text", HOSTILE)
def test_python_escapes_keep_the_value(text):
    assert ast.literal_eval('"""' + python_docstring(text) + '"""') == text
    literal = python_string(text)
    assert literal.isascii() and ast.literal_eval(literal) == text


@pytest.mark.parametrize("text", HOSTILE)
def test_c_comment_text_cannot_close_the_comment_or_splice_lines(text):
    escaped = c_comment(text)
    assert "*/" not in escaped and "/*" not in escaped and "??" not in escaped
    assert "\n" not in escaped and "\r" not in escaped and "\x00" not in escaped
    assert not escaped.endswith("\\")


@pytest.mark.parametrize("text", HOSTILE)
def test_json_and_markdown(text):
    assert json.loads(json_string(text)) == text and json_string(text).isascii()
    escaped = markdown(text)
    assert "\n" not in escaped and not re.search(r"(?<!\\)[<>`*_\[\]#|]", escaped)


@settings(max_examples=300, deadline=None)
@given(st.text())
def test_escapes_of_arbitrary_unicode(text):
    assert ast.literal_eval('"""' + python_docstring(text) + '"""') == text
    assert ast.literal_eval(python_string(text)) == text
    assert json.loads(json_string(text)) == text
    comment = c_comment(text)
    assert not re.search(r"\*/|/\*|\?\?|[\n\r\x00]", comment) and not comment.endswith("\\")
    assert c_string(text).isascii() and "\n" not in c_string(text)


def test_c_string_keeps_the_value(tmp_path):
    try:
        cc = toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(str(exc))
    texts = [t for t in HOSTILE if "\x00" not in t and "\udc80" not in t]
    body = "".join(f'    fputs("{c_string(t)}", stdout); putchar(0);\n' for t in texts)
    (tmp_path / "strings.c").write_text(
        f"#include <stdio.h>\nint main(void)\n{{\n{body}    return 0;\n}}\n")
    subprocess.run([*cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-o",
                    str(tmp_path / "strings"), str(tmp_path / "strings.c")], check=True)
    out = subprocess.run([str(tmp_path / "strings")], capture_output=True, check=True).stdout
    assert out.split(b"\0")[:-1] == [t.encode() for t in texts]


def hostile_robot():
    robot = load_robot("planar2")
    params = tuple(dataclasses.replace(p, doc=payload(f"doc {p.name}"), unit=payload("unit"))
                   for p in robot.parameters)
    joints = tuple(dataclasses.replace(j, name=payload(f"joint {k}"))
                   for k, j in enumerate(robot.joints))
    return dataclasses.replace(robot, name="hostile", description=payload("description"),
                               parameters=params, joints=joints, source=payload("source"))


IMPORT = """
import sys, warnings
warnings.simplefilter("error")
sys.path.insert(0, sys.argv[1])
import hostile
assert hostile.BACKEND == "c", hostile.BACKEND
print(repr(hostile.__doc__))
print(repr(hostile.PACKAGE.numpy.__doc__))
print(repr(hostile.PACKAGE.manifest.description))
"""


@pytest.fixture(scope="module")
def hostile_package(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    generate(hostile_robot(), root / "pkgs")
    return root


def test_hostile_package_imports_and_runs_no_code(hostile_package):
    pkgs, work = hostile_package / "pkgs", hostile_package / "work"
    work.mkdir(exist_ok=True)
    env = {**os.environ, "PYTHONPATH": str(REPO),
           toolchain.CACHE_ENV: str(hostile_package / "cache")}
    result = subprocess.run([sys.executable, "-c", IMPORT, str(pkgs)], cwd=work, env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert not list(work.iterdir()) and not (pkgs / MARK).exists() and not Path(MARK).exists()
    package_doc, numpy_doc, description = map(ast.literal_eval, result.stdout.splitlines())
    assert description == payload("description")
    assert payload("description") in package_doc and payload("description") in numpy_doc
    assert payload("doc m1") in package_doc


def test_hostile_package_c_compiles_with_werror(hostile_package, tmp_path):
    try:
        cc = toolchain.compiler_command()
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(str(exc))
    folder = hostile_package / "pkgs" / "hostile"
    for source in ("hostile.c", "hostile_simulate.c", "hostile_casadi_adapter.c"):
        result = subprocess.run([*cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror",
                                 "-c", str(folder / source), "-o", str(tmp_path / "x.o")],
                                capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
    # every file is ASCII or UTF-8 text without NUL: nothing is pasted raw
    for path in folder.iterdir():
        if path.suffix in (".c", ".h", ".py", ".json", ".txt"):
            text = path.read_bytes()
            assert b"\x00" not in text, path
            text.decode("utf-8")


@pytest.mark.parametrize("text", ['a"b', "x\\y", 'line\nname = "evil"', "tab\there", "é😀",
                                  "\x00\x7f", "'", "\u2028"])
def test_toml_string_and_comment_round_trip(text):
    """The identified description's strings and comments read back (tomllib) as written."""
    import tomllib

    from codegen.escape import toml_comment, toml_string

    document = f"# {toml_comment(text)}\nk = {toml_string(text)}\n"
    assert tomllib.loads(document) == {"k": text}
    assert "\n" not in toml_comment(text) and toml_string(text).isascii()
