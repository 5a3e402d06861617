"""Walking a TOML robot document (POE or DH) with the key path kept for error messages.

The part both TOML formats share: reading the file, tables with their allowed keys,
the ``[parameters]`` table, expressions evaluated at the parameters' defaults and
checked by :mod:`codegen.validation`, vectors, rotations, joint headers, limits, links,
the tool and the optional ``[base]`` table (a floating base's link).
:mod:`codegen.loaders.poe_toml` and :mod:`codegen.loaders.dh` build on :class:`Document`;
it is not a format of its own.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import sympy as sp

from codegen import validation as v
from codegen.expressions import ExpressionError, parse
from codegen.joints import JointKind, joint_kind, kind_names
from codegen.robot import JointFriction, Link, Matrix, Parameter

#: The optional drive keys of a joint table, in every TOML format.
JOINT_TERM_KEYS = frozenset({"friction", "armature", "rotor_inertia", "gear_ratio",
                             "velocity_limit", "acceleration_limit"})
#: The values of the optional ``[base]`` table's ``type``: a base fixed to the world
#: (the default) or a floating one (Pinocchio's free-flyer, :attr:`Robot.base`).
BASE_TYPES = ("fixed", "floating")
#: The joint keys of velocity and acceleration bounds (rad/s, rad/s²; m/s, m/s²).
RATE_LIMIT_KEYS = {"velocity_limit": "velocity", "acceleration_limit": "acceleration"}


def read_toml(path: Path) -> dict:
    """The TOML document at ``path``; file-level problems and bad TOML are RobotSpecErrors."""
    text = v.decode_text(str(path), v.read_bytes(path, "toml"), "toml")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise v.error(str(path), None, f"invalid TOML: {str(exc).splitlines()[0]}") from None
    except (RecursionError, MemoryError):
        raise v.error(str(path), None, "invalid TOML: nested too deeply") from None


def join(key: str, name: str) -> str:
    """The key of ``name`` inside the table at ``key`` (``""`` is the document)."""
    part = v.key_part(name)
    return part.removeprefix(".") if not key else key + part


class Document:
    """One document being loaded: its source, parameter symbols and default values."""

    def __init__(self, source: str):
        self.source = source
        self.symbols: dict[str, sp.Symbol] = {}
        self.values: dict[sp.Symbol, sp.Float] = {}

    def error(self, key: str, message: str) -> v.RobotSpecError:
        return v.error(self.source, key, message)

    def table(self, data: Any, key: str, required: set[str], optional: set[str]) -> dict:
        if not isinstance(data, Mapping):
            raise self.error(key or "document", f"expected a table, got {type(data).__name__}")
        missing = sorted(required - data.keys())
        if missing:
            raise self.error(join(key, missing[0]),
                             f"missing required key(s) {', '.join(missing)}; add it")
        unknown = sorted(data.keys() - required - optional)
        if unknown:
            allowed = ", ".join(sorted(required | optional))
            raise self.error(join(key, unknown[0]), f"unknown key; allowed keys here: {allowed}")
        return dict(data)

    # ------------------------------------------------------------------ document level
    def header(self, doc: dict) -> tuple[str, str]:
        """The robot's name and description."""
        name = v.check_robot_name(self.source, "name", doc["name"])
        return name, v.check_text(self.source, "description", doc.get("description", ""))

    def rows(self, data: Any) -> list:
        if not isinstance(data, list) or not data:
            raise self.error("joints", "expected a non-empty array of [[joints]] tables")
        v.check_dof(self.source, "joints", len(data))
        return data

    def parameters(self, data: Any) -> tuple[Parameter, ...]:
        if not isinstance(data, Mapping):
            raise self.error("parameters", "expected a table of name = { value = ... }")
        if len(data) > v.MAX_PARAMETERS:
            raise self.error("parameters", f"{len(data)} parameters; at most "
                                           f"{v.MAX_PARAMETERS} are supported")
        params = []
        for name, entry in data.items():
            key = join("parameters", name)
            v.check_name(self.source, key, name, "parameter")
            if isinstance(entry, (int, float)) and not isinstance(entry, bool):
                entry = {"value": entry}
            spec = self.table(entry, key, {"value"}, {"runtime", "unit", "doc"})
            value = spec["value"]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise self.error(f"{key}.value", f"expected a number, got {v.quote(value)}")
            v.check_number(self.source, f"{key}.value", float(value), "parameter")
            runtime = spec.get("runtime", False)
            if not isinstance(runtime, bool):
                raise self.error(f"{key}.runtime", f"expected true or false, got "
                                                   f"{v.quote(runtime)}")
            unit = v.check_text(self.source, f"{key}.unit", spec.get("unit", ""),
                                limit=v.MAX_UNIT, multiline=False)
            doc = v.check_text(self.source, f"{key}.doc", spec.get("doc", ""))
            param = Parameter(name, float(value), runtime, unit, doc)
            self.symbols[name] = param.symbol
            self.values[param.symbol] = sp.Float(param.value, 17)
            params.append(param)
        return tuple(params)

    # ------------------------------------------------------------------ values
    def expr(self, value: Any, key: str) -> sp.Expr:
        try:
            return parse(value, self.symbols)
        except ExpressionError as exc:
            raise self.error(key, str(exc)) from None

    def evaluate(self, expr: sp.Expr | Matrix, key: str, kind: str = "value") -> np.ndarray:
        """``expr`` at the default parameter values, each entry finite and in range."""
        try:
            values = np.array(sp.sympify(expr).xreplace(self.values).evalf(), dtype=float)
        except (TypeError, ValueError, OverflowError, ArithmeticError):
            raise self.error(key, "does not evaluate to a real number") from None
        except (RecursionError, MemoryError):
            raise self.error(key, "is too large to evaluate; simplify it") from None
        return v.check_numbers(self.source, key, values, kind)

    def scalar(self, value: Any, key: str, kind: str) -> tuple[sp.Expr, float]:
        expr = self.expr(value, key)
        return expr, float(self.evaluate(expr, key, kind))

    def vector(self, value: Any, key: str, size: int = 3, kind: str = "length") -> Matrix:
        if not isinstance(value, list) or len(value) != size:
            shape = f"a list of {len(value)}" if isinstance(value, list) else type(value).__name__
            raise self.error(key, f"expected a list of {size} values, got {shape}")
        vec = Matrix([self.expr(x, f"{key}[{i}]") for i, x in enumerate(value)])
        for i in range(size):
            self.evaluate(vec[i], f"{key}[{i}]", kind)
        return vec

    def matrix(self, value: Any, key: str) -> Matrix:
        if not (
            isinstance(value, list)
            and len(value) == 3
            and all(isinstance(row, list) and len(row) == 3 for row in value)
        ):
            raise self.error(key, "expected a 3x3 matrix written as three rows of three values")
        return Matrix([[self.expr(x, f"{key}[{i}][{j}]") for j, x in enumerate(row)]
                       for i, row in enumerate(value)])

    def unit_vector(self, value: Any, key: str) -> Matrix:
        vec = self.vector(value, key, 3, "value")
        v.check_unit_vector(self.source, key, self.evaluate(vec, key))
        return vec

    def rotation(self, value: Any, key: str) -> Matrix:
        rot = self.matrix(value, key)
        v.check_rotation(self.source, key, self.evaluate(rot, key))
        return rot

    def optional_rotation(self, spec: dict, key: str) -> Matrix:
        return self.rotation(spec["rotation"], f"{key}.rotation") if "rotation" in spec \
            else Matrix(sp.eye(3))

    # ------------------------------------------------------------------ joints and links
    def joint_header(self, spec: dict, key: str, seen: set[str]) -> tuple[str, JointKind]:
        """A joint's checked name (unique) and kind (its ``type``)."""
        name = v.check_name(self.source, f"{key}.name", spec["name"], "joint")
        v.check_unique(self.source, f"{key}.name", "joint", name, seen)
        return name, joint_kind(v.check_joint_type(self.source, f"{key}.type", spec["type"],
                                                   kind_names()))

    def limits(self, value: Any, key: str) -> tuple[float, float] | None:
        if value is None:
            return None
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(key, "expected [lower, upper]")
        lower, upper = (self.scalar(x, f"{key}[{i}]", "limit")[1] for i, x in enumerate(value))
        return v.check_limits(self.source, key, lower, upper)

    def friction(self, data: Any, key: str) -> JointFriction | None:
        """``friction = { viscous, coulomb, smooth, offset }`` (each optional, default 0;
        no ``smooth``: sgn(q̇)); None when every coefficient is exactly 0."""
        spec = self.table(data, key, set(), {"viscous", "coulomb", "smooth", "offset"})
        values = {}
        for name, what in (("viscous", "a viscous friction coefficient"),
                           ("coulomb", "a Coulomb friction coefficient")):
            expr, value = self.scalar(spec.get(name, 0), f"{key}.{name}", "friction")
            v.check_nonnegative(self.source, f"{key}.{name}", value, "friction", what)
            values[name] = expr
        values["offset"] = self.scalar(spec.get("offset", 0), f"{key}.offset", "friction")[0]
        smooth = None
        if "smooth" in spec:
            smooth, eps = self.scalar(spec["smooth"], f"{key}.smooth", "velocity")
            v.check_smoothing(self.source, f"{key}.smooth", eps)
        friction = JointFriction(values["viscous"], values["coulomb"], smooth, values["offset"])
        return None if friction.is_zero else friction

    def armature(self, spec: Mapping, key: str) -> sp.Expr:
        """``armature = a`` or ``rotor_inertia = I_m`` with ``gear_ratio = k_r``
        (a = I_m k_r²), not both; 0 when none is given."""
        if "armature" in spec and ("rotor_inertia" in spec or "gear_ratio" in spec):
            other = "rotor_inertia" if "rotor_inertia" in spec else "gear_ratio"
            raise self.error(f"{key}.{other}", "armature is given too; give either armature "
                                               "or rotor_inertia and gear_ratio, not both")
        if "armature" in spec:
            expr, value = self.scalar(spec["armature"], f"{key}.armature", "armature")
            v.check_nonnegative(self.source, f"{key}.armature", value, "armature",
                                "an armature (reflected rotor inertia)")
            return expr
        if ("rotor_inertia" in spec) != ("gear_ratio" in spec):
            given, missing = (("rotor_inertia", "gear_ratio") if "rotor_inertia" in spec
                              else ("gear_ratio", "rotor_inertia"))
            raise self.error(f"{key}.{given}", f"needs {missing} too (armature = "
                                               "rotor_inertia * gear_ratio^2); add it")
        if "rotor_inertia" not in spec:
            return sp.S.Zero
        inertia, value = self.scalar(spec["rotor_inertia"], f"{key}.rotor_inertia",
                                     "rotor inertia")
        v.check_nonnegative(self.source, f"{key}.rotor_inertia", value, "rotor inertia",
                            "a rotor inertia")
        ratio, k = self.scalar(spec["gear_ratio"], f"{key}.gear_ratio", "gear ratio")
        v.check_gear_ratio(self.source, f"{key}.gear_ratio", k)
        armature = value * k**2
        if not armature <= v.LIMITS["armature"]:
            raise self.error(f"{key}.gear_ratio", f"rotor_inertia x gear_ratio^2 = "
                                                  f"{armature:.6g} is out of range for an "
                                                  f"armature (<= {v.LIMITS['armature']:g} "
                                                  "in SI units); check both and their units")
        return inertia * ratio**2

    def joint_terms(self, spec: Mapping, key: str) -> dict:
        """The joint's ``friction``, ``armature``, ``velocity_limit`` and
        ``acceleration_limit`` (keyword arguments of Joint)."""
        friction = self.friction(spec["friction"], f"{key}.friction") \
            if "friction" in spec else None
        terms = {"friction": friction, "armature": self.armature(spec, key)}
        for name, kind in RATE_LIMIT_KEYS.items():   # numbers, not expressions
            value = spec.get(name)
            if value is not None:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise self.error(f"{key}.{name}", f"expected a number > 0, got "
                                                      f"{v.quote(value)}")
                value = v.check_rate_limit(self.source, f"{key}.{name}", float(value), kind)
            terms[name] = value
        return terms

    def link(self, data: Any, key: str, seen: set[str]) -> Link:
        spec = self.table(data, key, {"name", "mass", "com", "inertia"}, {"rotation"})
        name = v.check_name(self.source, f"{key}.name", spec["name"], "link")
        v.check_unique(self.source, f"{key}.name", "link", name, seen)
        mass, m = self.scalar(spec["mass"], f"{key}.mass", "mass")
        v.check_mass(self.source, f"{key}.mass", m)
        rotation = self.optional_rotation(spec, key)
        inertia = self.matrix(spec["inertia"], f"{key}.inertia")
        v.check_inertia(self.source, f"{key}.inertia",
                        self.evaluate(inertia, f"{key}.inertia", "inertia"))
        return Link(name, mass, self.vector(spec["com"], f"{key}.com"), rotation, inertia)

    def base(self, data: Any, seen: set[str]) -> Link | None:
        """The optional ``[base]`` table: ``type = "fixed"`` (the default: None) or
        ``"floating"`` with a ``[base.link]`` table (a joint link's keys, in the base
        frame), the floating base's link (:attr:`codegen.robot.Robot.base`)."""
        spec = self.table(data, "base", set(), {"type", "link"})
        kind = spec.get("type", "fixed")
        if kind not in BASE_TYPES:
            raise self.error("base.type", f"{v.quote(kind)} is not a base type; write "
                                          "type = \"fixed\" (the default) or \"floating\"")
        if kind == "fixed":
            if "link" in spec:
                raise self.error("base.link", "a fixed base has no link (its inertia would not "
                                              "count); write type = \"floating\" in [base], or "
                                              "remove [base.link]")
            return None
        if "link" not in spec:
            raise self.error("base.link", "a floating base needs its link: add a [base.link] "
                                          "table (name, mass, com, inertia, optional rotation, "
                                          "in the base frame)")
        return self.link(spec["link"], "base.link", seen)

    def tool(self, data: Any) -> Matrix:
        """The ``[tool]`` table as a 4×4 pose."""
        spec = self.table(data, "tool", {"position"}, {"rotation"})
        position = self.vector(spec["position"], "tool.position")
        rotation = self.optional_rotation(spec, "tool")
        return Matrix(sp.BlockMatrix([[rotation, position], [sp.zeros(1, 3), sp.eye(1)]]))

    def gravity(self, value: Any) -> Matrix:
        return self.vector(value, "gravity", 3, "gravity")
