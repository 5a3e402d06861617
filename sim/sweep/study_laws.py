"""The gains of a study's baselines and adaptive law: one table per controller.

A study may list, beside the sliding-mode laws ``ntsm`` and ``fntsm`` (gains in
``[gains]``), the baselines and the adaptive law; each takes its gains from its own table,
required when the controller is listed and refused when it is not::

    controllers = ["fntsm", "adaptive", "computed_torque", "pd_gravity"]

    [computed_torque]            # τ = M̂ (q̈_ref + K_d e2 + K_p e1) + Ĉ q̇ + Ĝ
    kp = 400.0                   # [1/s²], scalar or per joint, > 0
    kd = 40.0                    # [1/s]

    [pd_gravity]                 # τ = K_p e1 + K_d e2 + Ĝ
    kp = 500.0                   # [N m/rad]
    kd = 50.0                    # [N m s/rad]

    [adaptive]                   # sim.adaptive (Slotine–Li, fast-terminal q̇_r)
    lam = 10.0                   # Λ > 0 [1/s], scalar or per joint
    kd = 100.0                   # K_D > 0 [N m s/rad]
    gamma = 50.0                 # Γ ≥ 0: scalar, or one per base parameter
    beta = 0.0                   # optional: B ≥ 0, per joint
    r = 2.0                      # optional: > 1
    k = 0.0                      # optional: K ≥ 0 [N m], per joint
    phi = 0.05                   # optional: φ > 0 [rad/s], per joint

    [adaptive_fntsm]             # sim.adaptive_fntsm: FNTSM ([gains]) with Y π̂, π̂ by RLS
    filter = 50.0                # λ_f > 0 [1/s]: the prediction error's low-pass
    gain = 1000.0                # P(0) = gain I, >= 0 (0: plain FNTSM)
    start = 0.05                 # >= 0 [s]: estimation starts

(:class:`codegen.gains.PDGains`, :class:`sim.adaptive.AdaptiveGains`; hatted terms are the
controller's nominal model.) The adaptive law runs on the generated
``base_passivity_regressor``: π̂ holds the base parameters, π̂(0) those of the nominal
model. ``[gains.vary]`` varies the sliding-mode laws' gains only: the baselines and the
adaptive law run with their own gains at every gain point (the same runs, repeated).
Every problem is one line ``FILE: KEY: problem; fix`` (:class:`StudyError`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from codegen.gains import BASELINES, PROGRAMS, PDGains
from sim.adaptive import AdaptiveGains
from sim.adaptive_fntsm import Estimation
from sim.sweep.study_checks import StudyError, _error, _number, _numbers, _table

ADAPTIVE = "adaptive"
#: The FNTSM law with its model terms estimated online (:mod:`sim.adaptive_fntsm`).
ADAPTIVE_FNTSM = "adaptive_fntsm"
#: Every controller a study may list: the paper's laws, the baselines, the adaptive laws.
CONTROLLERS = (*PROGRAMS, *BASELINES, ADAPTIVE, ADAPTIVE_FNTSM)
#: The controllers with a gains table of their own.
TABLES = (*BASELINES, ADAPTIVE, ADAPTIVE_FNTSM)
#: The adaptive law's regressor: π̂ are the base parameters.
REGRESSOR = "base_passivity_regressor"
#: Per-joint fields of each table (scalar or one per joint).
PER_JOINT = {**{law: ("kp", "kd") for law in BASELINES},
             ADAPTIVE: ("lam", "beta", "kd", "k", "phi"), ADAPTIVE_FNTSM: ()}
_ADAPTIVE_FIELDS = {"lam": "positive", "kd": "positive", "gamma": "nonnegative",
                    "beta": "nonnegative", "k": "nonnegative", "phi": "positive"}


def _vector(source: str, key: str, value: Any, check: str) -> float | tuple[float, ...]:
    values = _numbers(source, key, value, **{check: True})
    return values[0] if len(values) == 1 else values


def _pd(source: str, law: str, data: Any) -> dict[str, Any]:
    spec = _table(source, law, data, {"kp", "kd"}, ("kp", "kd"))
    return {name: _vector(source, f"{law}.{name}", spec[name], "positive")
            for name in ("kp", "kd")}


def _adaptive(source: str, data: Any) -> dict[str, Any]:
    spec = _table(source, ADAPTIVE, data, {*_ADAPTIVE_FIELDS, "r"}, ("lam", "kd", "gamma"))
    out: dict[str, Any] = {name: _vector(source, f"{ADAPTIVE}.{name}", spec[name], check)
                           for name, check in _ADAPTIVE_FIELDS.items() if name in spec}
    if "r" in spec:
        r = _number(source, f"{ADAPTIVE}.r", spec["r"], positive=True, limit=100.0)
        if not r > 1:
            raise _error(source, f"{ADAPTIVE}.r", f"must be > 1, got {r:g}; e.g. r = 2")
        out["r"] = r
    return out


def _adaptive_fntsm(source: str, data: Any) -> dict[str, float]:
    spec = _table(source, ADAPTIVE_FNTSM, data, {"filter", "gain", "start"}, ())
    out = {}
    for name in ("filter", "gain", "start"):
        if name in spec:
            out[name] = _number(source, f"{ADAPTIVE_FNTSM}.{name}", spec[name],
                                **({"positive": True} if name == "filter"
                                   else {"nonnegative": True}))
    return out


def parse_laws(source: str, top: Mapping[str, Any],
               controllers: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """The gains table of each listed baseline / adaptive law (``{law: fields}``)."""
    laws: dict[str, dict[str, Any]] = {}
    for law in TABLES:
        if law not in controllers:
            if law in top:
                raise _error(source, law, f"gains for {law!r}, which is not in controllers; "
                                          f"add it to controllers or remove the table")
            continue
        if law not in top:
            raise _error(source, law, f"missing; {law!r} is in controllers and needs its "
                                      f"gains table [{law}] (see sim/sweep/study_laws.py)")
        parse = {ADAPTIVE: _adaptive, ADAPTIVE_FNTSM: _adaptive_fntsm}.get(law)
        laws[law] = parse(source, top[law]) if parse else _pd(source, law, top[law])
    return laws


def law_gains(laws: Mapping[str, Mapping[str, Any]], law: str
              ) -> PDGains | AdaptiveGains | Estimation:
    """The gains object of a baseline or of an adaptive law."""
    if law == ADAPTIVE:
        return AdaptiveGains(**laws[law])
    if law == ADAPTIVE_FNTSM:
        return Estimation(**laws[law])
    return PDGains(**laws[law])


def check_laws(source: str, laws: Mapping[str, Mapping[str, Any]], dof: int,
               columns: int | None) -> None:
    """Joint counts of the tables' vectors; ``gamma``'s length against the base regressor's
    ``columns`` (None: the robot has no base regressor, refused for the adaptive law)."""
    for law, fields in laws.items():
        if law == ADAPTIVE_FNTSM and columns is None:
            raise _error(source, "controllers", f"{ADAPTIVE_FNTSM!r} needs the generated "
                                                f"{REGRESSOR}, which this robot's package "
                                                "lacks; regenerate it")
        for name in (*PER_JOINT[law], "gamma"):
            value = fields.get(name)
            if name == "gamma":
                if law != ADAPTIVE:
                    continue
                if columns is None:
                    raise _error(source, "controllers", "'adaptive' needs the generated "
                                                        f"{REGRESSOR}, which this robot's "
                                                        "package lacks; regenerate it")
                count, what = columns, f"{columns} base parameters"
            else:
                count, what = dof, f"{dof} joints"
            if isinstance(value, tuple) and len(value) != count:
                raise _error(source, f"{law}.{name}", f"{len(value)} values for {what}; give "
                                                      f"one number or {count}")


__all__ = ["ADAPTIVE", "ADAPTIVE_FNTSM", "CONTROLLERS", "REGRESSOR", "StudyError",
           "check_laws", "law_gains", "parse_laws"]
