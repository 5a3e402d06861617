"""Validation of robot descriptions: the error type and the checks every loader uses.

Every check takes the ``source`` (a file name) and the ``key`` (``joints[1].link.inertia``
in TOML, ``joint 'j2' <axis>`` in URDF) and raises :class:`RobotSpecError` with the one-line
message ``SOURCE: KEY: problem; fix``. Nothing here knows a file format.

Numerical conventions shared by the loaders: unit axes, rotations and inertia symmetry
are checked to :data:`TOLERANCE`; computed entries within :data:`SNAP` of 0 or ±1 are
snapped to them; angles within :data:`ANGLE_TOLERANCE` of a multiple of π/2 are taken as
exact (:func:`cos_sin`). Every evaluated number must be finite and within the bounds of
:data:`LIMITS` (SI units), so that no overflowing or absurd literal reaches generated code.
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from codegen import portable
from codegen.names import IDENTIFIER, clash, module_clash

TOLERANCE = 1e-9
SNAP = 1e-15
ANGLE_TOLERANCE = 1e-9
#: Largest magnitude accepted per kind of quantity (SI units); masses must also be > 0.
LIMITS = {
    "mass": 1e6,          # kg
    "length": 1e4,        # m: positions, points, COMs, DH a and d
    "angle": 1e4,         # rad: DH alpha and theta, URDF rpy
    "limit": 1e4,         # rad or m: joint limits
    "inertia": 1e9,       # kg m^2
    "gravity": 1e4,       # m/s^2
    "parameter": 1e12,    # a parameter's value, whatever it is
    "friction": 1e6,      # N m s/rad, N m (N s/m, N): friction coefficients and offsets
    "velocity": 1e4,      # rad/s or m/s: the smoothing velocity of tanh friction, limits
    "acceleration": 1e6,  # rad/s^2 or m/s^2: acceleration limits
    "armature": 1e3,      # kg m^2 (kg): a rotor inertia reflected through its gearbox
    "rotor inertia": 10.0,  # kg m^2: a motor's rotor
    "gear ratio": 1e4,    # a gearbox's reduction |k_r|
    "value": 1e12,        # anything else
}
MIN_SMOOTHING = 1e-9      # rad/s or m/s: the smallest eps of tanh(qd/eps) friction
MIN_GEAR_RATIO = 1e-3     # the smallest |k_r| (an overdrive of 1000)
MIN_RATE_LIMIT = 1e-6     # rad/s, rad/s^2 (m/s, m/s^2): the smallest velocity/acceleration limit
MAX_PARAMETERS = 1000     # entries of [parameters]
MAX_JOINTS = 200          # moving joints of one robot (chain or tree)
#: Frames on request of one robot ([[frame]] rows and --frame options together): each adds
#: five functions, linear in cost (measured on 2 cores: 0.03 s of generation and 0.28 s
#: of compilation a frame; 256 frames about 80 s in all).
MAX_FRAMES = 256
MAX_NAME = 64             # characters of a name that becomes an identifier
MAX_LABEL = 256           # characters of a name used as text only (URDF joints and links)
MAX_TEXT = 4096           # characters of a description or a parameter's doc
MAX_UNIT = 64
MAX_BYTES = {"toml": 1 << 20, "urdf": 32 << 20}
EXCERPT = 60
# Control characters written as escapes in messages, so that an error is one line.
_ONE_LINE = {c: f"\\x{c:02x}" for c in (*range(32), *range(127, 160))} | {
    0x2028: "\\u2028", 0x2029: "\\u2029"}
# Bidirectional overrides and isolates: they make text read differently from what it is.
_BIDI = frozenset("\u202a\u202b\u202c\u202d\u202e\u2066\u2067\u2068\u2069\u200e\u200f")


class RobotSpecError(ValueError):
    """A robot description is invalid; the message is ``SOURCE: KEY: problem; fix``."""


#: A shorter name for the same type.
SpecError = RobotSpecError


def error(source: str, key: str | None, problem: str) -> RobotSpecError:
    """The error ``SOURCE: KEY: problem`` (``problem`` ends with ``; fix`` where one exists),
    on one line whatever the file name holds."""
    message = f"{source}: {key}: {problem}" if key else f"{source}: {problem}"
    return RobotSpecError(message.translate(_ONE_LINE))


def quote(value: object, limit: int = EXCERPT) -> str:
    """``repr(value)`` on one line, cut to about ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 4] + "...'"


def key_part(name: str) -> str:
    """``name`` as a dotted-key component: ``.name``, or ``['n a m e']`` when not plain."""
    return f".{name}" if IDENTIFIER.match(name) else f"[{quote(name)}]"


# --------------------------------------------------------------------------- names and text
def check_text(source: str, key: str, value: object, *, limit: int = MAX_TEXT,
               multiline: bool = True) -> str:
    """``value`` if it is a string that every generated file can carry: no control
    characters (newline and tab allowed when ``multiline``), no bidirectional overrides,
    at most ``limit`` characters."""
    if not isinstance(value, str):
        raise error(source, key, f"expected a string, got {type(value).__name__}")
    if len(value) > limit:
        raise error(source, key, f"is {len(value)} characters long; shorten it to at most "
                                 f"{limit}")
    allowed = "\n\t" if multiline else ""
    for index, char in enumerate(value):
        category = unicodedata.category(char)
        if (category in ("Cc", "Cs", "Zl", "Zp") and char not in allowed) or char in _BIDI:
            raise error(source, key, f"contains the control character U+{ord(char):04X} at "
                                     f"position {index}; remove it")
    return value


def check_name(source: str, key: str, name: object, kind: str) -> str:
    """A name that becomes an identifier of the generated code (parameter, joint, link):
    an ASCII identifier of at most :data:`MAX_NAME` characters clashing with nothing in
    :mod:`codegen.names`."""
    if not isinstance(name, str) or not IDENTIFIER.match(name):
        raise error(source, key, f"{quote(name)} is not an identifier; use letters, digits "
                                 f"and _, a letter first, at most {MAX_NAME} characters")
    reason = clash(name)
    if reason:
        raise error(source, key, f"{name!r} is reserved: it is {reason}; rename the {kind}")
    return name


def check_robot_name(source: str, key: str, name: object, fix: str = "") -> str:
    """A robot name: ``[a-z][a-z0-9_]*`` (it names the package and prefixes every C
    function), at most :data:`MAX_NAME` characters, clashing with nothing reserved."""
    if not (isinstance(name, str) and IDENTIFIER.match(name) and name[0].islower()
            and name == name.lower()):
        raise error(source, key, f"{quote(name)} is not a valid robot name; "
                                 f"{fix or f'use [a-z][a-z0-9_]*, at most {MAX_NAME} characters'}")
    reason = clash(name) or module_clash(name)
    if reason:
        raise error(source, key, f"{name!r} is reserved: it is {reason}; "
                                 f"{fix or 'rename the robot'}")
    return name


def check_unique(source: str, key: str, kind: str, name: str, seen: set[str]) -> None:
    """Record ``name`` in ``seen``; an error if it is there already."""
    if name in seen:
        raise error(source, key, f"duplicate {kind} name {quote(name)}; names must be unique")
    seen.add(name)


def check_joint_type(source: str, key: str, kind: object, allowed: tuple[str, ...]) -> str:
    """``kind`` if it is one of ``allowed`` (the registered joint kinds' names)."""
    if kind not in allowed:
        names = " or ".join(repr(a) for a in allowed)
        raise error(source, key, f"{quote(kind)} is not {names}")
    return str(kind)


def check_dof(source: str, key: str, count: int) -> None:
    """A robot has at least one and at most :data:`MAX_JOINTS` moving joints."""
    if count < 1:
        raise error(source, key, "no moving joint; a robot needs at least one")
    if count > MAX_JOINTS:
        raise error(source, key, f"{count} moving joints; at most {MAX_JOINTS} are supported, "
                                 "lock or remove some")


def listing(names: Iterable[str], limit: int = 5) -> str:
    """At most ``limit`` names, then how many more: ``a, b, c, ... (12 in all)``."""
    names = list(names)
    shown = ", ".join(quote(n, 40).strip("'") for n in names[:limit])
    return shown if len(names) <= limit else f"{shown}, ... ({len(names)} in all)"


# --------------------------------------------------------------------------- numbers
def check_number(source: str, key: str, value: float, kind: str = "value") -> float:
    """``value`` if finite and of magnitude at most ``LIMITS[kind]``."""
    bound = LIMITS[kind]
    if not math.isfinite(value):
        raise error(source, key, f"is not finite ({value}); give a finite number")
    if abs(value) > bound:
        article = "an" if kind[0] in "aeiou" else "a"
        raise error(source, key, f"{value:.6g} is out of range for {article} {kind} (|x| <= "
                                 f"{bound:g} in SI units); check the value and its unit")
    return float(value)


def check_numbers(source: str, key: str, values: np.ndarray, kind: str = "value") -> np.ndarray:
    """Every entry of ``values`` as :func:`check_number`."""
    values = np.asarray(values, dtype=float)
    for value in values.ravel():
        check_number(source, key, float(value), kind)
    return values


def check_mass(source: str, key: str, mass: float) -> float:
    """A mass: positive, finite, at most ``LIMITS["mass"]``."""
    check_number(source, key, mass, "mass")
    if not mass > 0:
        raise error(source, key, f"must be positive, got {mass:g}")
    return mass


def check_nonnegative(source: str, key: str, value: float, kind: str, what: str) -> float:
    """A coefficient ``what`` (e.g. "a viscous friction coefficient"): finite, in range
    for ``kind``, and ≥ 0."""
    check_number(source, key, value, kind)
    if value < 0:
        raise error(source, key, f"{value:g} is negative; {what} must be >= 0 (give its "
                                 "magnitude; the sign comes from the velocity)")
    return float(value)


def check_smoothing(source: str, key: str, value: float) -> float:
    """The ε of tanh(q̇/ε) friction: finite and at least :data:`MIN_SMOOTHING` (a smaller
    one is sgn(q̇) with a derivative 1/ε that overflows)."""
    check_number(source, key, value, "velocity")
    if not value > 0:
        raise error(source, key, f"{value:g} is not positive; give the velocity eps > 0 of "
                                 "tanh(qd/eps), or remove smooth for sgn(qd)")
    if value < MIN_SMOOTHING:
        raise error(source, key, f"{value:g} is below {MIN_SMOOTHING:g}; give the velocity "
                                 "eps of tanh(qd/eps), or remove smooth for sgn(qd)")
    return float(value)


def check_gear_ratio(source: str, key: str, value: float) -> float:
    """A gearbox's reduction k_r: finite, |k_r| in [:data:`MIN_GEAR_RATIO`,
    ``LIMITS["gear ratio"]``] (signed: the sign is the motor's direction, the armature
    I_m k_r² ignores it)."""
    check_number(source, key, value, "gear ratio")
    if not abs(value) >= MIN_GEAR_RATIO:
        raise error(source, key, f"|{value:g}| is below {MIN_GEAR_RATIO:g}; give the reduction "
                                 "k_r (the armature is I_m k_r^2), or remove rotor_inertia "
                                 "and gear_ratio")
    return float(value)


def check_limits(source: str, key: str, lower: float, upper: float) -> tuple[float, float]:
    """Joint limits: finite, in range, lower below upper."""
    check_number(source, key, lower, "limit")
    check_number(source, key, upper, "limit")
    if not lower < upper:
        raise error(source, key, f"lower {lower:g} is not below upper {upper:g}; swap them")
    return float(lower), float(upper)


def check_rate_limit(source: str, key: str, value: float, kind: str) -> float:
    """A joint's velocity or acceleration bound (``kind`` "velocity" or "acceleration"):
    finite, in range and at least :data:`MIN_RATE_LIMIT` (a smaller one stops the joint)."""
    check_number(source, key, value, kind)
    if not value > 0:
        raise error(source, key, f"{value:g} is not positive; give the largest |{kind}| of "
                                 "the joint (> 0), or remove the key")
    if value < MIN_RATE_LIMIT:
        raise error(source, key, f"{value:g} is below {MIN_RATE_LIMIT:g}; give the largest "
                                 f"|{kind}| of the joint, or remove the key")
    return float(value)


def check_unit_vector(source: str, key: str, vector: np.ndarray) -> None:
    """A unit vector, to :data:`TOLERANCE`."""
    norm = float(np.linalg.norm(check_numbers(source, key, vector).ravel()))
    if abs(norm - 1.0) > TOLERANCE:
        raise error(source, key, f"must be a unit vector, its norm is {norm:.6g}; normalize it")


def check_rotation(source: str, key: str, rotation: np.ndarray) -> None:
    """A proper rotation: orthonormal to :data:`TOLERANCE`, determinant +1."""
    r = check_numbers(source, key, rotation).reshape(3, 3)
    if np.abs(r.T @ r - np.eye(3)).max() > TOLERANCE:
        raise error(source, key, "is not orthonormal (RᵀR ≠ 1); give a proper rotation matrix")
    if np.linalg.det(r) < 0:
        raise error(source, key, "has determinant -1 (a reflection); give a proper rotation")


def check_inertia(source: str, key: str, inertia: np.ndarray, semidefinite: bool = False,
                  triangle: bool = True) -> None:
    """An inertia about the COM: finite and in range, symmetric, positive definite
    (``semidefinite``: a zero principal moment allowed, a point mass or a thin rod, as a
    URDF may have) and obeying the triangle inequality (no principal moment exceeds the
    sum of the others; ``triangle=False`` leaves that to the caller: :func:`triangle_gap`)."""
    inertia = check_numbers(source, key, inertia, "inertia").reshape(3, 3)
    scale = max(float(np.abs(inertia).max()), 1e-300)
    if np.abs(inertia - inertia.T).max() > TOLERANCE * scale:
        raise error(source, key, "is not symmetric; make [i][j] equal [j][i]")
    moments = np.linalg.eigvalsh((inertia + inertia.T) / 2)
    if moments[0] < -TOLERANCE * scale if semidefinite else moments[0] <= 0:
        raise error(source, key, f"is not positive {'semi-' if semidefinite else ''}definite "
                                 f"(principal moments {np.round(moments, 9)}); give a "
                                 "physical inertia")
    gap = triangle_gap(inertia)
    if triangle and gap is not None:
        raise error(source, key, f"violates the triangle inequality: {gap}; no rigid body has "
                                 "this inertia")


def triangle_gap(inertia: np.ndarray) -> str | None:
    """How a symmetric inertia violates the triangle inequality ("principal moment c
    exceeds the sum of the others a + b"), or None when it obeys it (within
    :data:`TOLERANCE` of its largest entry)."""
    scale = max(float(np.abs(inertia).max()), 1e-300)
    a, b, c = np.linalg.eigvalsh((inertia + inertia.T) / 2)
    if c > a + b + TOLERANCE * scale:
        return f"principal moment {c:.6g} exceeds the sum of the others {a + b:.6g}"
    return None


# --------------------------------------------------------------------------- snapping
def snap(values: np.ndarray, tolerance: float = SNAP) -> np.ndarray:
    """``values`` with entries within ``tolerance`` of 0 or ±1 set exactly to 0 or ±1."""
    out = np.array(values, dtype=float)
    magnitude = np.abs(out)
    out[magnitude < tolerance] = 0.0
    one = np.abs(magnitude - 1.0) < tolerance
    out[one] = np.sign(out[one])
    return out


def cos_sin(angle: float, tolerance: float = ANGLE_TOLERANCE) -> tuple[float, float]:
    """(cos, sin) of ``angle``, exact when it is within ``tolerance`` of a multiple of π/2."""
    quarter = round(angle / (math.pi / 2))
    if abs(angle - quarter * math.pi / 2) <= tolerance:
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[quarter % 4]
    return portable.cos(angle), portable.sin(angle)


# --------------------------------------------------------------------------- files
def read_bytes(path: Path, kind: str) -> bytes:
    """The bytes of a description file of ``kind`` ("toml" or "urdf"), with one clear
    error for a missing file, a directory, an unreadable or oversized file."""
    try:
        if path.is_dir():
            raise error(str(path), None, f"is a directory; give a .{kind} file or a shipped "
                                         "robot name")
        if path.exists() and not path.is_file():
            raise error(str(path), None, "is not a regular file; give a description file")
        size = path.stat().st_size
        if size > MAX_BYTES[kind]:
            raise error(str(path), None, f"is {size} bytes; a {kind.upper()} description may "
                                         f"have at most {MAX_BYTES[kind]} bytes")
        with path.open("rb") as handle:
            data = handle.read(MAX_BYTES[kind] + 1)
    except FileNotFoundError:
        raise error(str(path), None, "file not found") from None
    except OSError as exc:
        raise error(str(path), None, f"cannot be read ({exc.strerror or exc}); check the "
                                     "path and its permissions") from None
    if len(data) > MAX_BYTES[kind]:
        raise error(str(path), None, f"has more than {MAX_BYTES[kind]} bytes")
    return data


def decode_text(source: str, data: bytes, kind: str) -> str:
    """``data`` decoded as UTF-8; a binary (NUL bytes) or non-UTF-8 file is an error."""
    if b"\0" in data:
        raise error(source, None, f"is a binary file (it contains NUL bytes), not a "
                                  f"{kind.upper()} description")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(source, None, f"is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                                  f"{exc.start}); save it as UTF-8") from None
