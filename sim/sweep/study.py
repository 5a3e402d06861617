"""A study file (``STUDY.toml``): what a sweep runs, parsed and validated.

Every problem is one line ``FILE: KEY: problem; fix`` (the style of
:mod:`codegen.validation`), raised as :class:`StudyError` before any run. The format::

    name = "planar2_robustness"       # [a-z][a-z0-9_]*: names the output folder
    robot = "planar2"                 # a generated robot, or a description file (relative
                                      # to this file; generated on first use)
    controllers = ["ntsm", "fntsm"]   # every run is repeated with each, on the same draw;
                                      # also "computed_torque", "pd_gravity", "adaptive",
                                      # each with its gains table (sim/sweep/study_laws.py)
    seed = 2026
    samples = 200                     # draws (plant, initial state, disturbance) per gain point
    duration = 2.0                    # [s] per run
    dt = 1e-4                         # RK4 step = control period [s]
    band = 0.1                        # settling band [°]
    torque_limit = 200.0              # optional: |τ| clipped [N m], scalar or per joint
    chunk = 32                        # optional: runs per chunk (default: chosen by the tool)

    [reference]                       # "paper" (eq. 44, 2 joints) or "sine":
    kind = "sine"                     # q_d = home + amplitude sin(2π frequency t + j π/2)
    home = [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.8]   # [rad]
    amplitude = 0.2                   # [rad], scalar or per joint
    frequency = 0.5                   # [Hz], scalar or per joint

    [gains]                           # codegen.gains.Gains fields
    c = 55.0                          # scalar or per joint
    beta = 22.0
    k = 10.0
    p = 5
    q = 3
    r = 3.0
    units = "deg"
    switching = "sign"

    [gains.vary]                      # optional: gain points
    method = "grid"                   # "grid" (points per axis), "random" or "lhs" (points)
    points = 5
    log = true                        # optional: spaced evenly in log(gain)
    ranges = { c = [20.0, 80.0], k = [5.0, 20.0] }   # the gain on every joint, or per
                                      # joint (one axis each): k = [[5, 20], [2, 10]]

    [parameters]                      # plant = nominal (1 + δ); the controller keeps nominal
    m1 = { spread = 0.2 }             # δ ~ U(-0.2, 0.2) (distribution = "uniform", default)
    m2 = { spread = 0.1, distribution = "normal" }   # δ ~ N(0, 0.1²)
    l1 = { values = [-0.05, 0.0, 0.05] }              # δ drawn from the list (each > -1)

    [initial]
    offset = { spread = 2.0 }         # q(0) = q_d(0) - offset, per joint [°]

    [disturbance]                     # F_j = A sin(2π frequency t + j π/2) [N m]
    amplitude = { center = 5.0, spread = 5.0 }
    frequency = 1.0

    [payload]                         # adds a mass [kg] to one plant parameter
    parameter = "m2"
    mass = { center = 1.0, spread = 1.0 }   # >= 0: uniform with center >= spread, or values

A *spread* is ``{center = 0, spread = s, distribution = "uniform" | "normal"}`` (center ± s
uniformly, or center + N(0, s²)) or ``{values = [...]}`` (one of the list, uniformly).
"""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from codegen import validation as v
from codegen.gains import PROGRAMS, Gains
from sim.sweep.study_checks import (  # noqa: F401  (StudyError, Spread: this module's API)
    DISTRIBUTIONS,
    Spread,
    StudyError,
    _error,
    _integer,
    _number,
    _numbers,
    _spread,
    _table,
)
from sim.sweep.study_laws import CONTROLLERS, TABLES, check_laws, parse_laws

KEYS = {"name", "robot", "controllers", "seed", "samples", "duration", "dt", "band",
        "torque_limit", "chunk", "reference", "gains", "parameters", "initial", "disturbance",
        "payload", *TABLES}
REQUIRED = ("name", "robot", "seed", "samples", "duration", "dt")
METHODS = ("grid", "random", "lhs")
VARIED_GAINS = ("c", "beta", "k", "phi", "r")
PER_JOINT_GAINS = ("c", "beta", "k", "phi")
GAIN_KEYS = ("c", "beta", "k", "phi", "p", "q", "r", "switching", "units")
MAX_RUNS = 10**8
MAX_STEPS = 10**8
NAME = re.compile(r"[a-z][a-z0-9_]{0,63}\Z")


Bounds = tuple[float, float]


@dataclass(frozen=True)
class GainVariation:
    """Gain points: ``ranges[name]`` is ``(low, high)`` (one axis: the gain on every
    joint) or ``((low, high), ...)`` per joint (one axis per joint)."""

    method: str
    points: int
    ranges: dict[str, Bounds | tuple[Bounds, ...]]
    log: bool = False

    @property
    def axes(self) -> list[tuple[str, int | None, float, float]]:
        """``(gain, joint index or None, low, high)`` of every varied axis, in order."""
        out: list[tuple[str, int | None, float, float]] = []
        for name, bounds in self.ranges.items():
            if isinstance(bounds[0], tuple):
                out += [(name, j, lo, hi) for j, (lo, hi) in enumerate(bounds)]
            else:
                out.append((name, None, *bounds))
        return out


@dataclass(frozen=True)
class Reference:
    kind: str = "paper"
    home: tuple[float, ...] = ()
    amplitude: tuple[float, ...] = ()
    frequency: float | tuple[float, ...] = 0.5


@dataclass(frozen=True)
class Study:
    """A validated study; see the module docstring for the fields' meaning and units."""

    source: str
    name: str
    robot: str
    controllers: tuple[str, ...]
    seed: int
    samples: int
    duration: float
    dt: float
    band: float
    reference: Reference
    gains: dict[str, Any]
    vary: GainVariation | None
    parameters: dict[str, Spread]
    offset: Spread | None
    disturbance: Spread | None
    disturbance_frequency: float
    payload_parameter: str | None
    payload: Spread | None
    torque_limit: tuple[float, ...] | None = None
    chunk: int | None = None
    folder: str = field(default="", compare=False)
    #: The baselines' and the adaptive law's gains tables (:mod:`sim.sweep.study_laws`).
    laws: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def ranking(self) -> bool:
        """A study with a baseline or the adaptive law: it records ``l2_late_<joint>``
        (and π̂'s payload terms) and the sweep ranks the controllers
        (:mod:`sim.sweep.ranking`). An NTSM/FNTSM-only study keeps its earlier table."""
        return any(law not in PROGRAMS for law in self.controllers)

    @property
    def steps(self) -> int:
        return round(self.duration / self.dt)

    @property
    def gain_points(self) -> int:
        if self.vary is None:
            return 1
        if self.vary.method == "grid":
            return self.vary.points ** len(self.vary.axes)
        return self.vary.points

    @property
    def runs(self) -> int:
        """controllers × gain points × samples; run index r = (g·samples + s)·C + c."""
        return len(self.controllers) * self.gain_points * self.samples

    def base_gains(self) -> Gains:
        return Gains(**self.gains)

    def fingerprint(self) -> str:
        """SHA-256 of everything that determines the table (not the file's path)."""
        data = asdict(self)
        for key in ("source", "folder", "chunk"):
            data.pop(key)
        if not data["laws"]:   # the fingerprints of studies without baselines stay as before
            data.pop("laws")
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()


def _gains(source: str, data: Any) -> tuple[dict[str, Any], GainVariation | None]:
    spec = dict(_table(source, "gains", data, {*GAIN_KEYS, "vary"}, ("c", "k")))
    vary = spec.pop("vary", None)
    gains: dict[str, Any] = {}
    for name, value in spec.items():
        if name in ("c", "beta", "k", "phi"):
            values = _numbers(source, f"gains.{name}", value, nonnegative=name == "phi")
            gains[name] = values[0] if len(values) == 1 else values
        else:
            gains[name] = value
    gains.setdefault("beta", gains["c"])
    lengths = {name: len(x) for name, x in gains.items() if isinstance(x, tuple)}
    first = next(iter(lengths), None)
    dof = lengths[first] if first else 1
    for name, length in lengths.items():
        if length != dof:
            other = first
            raise _error(source, f"gains.{name}", f"{length} values, gains.{other} has {dof}; "
                                                  "give one number or one per joint")
    try:
        Gains(**gains).validate(dof)
    except ValueError as exc:
        field_name, _, problem = str(exc).partition(": ")
        raise _error(source, f"gains.{field_name.removeprefix('Gains.')}", problem) from None
    if vary is None:
        return gains, None
    vspec = _table(source, "gains.vary", vary, {"method", "points", "ranges", "log"},
                   ("method", "points", "ranges"))
    log = vspec.get("log", False)
    if not isinstance(log, bool):
        raise _error(source, "gains.vary.log", f"expected true or false, got {v.quote(log)}")
    method = vspec["method"]
    if method not in METHODS:
        raise _error(source, "gains.vary.method", f"{v.quote(method)} is not one of "
                                                  f"{', '.join(METHODS)}")
    points = _integer(source, "gains.vary.points", vspec["points"], 1, 10**6)
    ranges = _table(source, "gains.vary.ranges", vspec["ranges"], VARIED_GAINS)
    if not ranges:
        raise _error(source, "gains.vary.ranges", f"empty; give e.g. c = [20, 80] (of "
                                                  f"{', '.join(VARIED_GAINS)})")
    out: dict[str, Bounds | tuple[Bounds, ...]] = {}
    for name, bounds in ranges.items():
        key = f"gains.vary.ranges.{name}"
        if isinstance(bounds, list) and bounds and all(isinstance(b, list) for b in bounds):
            if name not in PER_JOINT_GAINS:
                raise _error(source, key, f"{name} is one number for every joint; give "
                                          "[low, high]")
            out[name] = tuple(_bounds(source, f"{key}[{j}]", name, b)
                              for j, b in enumerate(bounds))
        else:
            out[name] = _bounds(source, key, name, bounds)
    return gains, GainVariation(method, points, out, log)


def _bounds(source: str, key: str, name: str, bounds: Any) -> Bounds:
    if not isinstance(bounds, list) or len(bounds) != 2:
        raise _error(source, key, f"expected [low, high] (or one [low, high] per joint), got "
                                  f"{v.quote(bounds)}")
    low, high = (_number(source, f"{key}[{i}]", b, positive=True) for i, b in enumerate(bounds))
    if not low < high:
        raise _error(source, key, f"need low < high, got [{low:g}, {high:g}]")
    if name == "r" and not low > 1:
        raise _error(source, key, f"r must be > 1, got low {low:g}")
    return low, high


def _reference(source: str, data: Any) -> Reference:
    spec = _table(source, "reference", data, {"kind", "home", "amplitude", "frequency"},
                  ("kind",))
    kind = spec["kind"]
    if kind == "paper":
        if set(spec) - {"kind"}:
            raise _error(source, "reference", "kind = 'paper' (eq. 44) takes no other key; "
                                              "use kind = 'sine' for home/amplitude/frequency")
        return Reference("paper")
    if kind != "sine":
        raise _error(source, "reference.kind", f"{v.quote(kind)} is not 'paper' or 'sine'")
    frequency = _numbers(source, "reference.frequency", spec.get("frequency", 0.5),
                         nonnegative=True, limit=1e4)
    return Reference(
        "sine", _numbers(source, "reference.home", spec.get("home", 0.0), limit=100.0),
        _numbers(source, "reference.amplitude", spec.get("amplitude", 0.0), limit=100.0),
        frequency[0] if len(frequency) == 1 else frequency)


def parse_study(data: Mapping[str, Any], source: str) -> Study:
    """A :class:`Study` from a parsed TOML document read from ``source``."""
    top = _table(source, "", data, KEYS, REQUIRED)
    name = top["name"]
    if not isinstance(name, str) or not NAME.match(name):
        raise _error(source, "name", f"{v.quote(name)} is not a study name; use "
                                     "[a-z][a-z0-9_]*, at most 64 characters")
    robot = top["robot"]
    if not isinstance(robot, str) or not robot or len(robot) > 1024:
        raise _error(source, "robot", f"expected a robot name or a description file, got "
                                      f"{v.quote(robot)}")
    controllers = top.get("controllers", list(PROGRAMS))
    if (not isinstance(controllers, list) or not controllers
            or any(not isinstance(c, str) or c not in CONTROLLERS for c in controllers)
            or len(set(controllers)) != len(controllers)):
        raise _error(source, "controllers", f"{v.quote(controllers)}: expected distinct "
                                            f"names of {', '.join(CONTROLLERS)}")
    laws = parse_laws(source, top, tuple(controllers))
    seed = _integer(source, "seed", top["seed"], 0, 2**63 - 1)
    samples = _integer(source, "samples", top["samples"], 1, MAX_RUNS)
    duration = _number(source, "duration", top["duration"], positive=True, limit=1e6)
    dt = _number(source, "dt", top["dt"], positive=True, limit=1.0)
    if dt > duration:
        raise _error(source, "dt", f"the step {dt:g} s is longer than the run ({duration:g} s)"
                                   "; choose a smaller dt")
    if not duration / dt <= MAX_STEPS:   # a denormal dt: inf steps
        raise _error(source, "duration", f"{duration / dt:.3g} steps per run (more than "
                                         f"{MAX_STEPS:g}); shorten it or raise dt")
    band = _number(source, "band", top.get("band", 0.1), positive=True)
    limit = None
    if "torque_limit" in top:
        limit = _numbers(source, "torque_limit", top["torque_limit"], positive=True)
    chunk = (_integer(source, "chunk", top["chunk"], 1, 100000) if "chunk" in top else None)
    reference = _reference(source, top.get("reference", {"kind": "paper"}))
    gains, vary = _gains(source, top.get("gains", {"c": [55.0, 58.0], "beta": [22.0, 15.0],
                                                   "k": [10.0, 10.0], "units": "deg"}))
    params = top.get("parameters", {})
    params = _table(source, "parameters", params,
                    set(params) if isinstance(params, Mapping) else ())
    parameters = {str(p): _spread(source, f"parameters{v.key_part(str(p))}", s, relative=True)
                  for p, s in params.items()}
    initial = _table(source, "initial", top.get("initial", {}), {"offset"})
    offset = _spread(source, "initial.offset", initial["offset"]) if "offset" in initial else None
    dist = _table(source, "disturbance", top.get("disturbance", {}), {"amplitude", "frequency"})
    disturbance = (_spread(source, "disturbance.amplitude", dist["amplitude"])
                   if "amplitude" in dist else None)
    frequency = _number(source, "disturbance.frequency", dist.get("frequency", 1.0),
                        nonnegative=True, limit=1e4)
    payload = _table(source, "payload", top.get("payload", {}), {"parameter", "mass"})
    payload_parameter, payload_mass = None, None
    if payload:
        if set(payload) != {"parameter", "mass"}:
            missing = ({"parameter", "mass"} - set(payload)).pop()
            raise _error(source, f"payload.{missing}", "missing; a payload needs parameter "
                                                       "(a mass parameter) and mass (a spread)")
        payload_parameter = payload["parameter"]
        if not isinstance(payload_parameter, str):
            raise _error(source, "payload.parameter", f"expected a parameter name, got "
                                                      f"{v.quote(payload_parameter)}")
        payload_mass = _spread(source, "payload.mass", payload["mass"], nonnegative=True)
    runs = len(controllers) * samples * (1 if vary is None else (
        vary.points ** len(vary.axes) if vary.method == "grid" else vary.points))
    if runs > MAX_RUNS:
        raise _error(source, "samples", f"{runs} runs (more than {MAX_RUNS:g}); fewer samples "
                                        "or gain points")
    return Study(source, name, robot, tuple(controllers), seed, samples, duration, dt, band,
                 reference, gains, vary, parameters, offset, disturbance, frequency,
                 payload_parameter, payload_mass, limit, chunk, str(Path(source).parent), laws)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (:class:`StudyError` on any problem)."""
    path = Path(path)
    source = str(path)
    try:
        text = v.decode_text(source, v.read_bytes(path, "toml"), "toml")
        data = tomllib.loads(text)
    except v.RobotSpecError as exc:
        raise StudyError(str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise _error(source, None, f"invalid TOML: {str(exc).splitlines()[0]}") from None
    return parse_study(data, source)


def check_against_robot(study: Study, dof: int, param_names: list[str],
                        base_columns: int | None = None) -> None:
    """The checks that need the robot: joint counts of vectors, parameter names;
    ``base_columns`` the base regressor's width (the adaptive law's Γ)."""
    source = study.source
    check_laws(source, study.laws, dof, base_columns)

    def per_joint(key: str, values: tuple[float, ...] | None) -> None:
        if values is not None and len(values) not in (1, dof):
            raise _error(source, key, f"{len(values)} values for a robot with {dof} joints; "
                                      f"give one number or {dof}")

    per_joint("torque_limit", study.torque_limit)
    for name in ("c", "beta", "k", "phi"):
        value = study.gains.get(name)
        per_joint(f"gains.{name}", value if isinstance(value, tuple) else None)
    if study.reference.kind == "paper" and dof != 2:
        raise _error(source, "reference.kind", f"'paper' (eq. 44) is for 2 joints, the robot "
                                               f"has {dof}; use kind = 'sine'")
    for name, bounds in (study.vary.ranges.items() if study.vary else ()):
        if isinstance(bounds[0], tuple) and len(bounds) != dof:
            raise _error(source, f"gains.vary.ranges.{name}",
                         f"{len(bounds)} ranges for a robot with {dof} joints; give one "
                         f"[low, high] for every joint, or [low, high] for all")
    per_joint("reference.home", study.reference.home or None)
    per_joint("reference.amplitude", study.reference.amplitude or None)
    frequency = study.reference.frequency
    per_joint("reference.frequency", frequency if isinstance(frequency, tuple) else None)
    for name in study.parameters:
        if name not in param_names:
            raise _error(source, f"parameters{v.key_part(name)}",
                         f"the robot has no runtime parameter {name!r}; known: "
                         f"{v.listing(param_names)}")
    if study.payload_parameter is not None and study.payload_parameter not in param_names:
        raise _error(source, "payload.parameter",
                     f"the robot has no runtime parameter {study.payload_parameter!r}; "
                     f"known: {v.listing(param_names)}")
