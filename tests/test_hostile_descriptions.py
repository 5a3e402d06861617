"""Hostile and broken robot descriptions (issue 12, the loaders' classes): names that would
clash in generated code (class 2), text no generated file can carry (part of class 1),
numbers that are not finite or absurd after evaluation (class 5), expressions that would
exhaust time or memory (class 6), files that are not descriptions (class 4) and huge URDFs
(class 9). Each must fail with one line ``FILE: KEY: problem; fix`` and no traceback;
a fuzz test feeds arbitrary unicode into every name and text field."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from descriptions import INERTIAL, base_document, dumps, urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codegen.cli import main
from codegen.loaders import load_robot
from codegen.names import IDENTIFIER, clash
from codegen.validation import RobotSpecError

ROOT = Path(__file__).resolve().parents[1]


def message_of(path: Path, **options) -> str:
    with pytest.raises(RobotSpecError) as info:
        load_robot(path, **options)
    message = str(info.value)
    assert "\n" not in message and "Traceback" not in message, message
    assert len(message) < 400, message
    return message


def expect(path: Path, key: str | None, *fragments: str, **options) -> str:
    """The one-line error of loading ``path``: it starts with ``path: key: `` and contains
    every fragment."""
    message = message_of(path, **options)
    prefix = f"{path}: {key}: " if key else f"{path}: "
    assert message.startswith(prefix), message
    for fragment in fragments:
        assert fragment in message, message
    return message


def write_toml(tmp_path: Path, doc: dict, name: str = "arm.toml") -> Path:
    path = tmp_path / name
    path.write_text(dumps(doc), encoding="utf-8")
    return path


def write(tmp_path: Path, content: str | bytes, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return path


def with_mass(value) -> dict:
    doc = base_document()
    doc["joints"][0]["link"]["mass"] = value
    return doc


# --------------------------------------------------------------------------- class 2: names
CLASHES = {
    "int": "C keyword", "double": "C keyword", "restrict": "C keyword", "inline": "C keyword",
    "for": "C keyword", "bool": "C keyword", "class": "C++ keyword", "namespace": "C++ keyword",
    "template": "C++ keyword", "lambda": "Python keyword", "match": "Python keyword",
    "None": "Python keyword", "pow": "C library", "fabs": "C library", "NAN": "C library",
    "INFINITY": "C library", "sinf": "C library", "exp": "C library", "memcpy": "C library",
    "printf": "C library", "NULL": "C library", "size_t": "C library", "kg_cos": "generated",
    "kg_sincos": "generated", "numpy": "generated", "np": "generated", "casadi": "generated",
    "math": "generated", "casadi_sq": "generated", "q": "argument", "qd": "argument",
    "qdd": "argument", "tau": "argument", "q_ref": "argument", "qd_ref": "argument",
    "qdd_ref": "argument", "gains": "argument", "p": "argument", "out": "argument",
    "x": "argument", "u": "argument", "dt": "argument", "q1": "joint symbol",
    "s_q2": "joint symbol", "c_q3": "joint symbol", "qdd_ref4": "joint symbol",
    "gain_k1": "joint symbol", "print": "Python builtin", "len": "Python builtin",
    "pi": "expression language", "sqrt": "expression language",
}


@pytest.mark.parametrize("name", sorted(CLASHES))
def test_parameter_name_clashing_with_generated_code(tmp_path, name):
    doc = base_document()
    doc["parameters"][name] = 1.0
    message = expect(write_toml(tmp_path, doc), f"parameters.{name}", f"'{name}' is reserved",
                     "rename the parameter")
    assert CLASHES[name] in message


@pytest.mark.parametrize("name, key", [
    ("a-b", "parameters['a-b']"), ("1abc", "parameters['1abc']"), ("é", "parameters['é']"),
    ("_r1", "parameters['_r1']"), ("m" * 65, "parameters['mmmm"),
    ("a\u0000b", "parameters['a\\x00b']"), ("a\nb", "parameters['a\\nb']"),
])
def test_parameter_name_that_is_not_an_identifier(tmp_path, name, key):
    doc = base_document()
    doc["parameters"][name] = 1.0
    path = write_toml(tmp_path, doc)
    message = message_of(path)
    assert message.startswith(f"{path}: {key}"), message
    assert "is not an identifier" in message


@pytest.mark.parametrize("where, name", [
    ("joint", "for"), ("joint", "pow"), ("joint", "q"), ("link", "int"), ("link", "numpy"),
    ("link", "NAN"),
])
def test_joint_and_link_names_clashing(tmp_path, where, name):
    doc = base_document()
    target = doc["joints"][1] if where == "joint" else doc["joints"][1]["link"]
    target["name"] = name
    key = "joints[1].name" if where == "joint" else "joints[1].link.name"
    expect(write_toml(tmp_path, doc), key, f"'{name}' is reserved", f"rename the {where}")


@pytest.mark.parametrize("name, problem", [
    ("numpy", "is reserved"), ("for", "is reserved"), ("q", "is reserved"),
    ("Arm", "not a valid robot name"), ("arm-2", "not a valid robot name"),
    ("a" * 65, "not a valid robot name"), ("arm\u202e", "not a valid robot name"),
])
def test_robot_name(tmp_path, name, problem):
    doc = base_document()
    doc["name"] = name
    expect(write_toml(tmp_path, doc), "name", problem)


def test_dh_names_are_checked_too(tmp_path):
    text = (ROOT / "codegen" / "robots" / "puma560_dh.toml").read_text(encoding="utf-8")
    path = write(tmp_path, text.replace('name = "joint2"', 'name = "restrict"', 1), "dh.toml")
    expect(path, "joints[1].name", "'restrict' is reserved", "C keyword")


@pytest.mark.parametrize("robot, problem", [
    ("for", "is reserved"), ("numpy", "is reserved"), ("2dof", "not a valid robot name"),
])
def test_urdf_robot_name_clash_suggests_name_option(tmp_path, robot, problem):
    path = write(tmp_path, urdf(robot=robot))
    expect(path, f"robot name '{robot}'", problem, "--name NAME")
    assert load_robot(path, name="arm").name == "arm"
    expect(path, "name", "is reserved", name="casadi")


# --------------------------------------------------------------------------- text fields
@pytest.mark.parametrize("text, code", [
    ("a\x00b", "U+0000"), ("a\x1b[31mred", "U+001B"), ("line\rfeed", "U+000D"),
    ("a\u2028b", "U+2028"), ("abc\u202edcba", "U+202E"), ("x\x7f", "U+007F"),
])
def test_description_with_control_characters(tmp_path, text, code):
    doc = base_document()
    doc["description"] = text
    expect(write_toml(tmp_path, doc), "description", code, "remove it")


@pytest.mark.parametrize("key, value, problem", [
    ("description", "x" * 5000, "at most 4096"),
    ("description", 12, "expected a string"),
    ("parameters.m1.doc", "mass\x00", "U+0000"),
    ("parameters.m1.unit", "kg\n", "U+000A"),
    ("parameters.m1.unit", "k" * 65, "at most 64"),
])
def test_text_fields(tmp_path, key, value, problem):
    doc = base_document()
    if key == "description":
        doc["description"] = value
    else:
        doc["parameters"]["m1"][key.rsplit(".", 1)[1]] = value
    expect(write_toml(tmp_path, doc), key, problem)


def test_text_with_newlines_tabs_and_quotes_loads(tmp_path):
    doc = base_document()
    doc["description"] = 'two lines\n\tand """quotes""" and */ and ünïcödé'
    assert load_robot(write_toml(tmp_path, doc)).description == doc["description"]


@pytest.mark.parametrize("what, robot, link, joint, key, code", [
    ("link NEL", "arm", "a&#x85;b", "j1", "link #2 name", "U+0085"),
    ("link newline", "arm", "a&#10;b", "j1", "link #2 name", "U+000A"),
    ("joint tab", "arm", "a", "j&#9;1", "joint #1 name", "U+0009"),
    ("joint bidi", "arm", "a", "j&#x202E;1", "joint #1 name", "U+202E"),
    ("robot C1 control", "arm&#x9b;", "a", "j1", "robot name", "U+009B"),
    ("robot long", "r" * 300, "a", "j1", "robot name", "at most 256"),
])
def test_urdf_names_are_text_without_control_characters(tmp_path, what, robot, link, joint,
                                                         key, code):
    expect(write(tmp_path, urdf(robot=robot, link=link, joint=joint)), key, code)


def test_urdf_nul_reference_is_invalid_xml(tmp_path):
    expect(write(tmp_path, urdf(link="a&#0;b")), "invalid XML", "invalid character")


# --------------------------------------------------------------------------- class 5: numbers
@pytest.mark.parametrize("key, value, problem", [
    ("joints[0].link.mass", "1e308*10", "overflows a double"),
    ("joints[0].link.mass", 1e7, "out of range for a mass"),
    ("joints[0].link.mass", "1e-300*1e-300", "must be positive"),
    ("joints[0].link.com[0]", "1e308*10", "overflows a double"),
    ("joints[0].link.com[0]", 1e5, "out of range for a length"),
    ("joints[1].link.inertia[0][0]", "1e308*10", "overflows a double"),
    ("joints[1].link.inertia[0][0]", 1e10, "out of range for an inertia"),
    ("gravity[2]", "-1e308*10", "overflows a double"),
    ("gravity[2]", -1e5, "out of range for a gravity"),
    ("tool.position[0]", "l1*1e300", "out of range for a length"),
    ("joints[0].point[1]", "1e200*1e200", "overflows a double"),
    ("joints[0].limits[1]", 1e300, "out of range for a limit"),
    ("joints[0].axis[0]", "1e308*10", "overflows a double"),
])
def test_evaluated_numbers_are_finite_and_in_range(tmp_path, key, value, problem):
    doc = base_document()
    node, parts = doc, key.replace("]", "").replace("[", ".").split(".")
    for part in parts[:-1]:
        node = node[int(part)] if part.isdigit() else node[part]
    last = parts[-1]
    node[int(last) if last.isdigit() else last] = value
    # an evaluated inertia is checked as a matrix; a number refused when it is parsed is
    # named by its entry
    matrix = "inertia" in key and problem != "overflows a double"
    expect(write_toml(tmp_path, doc), key.split("[0][0]")[0] if matrix else key, problem)


def test_parameter_value_out_of_range(tmp_path):
    doc = base_document()
    doc["parameters"]["m2"] = 1e300
    expect(write_toml(tmp_path, doc), "parameters.m2.value", "out of range for a parameter")


@pytest.mark.parametrize("row_key, value, problem", [
    ("a", "1e308*10", "overflows a double"), ("d", 1e6, "out of range for a length"),
    ("alpha", "1e308*10", "overflows a double"), ("theta", 1e9, "out of range for an angle"),
])
def test_dh_values_are_finite_and_in_range(tmp_path, row_key, value, problem):
    text = (ROOT / "codegen" / "robots" / "puma560_dh.toml").read_text(encoding="utf-8")
    marker = 'name = "joint2"'
    assert marker in text
    line = f'{row_key} = {json.dumps(value)}'
    text = text.replace(marker, f"{marker}\n{line}", 1)
    if row_key != "theta":  # drop the row's own entry for that key, written after the name
        head, tail = text.split(line + "\n", 1)
        lines = tail.split("\n")
        index = next(i for i, x in enumerate(lines) if x.split("=")[0].strip() == row_key)
        del lines[index]
        text = head + line + "\n" + "\n".join(lines)
    expect(write(tmp_path, text, "dh.toml"), f"joints[1].{row_key}", problem)


@pytest.mark.parametrize("change, key, problem", [
    (('mass value="1"', 'mass value="1e308"'), "link 'a' <inertial> <mass> value",
     "out of range"),
    (('mass value="1"', 'mass value="nan"'), "link 'a' <inertial> <mass>", "finite"),
    (('ixx="1"', 'ixx="1e300"'), "link 'a' <inertial> <inertia> ixx", "out of range"),
    (('ixx="1"', 'ixx="inf"'), "link 'a' <inertial> <inertia>", "finite"),
])
def test_urdf_numbers_are_finite_and_in_range(tmp_path, change, key, problem):
    expect(write(tmp_path, urdf().replace(*change)), key, problem)


@pytest.mark.parametrize("origin, key", [
    ('<origin xyz="1e300 0 0"/>', "joint 'j1' <origin> xyz"),
    ('<origin rpy="0 1e300 0"/>', "joint 'j1' <origin> rpy"),
])
def test_urdf_origins_in_range(tmp_path, origin, key):
    expect(write(tmp_path, urdf(origin=origin)), key, "out of range")


# --------------------------------------------------------------------------- class 6: expressions
def balanced_sum(depth: int) -> str:
    """``(g+g)`` nested ``depth`` times as a balanced tree: many terms, shallow."""
    return "g" if depth == 0 else f"({balanced_sum(depth - 1)}+{balanced_sum(depth - 1)})"


@pytest.mark.parametrize("text, problem", [
    ("9**9**9**9", "exceeds 64"),
    ("2**100000000", "exceeds 64"),
    ("((2**64)**64)**64", "overflows a double"),
    ("(10.0**60)**6", "overflows a double"),
    ("m1**l1", "must be a number"),
    ("-" * 100_000 + "1", "characters long"),
    ("+".join(["1"] * 350_000), "characters long"),
    ("(" * 10_000 + "1" + ")" * 10_000, "characters long"),
    ("-" * 500 + "1", "nested more than"),
    (balanced_sum(7), "more than 400 syntax nodes"),
    ("9" * 999, "overflows a double"),
    ("(1/0)**2", "does not evaluate to a real number"),
    ("2**(0*(1/0))", "is not finite"),
    ("(" * 300 + "1" + ")" * 300, "cannot parse"),
    ("1/0", "does not evaluate to a real number"),
    ("sqrt(-1)", "does not evaluate to a real number"),
    ("1e999", "finite"),
])
def test_expression_resources_are_bounded(tmp_path, text, problem):
    message = expect(write_toml(tmp_path, with_mass(text)), "joints[0].link.mass", problem)
    assert len(message) < len(str(tmp_path)) + 250  # a short excerpt, not the input


# --------------------------------------------------------------------------- class 4: files
def test_directory_binary_and_non_utf8_files(tmp_path):
    (tmp_path / "arm.toml").mkdir()
    expect(tmp_path / "arm.toml", None, "is a directory")
    (tmp_path / "arm.urdf").mkdir()
    expect(tmp_path / "arm.urdf", None, "is a directory")
    (tmp_path / "folder").mkdir()
    expect(tmp_path / "folder", None, "is a directory")
    expect(write(tmp_path, b"\x7fELF\x02\x01\x00\x00" * 64, "bin.toml"), None, "binary file")
    expect(write(tmp_path, b"\x7fELF\x02\x01\x00\x00" * 64, "bin.urdf"), "invalid XML")
    latin = dumps(base_document()).replace("two-joint", "deux articulations é")
    expect(write(tmp_path, latin.encode("latin-1"), "latin.toml"), None, "is not UTF-8",
           "save it as UTF-8")
    expect(tmp_path / "absent.toml", None, "file not found")
    expect(write(tmp_path, "x" * (2 << 20), "big.toml"), None, "at most 1048576 bytes")
    expect(write(tmp_path, "name = [[[", "bad.toml"), None, "invalid TOML")


def test_latin1_urdf_decodes_by_its_declaration(tmp_path):
    declared = urdf(link="bras_é", declaration='<?xml version="1.0" encoding="ISO-8859-1"?>')
    robot = load_robot(write(tmp_path, declared.encode("latin-1")))
    assert robot.joints[0].link.name == "bras_é"
    undeclared = write(tmp_path, urdf(link="bras_é").encode("latin-1"), "undeclared.urdf")
    expect(undeclared, "invalid XML", "XML declaration name its encoding")
    utf16 = urdf(declaration='<?xml version="1.0" encoding="UTF-16"?>').encode("utf-16")
    assert load_robot(write(tmp_path, utf16, "utf16.urdf")).dof == 1


def test_urdf_with_entities_is_refused(tmp_path):
    text = '<!DOCTYPE r [<!ENTITY a "aaaaaaaaaa">]>' + urdf(link="&a;")
    expect(write(tmp_path, text), "invalid XML", "DTD or entity")


def test_huge_urdf_fails_fast_naming_few_links(tmp_path):
    links = "".join(f'<link name="l{i}"/>' for i in range(878_000))
    expect(write(tmp_path, f'<robot name="big">{links}</robot>'), "robot", "more than 2000")
    islands = "".join(f'<link name="island{i}"/>' for i in range(900))
    message = expect(write(tmp_path, urdf(extra=islands), "islands.urdf"), "robot",
                     "several root links", "(901 in all)")
    assert message.count("island") == 5
    expect(write(tmp_path, "x" * (33 << 20), "huge.urdf"), None, "at most 33554432 bytes")


def test_long_lists_in_urdf_errors_are_cut(tmp_path):
    joints = "".join(f'<link name="c{i}">{INERTIAL}</link><joint name="k{i}" type="revolute">'
                     f'<parent link="a"/><child link="c{i}"/></joint>' for i in range(40))
    path = write(tmp_path, urdf(extra=joints))
    assert load_robot(path).parents == (-1, *[0] * 40)   # 40 leaves: the tree is kept
    message = expect(path, "tip 'nowhere'", "(42 in all)", tip="nowhere")
    assert message.count(", ") < 10


# --------------------------------------------------------------------------- the CLI
def test_cli_reports_bad_descriptions_in_one_line(tmp_path):
    runner = CliRunner()
    doc = base_document()
    doc["parameters"]["pow"] = 1.0
    cases = [write_toml(tmp_path, doc), write(tmp_path, b"\x00\x01", "bin.toml"),
             write_toml(tmp_path, with_mass("9**9**9**9"), "slow.toml")]
    (tmp_path / "dir.toml").mkdir()
    cases.append(tmp_path / "dir.toml")
    for path in cases:
        result = runner.invoke(main, ["derive", str(path)])
        assert result.exit_code == 1 and isinstance(result.exception, SystemExit), result.output
        lines = result.output.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"Error: {path}: "), result.output
    latin = write(tmp_path, urdf(link="é").encode("latin-1"), "latin.urdf")
    result = runner.invoke(main, ["generate", "--urdf", str(latin), "--out", str(tmp_path)])
    assert result.exit_code != 0 and "Traceback" not in result.output
    assert "invalid XML" in result.output


def test_cli_subprocess_prints_no_traceback(tmp_path):
    path = write_toml(tmp_path, with_mass("-" * 100_000 + "1"))
    run = subprocess.run([sys.executable, "-m", "codegen.cli", "derive", str(path)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 1
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert "joints[0].link.mass" in run.stderr and "characters long" in run.stderr


# --------------------------------------------------------------------------- fuzzing
TEXT = st.text(st.characters(exclude_categories=("Cs",)), max_size=30)
NAMES = st.one_of(TEXT, st.from_regex(r"[A-Za-z][A-Za-z0-9_]{0,8}", fullmatch=True),
                  st.sampled_from(sorted(CLASHES)))


def valid_names(robot) -> None:
    for name in [robot.name, *(p.name for p in robot.parameters),
                 *(j.name for j in robot.joints), *(link.name for link in robot.links)]:
        assert IDENTIFIER.match(name) and clash(name) is None, name


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(robot=NAMES, param=NAMES, joint=NAMES, link=NAMES, description=TEXT, doc=TEXT,
       unit=TEXT)
def test_fuzz_toml_names_and_text(tmp_path_factory, robot, param, joint, link, description,
                                  doc, unit):
    document = copy.deepcopy(base_document())
    document["name"] = robot.lower()
    document["description"] = description
    document["parameters"][param] = {"value": 1.0, "doc": doc, "unit": unit}
    document["joints"][0]["name"] = joint
    document["joints"][0]["link"]["name"] = link
    path = tmp_path_factory.mktemp("fuzz") / "arm.toml"
    path.write_text(dumps(document), encoding="utf-8")
    try:
        loaded = load_robot(path)
    except RobotSpecError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{path}: ")
        return
    valid_names(loaded)


def xml_attribute(text: str) -> str:
    """``text`` as an XML attribute value: escaped, and characters XML 1.0 cannot carry
    written as character references (which the parser then rejects)."""
    out = []
    for char in text:
        code = ord(char)
        if char in "&<>\"" or code < 0x20 or 0xFFFE <= code <= 0xFFFF:
            out.append(f"&#{code};")
        else:
            out.append(char)
    return "".join(out)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(robot=NAMES, joint=NAMES, link=NAMES)
def test_fuzz_urdf_names(tmp_path_factory, robot, joint, link):
    text = urdf(robot=xml_attribute(robot), link=xml_attribute(link or "a"),
                joint=xml_attribute(joint or "j"))
    path = tmp_path_factory.mktemp("fuzz") / "arm.urdf"
    path.write_text(text, encoding="utf-8")
    try:
        loaded = load_robot(path)
    except RobotSpecError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{path}: ")
        return
    assert IDENTIFIER.match(loaded.name) and clash(loaded.name) is None
    assert loaded.joints[0].link.name == (link or "a")


EXPRESSION = st.lists(st.sampled_from(
    ["1", "9", "0", ".5", "e9", "e300", "+", "-", "*", "/", "**", "(", ")", "m1", "l1", "sqrt(",
     "sin(", "cos(", "pi", " "]), max_size=30).map("".join)


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(text=EXPRESSION)
def test_fuzz_expressions(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "arm.toml"
    path.write_text(dumps(with_mass(text)), encoding="utf-8")
    try:
        robot = load_robot(path)
    except RobotSpecError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(f"{path}: ")
        return
    mass = float(robot.numeric().inertias[0][3, 3])
    assert 0 < mass <= 1e6


def test_chains_longer_than_supported_are_refused(tmp_path):
    doc = base_document()
    doc["joints"] = [copy.deepcopy(doc["joints"][0]) for _ in range(201)]
    expect(write_toml(tmp_path, doc), "joints", "201 moving joints", "at most 200")
    links = "".join(f'<link name="c{i}">{INERTIAL}</link><joint name="k{i}" type="revolute">'
                    f'<parent link="{"a" if i == 0 else f"c{i - 1}"}"/><child link="c{i}"/>'
                    f'</joint>' for i in range(200))
    expect(write(tmp_path, urdf(extra=links)), "tip 'c199'", "201 moving joints")


def test_errors_stay_on_one_line_whatever_the_file_name(tmp_path):
    path = write(tmp_path, b"\x00", "evil\nname.toml")
    message = message_of(path)
    assert message.startswith(f"{tmp_path}/evil\\x0aname.toml: is a binary file"), message
    if Path("/dev/null").exists():
        expect(Path("/dev/null"), None, "is not a regular file")


def test_deeply_nested_toml_and_too_many_parameters(tmp_path):
    expect(write(tmp_path, "a = " + "[" * 300_000 + "]" * 300_000, "deep.toml"), None,
           "invalid TOML")
    expect(write(tmp_path, "a = " + "{b = " * 100_000 + "1" + "}" * 100_000, "tables.toml"),
           None, "invalid TOML")
    doc = base_document()
    doc["parameters"].update({f"k{i}": 1.0 for i in range(1000)})
    expect(write_toml(tmp_path, doc), "parameters", "at most 1000")
