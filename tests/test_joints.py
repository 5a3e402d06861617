"""codegen.joints: each joint kind's protocol against independent references, the
registry's names, and that no module outside the package tests a joint's kind by name.

The source check is an AST scan of codegen/, sim/ and templates/ (all but codegen/joints/):
a comparison (``==``, ``!=``, ``in``, ``not in``, a ``match`` case) with a string
constant that is a registered kind's description or URDF name ("revolute",
"continuous", "prismatic", ...) is a kind test by name, and belongs in the kind's
module. Strings elsewhere (a TOML document's ``"type": "revolute"``, a regex over URDF
text, a help text) are data, not tests, and stay allowed; so is URDF's ``"fixed"``,
which is no kind (the URDF loader merges it). tests/ is not scanned: its independent
references (a DH chain's θ or d, the URDF text of a random chain) read a description's
spelling on purpose, so as not to check a kind against itself.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

from codegen import joints
from codegen.joints import KINDS, joint_kind, urdf_kind
from codegen.loaders.poe_toml import robot_from_dict
from codegen.loaders.urdf_xml import MOVING, UNSUPPORTED, URDF_TYPES
from codegen.validation import RobotSpecError

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "codegen" / "joints"
SCANNED = ("codegen", "sim", "templates")
#: Every name a kind is known by.
NAMES = frozenset(n for k in KINDS.values() for n in (k.name, *k.urdf_types))


def _strings(node: ast.AST) -> list[str]:
    """The string constants of a comparison operand (alone or in a literal collection)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return [node.value]
    if isinstance(node, ast.Tuple | ast.List | ast.Set):
        return [s for e in node.elts for s in _strings(e)]
    return []


def kind_tests(source: str) -> list[int]:
    """Lines of ``source`` that compare something with a joint kind's name."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            operands = [node.left, *node.comparators]
        elif isinstance(node, ast.MatchValue):
            operands = [node.value]
        else:
            continue
        if any(s in NAMES for o in operands for s in _strings(o)):
            lines.append(node.lineno)
    return lines


@pytest.mark.parametrize(("snippet", "lines"), [
    ('joint.type == "revolute"', [1]), ('j.type != "prismatic"', [1]),
    ('kind in ("revolute", "prismatic")', [1]), ('"continuous" == t', [1]),
    ('x = [a for a in b if a.type not in {"prismatic"}]', [1]),
    ('match joint.type:\n    case "revolute":\n        pass', [2])])
def test_the_check_finds_a_kind_test_by_name(snippet, lines):
    assert kind_tests(snippet) == lines


@pytest.mark.parametrize("snippet", [
    'doc = {"type": "revolute"}', "ok = joint.kind.trigonometric",
    'keep = \'type="revolute"\' not in block', 'rigid = joint.type == "fixed"'])
def test_the_check_lets_data_and_kind_facts_pass(snippet):
    assert kind_tests(snippet) == []


def test_no_kind_test_by_name_outside_the_joint_package():
    found = {}
    for folder in SCANNED:
        for path in sorted((REPO / folder).rglob("*.py")):
            if PACKAGE in path.parents:
                continue
            lines = kind_tests(path.read_text(encoding="utf-8"))
            if lines:
                found[str(path.relative_to(REPO))] = lines
    assert found == {}, ("ask the joint's kind (codegen.joints) instead of comparing its "
                         f"name: {found}")


# ------------------------------------------------------------------ the protocol
def twist_matrix(xi: np.ndarray) -> np.ndarray:
    """ξ̂ (4×4) of ξ = [ω; v]."""
    w, v = xi[:3], xi[3:]
    out = np.zeros((4, 4))
    out[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
    out[:3, 3] = v
    return out


def geometry(rng: np.random.Generator) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix]:
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    point = rng.uniform(-1, 1, size=3)
    return (sp.ImmutableMatrix([sp.Float(x, 17) for x in axis]),
            sp.ImmutableMatrix([sp.Float(x, 17) for x in point]))


def pose(kind, screw, theta: sp.Expr) -> sp.Matrix:
    """e^{ξ̂θ} of ``kind`` as a 4×4 SymPy matrix of θ."""
    trig = (sp.sin(theta), sp.cos(theta)) if kind.trigonometric else None
    rot, pos = kind.exponential(screw, (theta,), trig)
    return sp.Matrix(sp.BlockMatrix([[rot, pos], [sp.zeros(1, 3), sp.eye(1)]]))


@pytest.mark.parametrize("kind", KINDS.values(), ids=str)
@pytest.mark.parametrize("seed", range(3))
def test_motion_subspace_is_the_exponentials_derivative_at_zero(kind, seed):
    axis, point = geometry(np.random.default_rng(seed))
    screw = kind.motion_subspace(axis, point if kind.has_point else None)
    assert screw.shape == (6, kind.nv) and kind.nq == kind.nv == 1
    theta = sp.Symbol("theta", real=True)
    g = pose(kind, screw, theta)
    assert np.allclose(np.array(g.subs(theta, 0), dtype=float), np.eye(4), atol=1e-15)
    derivative = np.array(g.diff(theta).subs(theta, 0).evalf(17), dtype=float)
    assert np.allclose(derivative, twist_matrix(np.array(screw, dtype=float).ravel()),
                       atol=1e-13)


@pytest.mark.parametrize("kind", KINDS.values(), ids=str)
def test_exponential_is_the_matrix_exponential(kind):
    """Against scipy's expm of ξ̂θ (no formula shared), at several θ."""
    axis, point = geometry(np.random.default_rng(7))
    screw = kind.motion_subspace(axis, point if kind.has_point else None)
    xi = np.array(screw, dtype=float).ravel()
    theta = sp.Symbol("theta", real=True)
    g = pose(kind, screw, theta)
    for value in (-2.5, 0.3, 1.0):
        expected = scipy.linalg.expm(twist_matrix(xi) * value)
        assert np.allclose(np.array(g.subs(theta, value).evalf(17), dtype=float), expected,
                           atol=1e-12)


@pytest.mark.parametrize("kind", KINDS.values(), ids=str)
def test_description_geometry_gives_back_the_screw(kind):
    axis, point = geometry(np.random.default_rng(3))
    screw = np.array(kind.motion_subspace(axis, point if kind.has_point else None),
                     dtype=float).ravel()
    keys = kind.description_geometry(screw)
    assert set(keys) == ({"axis", "point"} if kind.has_point else {"axis"})
    again = kind.motion_subspace(sp.ImmutableMatrix(keys["axis"]),
                                 sp.ImmutableMatrix(keys["point"]) if kind.has_point else None)
    assert np.allclose(np.array(again, dtype=float).ravel(), screw, atol=1e-14)


# ------------------------------------------------------------------ names
def test_names_round_trip_through_the_registry():
    assert list(KINDS) == ["revolute", "prismatic"]   # the order error messages list
    for kind in KINDS.values():
        assert joint_kind(kind.name) is kind and repr(kind) == f"<joint kind {kind.name}>"
        assert set(kind.urdf_limited) <= set(kind.urdf_types)
        for urdf_type in kind.urdf_types:
            assert urdf_kind(urdf_type) is kind
    urdf = [t for kind in KINDS.values() for t in kind.urdf_types]
    assert len(urdf) == len(set(urdf)) and tuple(urdf) == joints.urdf_types() == MOVING
    assert set(MOVING) | set(UNSUPPORTED) | {"fixed"} == set(URDF_TYPES)
    assert not set(MOVING) & set(UNSUPPORTED)


def document(kind_name: str, point: bool) -> dict:
    joint = {"name": "j1", "type": kind_name, "axis": [0, 0, 1],
             "link": {"name": "l1", "mass": 1.0, "com": [0.1, 0, 0],
                      "inertia": [[0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}}
    if point:
        joint["point"] = [0.5, 0, 0]
    return {"name": "one", "gravity": [0, 0, -9.81], "joints": [joint]}


@pytest.mark.parametrize("kind", KINDS.values(), ids=str)
def test_a_description_names_its_kind(kind):
    robot = robot_from_dict(document(kind.name, kind.has_point))
    joint = robot.joints[0]
    assert joint.type == kind.name and joint.kind is kind
    assert joint.screw == kind.motion_subspace(joint.axis, joint.point)
    with pytest.raises(RobotSpecError, match=r"joints\[0\]\.point"):
        robot_from_dict(document(kind.name, not kind.has_point))
