"""Load a :class:`codegen.robot.Robot` from a TOML file, with validation.

Every error is a :class:`RobotSpecError` whose message names the file, the key
(``joints[1].link.inertia``) and what to change. The format is documented in the
README; the shipped robots in ``codegen/robots/`` are examples.
Physical checks (unit axes, proper rotations, positive mass, symmetric positive
definite inertia obeying the triangle inequality) are made at the parameters'
default values.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from codegen.expressions import ExpressionError, parse
from codegen.robot import Joint, Link, Matrix, Parameter, Robot

TOLERANCE = 1e-9
_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_ROBOT_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
# Names the derivation uses for its own symbols, or the expression language's words.
_RESERVED = re.compile(
    r"((q|qd|qdd|tau|s_q|c_q|q_ref|qd_ref|qdd_ref)\d+|gain_\w+|pi|sqrt|sin|cos|p|out|gains)\Z")


class RobotSpecError(ValueError):
    """A robot description is invalid; the message names the file and the key."""


def shipped_robots() -> list[str]:
    """Names of the robots shipped in ``codegen/robots/``: its TOML files (POE or DH)
    and the URDF robots of :data:`codegen.urdf.SHIPPED_URDF`."""
    from codegen.urdf import SHIPPED_URDF

    folder = resources.files("codegen") / "robots"
    names = (p.name for p in folder.iterdir())
    tomls = [n.removesuffix(".toml") for n in names if n.endswith(".toml")]
    return sorted({*tomls, *SHIPPED_URDF})


def shipped_path(name: str) -> Path:
    """Path of a shipped robot's description file (TOML, or URDF for ``ur5``, ``panda``)."""
    from codegen.urdf import SHIPPED_URDF, shipped_urdf_path

    if name in SHIPPED_URDF:
        return shipped_urdf_path(name)
    path = Path(str(resources.files("codegen") / "robots" / f"{name}.toml"))
    if not path.is_file():
        raise RobotSpecError(f"no shipped robot {name!r}; shipped: {', '.join(shipped_robots())}")
    return path


def read_toml(path: Path) -> dict:
    """The TOML document at ``path``; a missing file or bad TOML is a RobotSpecError."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RobotSpecError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise RobotSpecError(f"{path}: invalid TOML: {exc}") from None


def load_robot(source: str | Path) -> Robot:
    """Load a robot from a TOML (POE or DH, :mod:`codegen.dh`) or URDF
    (:mod:`codegen.urdf`) path, or a shipped robot by name (e.g. ``"planar2"``, ``"ur5"``)."""
    from codegen import dh, urdf

    path = Path(source)
    if not path.suffix and not path.exists():
        if str(source) in urdf.SHIPPED_URDF:
            return urdf.load_shipped_urdf(str(source))
        path = shipped_path(str(source))
    if path.suffix.lower() == ".urdf":  # a shipped URDF file keeps its tip and locked joints
        return urdf.load_urdf(path, **urdf.shipped_options(path))
    data = read_toml(path)
    if dh.is_dh(data):
        return dh.robot_from_dh_dict(data, str(path))
    return _Loader(str(path)).robot(data)


def robot_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> Robot:
    """Build a robot from an already parsed TOML document (used by tests and importers)."""
    return _Loader(source).robot(data)


class _Loader:
    """Walks one document, keeping the file name and key path for error messages."""

    def __init__(self, source: str):
        self.source = source
        self.symbols: dict[str, sp.Symbol] = {}
        self.values: dict[sp.Symbol, float] = {}

    def error(self, key: str, message: str) -> RobotSpecError:
        return RobotSpecError(f"{self.source}: {key}: {message}")

    def table(self, data: Any, key: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(data, Mapping):
            raise self.error(key, f"expected a table, got {type(data).__name__}")
        missing = sorted(required - data.keys())
        if missing:
            raise self.error(
                f"{key}.{missing[0]}" if key else missing[0],
                f"missing required key(s) {', '.join(missing)}; add it",
            )
        unknown = sorted(data.keys() - required - optional)
        if unknown:
            allowed = ", ".join(sorted(required | optional))
            raise self.error(
                f"{key}.{unknown[0]}" if key else unknown[0],
                f"unknown key; allowed keys here: {allowed}",
            )
        return dict(data)

    def robot(self, data: Any) -> Robot:
        doc = self.table(
            data, "", {"name", "gravity", "joints"}, {"description", "parameters", "tool"}
        )
        name = doc["name"]
        if not isinstance(name, str) or not _ROBOT_NAME.match(name):
            raise self.error("name", f"{name!r} is not a valid robot name; use [a-z][a-z0-9_]*")
        parameters = self.parameters(doc.get("parameters", {}))
        joints_data = doc["joints"]
        if not isinstance(joints_data, list) or not joints_data:
            raise self.error("joints", "expected a non-empty array of [[joints]] tables")
        joints = tuple(self.joint(j, f"joints[{i}]") for i, j in enumerate(joints_data))
        for kind, names in (
            ("joint", [j.name for j in joints]),
            ("link", [j.link.name for j in joints]),
        ):
            seen: set[str] = set()
            for i, n in enumerate(names):
                if n in seen:
                    where = f"joints[{i}].name" if kind == "joint" else f"joints[{i}].link.name"
                    raise self.error(where, f"duplicate {kind} name {n!r}; names must be unique")
                seen.add(n)
        tool = self.tool(doc["tool"]) if "tool" in doc else None
        return Robot(
            name=name,
            joints=joints,
            gravity=self.vector(doc["gravity"], "gravity", 3),
            parameters=parameters,
            tool=tool,
            description=str(doc.get("description", "")),
            source=self.source,
        )

    def parameters(self, data: Any) -> tuple[Parameter, ...]:
        if not isinstance(data, Mapping):
            raise self.error("parameters", "expected a table of name = { value = ... }")
        params = []
        for name, entry in data.items():
            key = f"parameters.{name}"
            if not _IDENTIFIER.match(name) or _RESERVED.match(name):
                raise self.error(key, f"{name!r} is reserved or not an identifier; rename it")
            if isinstance(entry, (int, float)) and not isinstance(entry, bool):
                entry = {"value": entry}
            spec = self.table(entry, key, {"value"}, {"runtime", "unit", "doc"})
            value = spec["value"]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self.error(f"{key}.value", f"expected a number, got {value!r}")
            if not np.isfinite(value):
                raise self.error(f"{key}.value", f"expected a finite number, got {value}")
            runtime = spec.get("runtime", False)
            if not isinstance(runtime, bool):
                raise self.error(f"{key}.runtime", f"expected true or false, got {runtime!r}")
            param = Parameter(
                name, float(value), runtime, str(spec.get("unit", "")), str(spec.get("doc", ""))
            )
            self.symbols[name] = param.symbol
            self.values[param.symbol] = sp.Float(param.value, 17)
            params.append(param)
        return tuple(params)

    def expr(self, value: Any, key: str) -> sp.Expr:
        try:
            return parse(value, self.symbols)
        except ExpressionError as exc:
            raise self.error(key, str(exc)) from None

    def evaluate(self, expr: sp.Expr | Matrix, key: str) -> np.ndarray:
        try:
            return np.array(sp.sympify(expr).xreplace(self.values).evalf(), dtype=float)
        except TypeError:
            raise self.error(key, "does not evaluate to a real number") from None

    def vector(self, value: Any, key: str, size: int) -> Matrix:
        if not isinstance(value, list) or len(value) != size:
            shape = f"a list of {len(value)}" if isinstance(value, list) else type(value).__name__
            raise self.error(key, f"expected a list of {size} values, got {shape}")
        vec = Matrix([self.expr(v, f"{key}[{i}]") for i, v in enumerate(value)])
        if not np.all(np.isfinite(self.evaluate(vec, key))):
            raise self.error(key, "is not finite at the default parameter values")
        return vec

    def matrix(self, value: Any, key: str) -> Matrix:
        if not (
            isinstance(value, list)
            and len(value) == 3
            and all(isinstance(row, list) and len(row) == 3 for row in value)
        ):
            raise self.error(key, "expected a 3x3 matrix written as three rows of three values")
        return Matrix(
            [[self.expr(v, f"{key}[{i}][{j}]") for j, v in enumerate(row)]
             for i, row in enumerate(value)]
        )

    def unit_vector(self, value: Any, key: str) -> Matrix:
        vec = self.vector(value, key, 3)
        norm = float(np.linalg.norm(self.evaluate(vec, key).ravel()))
        if abs(norm - 1.0) > TOLERANCE:
            raise self.error(key, f"must be a unit vector, its norm is {norm:.6g}; normalize it")
        return vec

    def rotation(self, value: Any, key: str) -> Matrix:
        rot = self.matrix(value, key)
        r = self.evaluate(rot, key)
        if np.abs(r.T @ r - np.eye(3)).max() > TOLERANCE:
            raise self.error(key, "is not orthonormal (RᵀR ≠ 1); give a proper rotation matrix")
        if np.linalg.det(r) < 0:
            raise self.error(key, "has determinant -1 (a reflection); give a proper rotation")
        return rot

    def joint(self, data: Any, key: str) -> Joint:
        spec = self.table(data, key, {"name", "type", "axis", "link"}, {"point", "limits"})
        name = spec["name"]
        if not isinstance(name, str) or not _IDENTIFIER.match(name):
            raise self.error(f"{key}.name", f"{name!r} is not an identifier")
        kind = spec["type"]
        if kind not in ("revolute", "prismatic"):
            raise self.error(f"{key}.type", f"{kind!r} is not 'revolute' or 'prismatic'")
        axis = self.unit_vector(spec["axis"], f"{key}.axis")
        if kind == "revolute":
            if "point" not in spec:
                raise self.error(f"{key}.point", "missing key point (a point on the revolute axis)")
            point = self.vector(spec["point"], f"{key}.point", 3)
        else:
            if "point" in spec:
                raise self.error(f"{key}.point", "a prismatic joint has no point; remove it")
            point = None
        limits = spec.get("limits")
        if limits is not None:
            if not isinstance(limits, list) or len(limits) != 2:
                raise self.error(f"{key}.limits", "expected [lower, upper]")
            limits = tuple(
                float(self.evaluate(self.expr(v, f"{key}.limits[{i}]"), f"{key}.limits"))
                for i, v in enumerate(limits)
            )
            if not limits[0] < limits[1]:
                raise self.error(f"{key}.limits", f"lower {limits[0]:g} is not below upper")
        return Joint(name, kind, axis, point, self.link(spec["link"], f"{key}.link"), limits)

    def link(self, data: Any, key: str) -> Link:
        spec = self.table(data, key, {"name", "mass", "com", "inertia"}, {"rotation"})
        name = spec["name"]
        if not isinstance(name, str) or not _IDENTIFIER.match(name):
            raise self.error(f"{key}.name", f"{name!r} is not an identifier")
        mass = self.expr(spec["mass"], f"{key}.mass")
        m = float(self.evaluate(mass, f"{key}.mass"))
        if not m > 0:
            raise self.error(f"{key}.mass", f"must be positive, got {m:g}")
        rotation = (
            self.rotation(spec["rotation"], f"{key}.rotation")
            if "rotation" in spec
            else Matrix(sp.eye(3))
        )
        inertia = self.matrix(spec["inertia"], f"{key}.inertia")
        self.check_inertia(self.evaluate(inertia, f"{key}.inertia"), f"{key}.inertia")
        return Link(name, mass, self.vector(spec["com"], f"{key}.com", 3), rotation, inertia)

    def check_inertia(self, inertia: np.ndarray, key: str) -> None:
        scale = max(np.abs(inertia).max(), 1e-300)
        if np.abs(inertia - inertia.T).max() > TOLERANCE * scale:
            raise self.error(key, "is not symmetric; make [i][j] equal [j][i]")
        moments = np.linalg.eigvalsh(inertia)
        if moments[0] <= 0:
            raise self.error(
                key, f"is not positive definite (principal moments {np.round(moments, 9)})"
            )
        a, b, c = moments
        if c > a + b + TOLERANCE * scale:
            raise self.error(
                key,
                f"violates the triangle inequality: principal moment {c:.6g} exceeds "
                f"the sum of the others {a + b:.6g}; no rigid body has this inertia",
            )

    def tool(self, data: Any) -> Matrix:
        spec = self.table(data, "tool", {"position"}, {"rotation"})
        position = self.vector(spec["position"], "tool.position", 3)
        rotation = (
            self.rotation(spec["rotation"], "tool.rotation")
            if "rotation" in spec
            else Matrix(sp.eye(3))
        )
        return Matrix(sp.BlockMatrix([[rotation, position], [sp.zeros(1, 3), sp.eye(1)]]))
