"""The value checks of study files (:mod:`sim.sweep.study`): tables, numbers, integers,
lists and spreads, each failing with one line ``FILE: KEY: problem; fix`` (the style of
:mod:`codegen.validation`) as :class:`StudyError`."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from codegen import validation as v

DISTRIBUTIONS = ("uniform", "normal")

class StudyError(ValueError):
    """A study file is invalid; the message is ``FILE: KEY: problem; fix``."""


def _error(source: str, key: str | None, problem: str) -> StudyError:
    return StudyError(str(v.error(source, key, problem)))


@dataclass(frozen=True)
class Spread:
    """A random quantity: ``center ± spread`` (uniform), ``center + N(0, spread²)``
    (normal), or one of ``values``."""

    distribution: str = "uniform"
    center: float = 0.0
    spread: float = 0.0
    values: tuple[float, ...] = ()


def _table(source: str, key: str, value: Any, allowed: set[str] | tuple[str, ...],
           required: tuple[str, ...] = ()) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise _error(source, key, f"expected a table, got {type(value).__name__}")
    for name in value:
        if name not in allowed:
            raise _error(source, f"{key}.{name}" if key else name,
                         f"unknown key; expected one of {', '.join(sorted(allowed))}")
    for name in required:
        if name not in value:
            raise _error(source, f"{key}.{name}" if key else name, "missing; add it")
    return value


def _number(source: str, key: str, value: Any, *, positive: bool = False,
            nonnegative: bool = False, limit: float = 1e12) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _error(source, key, f"expected a number, got {v.quote(value)}")
    x = float(value)
    if not math.isfinite(x) or abs(x) > limit:
        raise _error(source, key, f"{v.quote(value)} is not a finite number within ±{limit:g}")
    if positive and not x > 0:
        raise _error(source, key, f"must be > 0, got {x:g}")
    if nonnegative and not x >= 0:
        raise _error(source, key, f"must be >= 0, got {x:g}")
    return x


def _integer(source: str, key: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise _error(source, key, f"expected an integer, got {v.quote(value)}")
    if not low <= value <= high:
        raise _error(source, key, f"must be in [{low}, {high}], got {value}")
    return int(value)


def _numbers(source: str, key: str, value: Any, **checks) -> tuple[float, ...]:
    """A number or a non-empty list of numbers."""
    if isinstance(value, list):
        if not value:
            raise _error(source, key, "empty list; give a number or one per joint")
        return tuple(_number(source, f"{key}[{i}]", x, **checks) for i, x in enumerate(value))
    return (_number(source, key, value, **checks),)


def _spread(source: str, key: str, value: Any, relative: bool = False,
            nonnegative: bool = False) -> Spread:
    """A spread; ``relative``: a relative deviation δ (the value is nominal (1 + δ), so
    δ > -1); ``nonnegative``: a mass, never negative and within the descriptions' range
    of a mass (``codegen.validation.LIMITS["mass"]``)."""
    limit = v.LIMITS["mass"] if nonnegative else 1e12
    spec = _table(source, key, value, {"distribution", "center", "spread", "values"})
    if "values" in spec:
        if set(spec) - {"values"}:
            raise _error(source, key, "a list spread takes only values; remove "
                                      f"{', '.join(sorted(set(spec) - {'values'}))}")
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise _error(source, f"{key}.values", "expected a non-empty list of numbers")
        items = tuple(_number(source, f"{key}.values[{i}]", x, nonnegative=nonnegative,
                              limit=limit)
                      for i, x in enumerate(values))
        for i, x in enumerate(items):
            if relative and not x > -1:
                raise _error(source, f"{key}.values[{i}]", f"a relative deviation {x:g} <= -1 "
                                                           "makes the parameter zero or "
                                                           "negative; use > -1")
        return Spread("list", values=items)
    if "spread" not in spec:
        raise _error(source, f"{key}.spread", "missing; give spread (and distribution) or "
                                              "values = [...]")
    distribution = spec.get("distribution", "uniform")
    if distribution not in DISTRIBUTIONS:
        raise _error(source, f"{key}.distribution", f"{v.quote(distribution)} is not one of "
                                                    f"{', '.join(DISTRIBUTIONS)}")
    spread = _number(source, f"{key}.spread", spec["spread"], nonnegative=True, limit=limit)
    if relative and distribution == "uniform" and spread >= 1:
        raise _error(source, f"{key}.spread", f"a relative spread {spread:g} >= 1 allows a "
                                              "zero or negative value; use < 1")
    if not relative and nonnegative and distribution == "normal":
        raise _error(source, f"{key}.distribution", "a normal mass can be negative; use a "
                                                    "uniform spread (center >= spread) or values")
    center = _number(source, f"{key}.center", spec.get("center", 0.0), limit=limit)
    if nonnegative and center - spread < 0:
        raise _error(source, key, f"center - spread = {center - spread:g} allows a negative "
                                  "mass; use center >= spread")
    if relative and distribution == "normal" and spread > 0.25:
        raise _error(source, f"{key}.spread", f"a normal relative spread {spread:g} > 0.25 "
                                              "gives negative values too often; use <= 0.25")
    return Spread(distribution, center, spread)
