"""Ranges of the description keys added with friction and armature (issue 34, item 8).

Every new key (friction's coefficients, armature, rotor inertia and gear ratio, velocity
and acceleration limits, frames, a sweep's payload mass) gets any value hypothesis draws
(non-finite, huge, tiny, negative, of the wrong type): the description either loads with
the value inside its stated physical range, or fails with one line naming the file and
the key, never another exception and never an absurd value accepted.
"""

from __future__ import annotations

import math

import pytest
from descriptions import base_document, dumps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from codegen.loaders.poe_toml import load_poe
from codegen.validation import (
    LIMITS,
    MIN_GEAR_RATIO,
    MIN_RATE_LIMIT,
    MIN_SMOOTHING,
    RobotSpecError,
)

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e-6, max_value=1e-6),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-310, 1e308, -1e308, 1e12, 1e6, 1e4, 1e3, 10.0]),
    st.integers(min_value=-2**63, max_value=2**63 - 1),
)
VALUES = st.one_of(NUMBERS, st.booleans(), st.text(max_size=8), st.lists(NUMBERS, max_size=3),
                   st.sampled_from(["1e200*1e200", "-1", "pi", "g"]))

#: key -> (the first joint's entries for a value x, its value read back from the robot's
#: numbers (``NumericRobot``: expressions evaluated), its range)
KEYS = {
    "armature": (lambda x: {"armature": x}, lambda r: r.armature[0],
                 (0.0, LIMITS["armature"])),
    "rotor_inertia": (lambda x: {"rotor_inertia": x, "gear_ratio": 10.0},
                      lambda r: r.armature[0] / 100.0, (0.0, LIMITS["rotor inertia"])),
    "gear_ratio": (lambda x: {"rotor_inertia": 1e-4, "gear_ratio": x},
                   lambda r: math.sqrt(r.armature[0] / 1e-4),
                   (MIN_GEAR_RATIO * (1 - 1e-12), LIMITS["gear ratio"])),
    "velocity_limit": (lambda x: {"velocity_limit": x}, lambda r: r.velocity_limit,
                       (MIN_RATE_LIMIT, LIMITS["velocity"])),
    "acceleration_limit": (lambda x: {"acceleration_limit": x}, lambda r: r.acceleration_limit,
                           (MIN_RATE_LIMIT, LIMITS["acceleration"])),
    "friction.viscous": (lambda x: {"friction": {"viscous": x}}, lambda r: r.friction_of(0),
                         (0.0, LIMITS["friction"])),
    "friction.coulomb": (lambda x: {"friction": {"coulomb": x}}, lambda r: r.friction_of(1),
                         (0.0, LIMITS["friction"])),
    "friction.offset": (lambda x: {"friction": {"offset": x}}, lambda r: r.friction_of(3),
                        (0.0, LIMITS["friction"])),
    "friction.smooth": (lambda x: {"friction": {"coulomb": 1.0, "smooth": x}},
                        lambda r: r.friction_of(2), (MIN_SMOOTHING, LIMITS["velocity"])),
}


class FirstJoint:
    """The first joint's numbers: armature, rate limits, friction row (viscous, Coulomb,
    smoothing, offset)."""

    def __init__(self, robot) -> None:
        numbers = robot.numeric()
        self.armature = [0.0] if numbers.armature is None else numbers.armature
        self.friction = None if numbers.friction is None else numbers.friction[0]
        self.velocity_limit = robot.joints[0].velocity_limit
        self.acceleration_limit = robot.joints[0].acceleration_limit

    def friction_of(self, column: int) -> float:
        return 0.0 if self.friction is None else float(self.friction[column])


def _load(tmp_path, document: dict):
    path = tmp_path / "robot.toml"
    path.write_text(dumps(document), encoding="utf-8")
    return path, load_poe(path)


def _assert_one_line(exc: RobotSpecError, path, key: str) -> None:
    message = str(exc)
    assert "\n" not in message and len(message) < 400, message
    assert message.startswith(f"{path}: "), message
    assert key in message, (key, message)


@pytest.mark.parametrize("key", sorted(KEYS))
@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(value=VALUES)
def test_a_joint_term_is_in_range_or_one_line(tmp_path, key, value):
    entries, read, (low, high) = KEYS[key]
    document = base_document()
    document["joints"][0].update(entries(value))
    try:
        _, robot = _load(tmp_path, document)
    except RobotSpecError as exc:
        _assert_one_line(exc, tmp_path / "robot.toml", key.split(".")[-1])
        return
    number = float(read(FirstJoint(robot)))
    assert math.isfinite(number) and low <= abs(number) <= high * (1 + 1e-12), (key, value)


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(value=st.lists(NUMBERS, min_size=3, max_size=3))
def test_a_frame_position_is_in_range_or_one_line(tmp_path, value):
    document = base_document()
    document["frame"] = [{"name": "camera", "link": "link1", "position": value}]
    try:
        _load(tmp_path, document)
    except RobotSpecError as exc:
        _assert_one_line(exc, tmp_path / "robot.toml", "frame[0].position")
        return
    assert all(math.isfinite(x) and abs(x) <= LIMITS["length"] for x in value), value


def test_armature_out_of_any_physical_range_is_refused(tmp_path):
    """The classes the issue names: 1e9 kg m² (was the generic inertia bound), a rotor
    inertia times a huge gear ratio squared (was unchecked), a zero gear ratio."""
    for entries, key, problem in [
        ({"armature": 1e9}, "joints[0].armature", "out of range for an armature"),
        ({"rotor_inertia": 5.0, "gear_ratio": 1e3}, "joints[0].gear_ratio",
         r"rotor_inertia x gear_ratio\^2 = 5e\+06 is out of range for an armature"),
        ({"rotor_inertia": 1e-4, "gear_ratio": 1e12}, "joints[0].gear_ratio",
         "out of range for a gear ratio"),
        ({"rotor_inertia": 1e-4, "gear_ratio": 0}, "joints[0].gear_ratio", "is below 0.001"),
        ({"friction": {"coulomb": 1.0, "smooth": 1e-300}}, "joints[0].friction.smooth",
         "is below 1e-09"),
    ]:
        document = base_document()
        document["joints"][0].update(entries)
        with pytest.raises(RobotSpecError, match=problem) as info:
            _load(tmp_path, document)
        assert f": {key}: " in str(info.value)
    document = base_document()   # a signed gear ratio (PUMA 560's) stays valid
    document["joints"][0].update({"rotor_inertia": 2e-4, "gear_ratio": -62.6111})
    _, robot = _load(tmp_path, document)
    assert float(robot.joints[0].armature) == pytest.approx(2e-4 * 62.6111**2, rel=1e-12)


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(value=NUMBERS)
def test_a_payload_mass_is_in_range_or_a_study_error(tmp_path, value):
    from sim.sweep.study import StudyError, parse_study

    study = {"name": "t", "robot": "planar2", "seed": 1, "samples": 2, "duration": 0.1,
             "dt": 1e-3, "payload": {"parameter": "m2", "mass": {"values": [value]}}}
    try:
        parsed = parse_study(study, "s.toml")
    except StudyError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("s.toml: payload.mass"), exc
        return
    mass = parsed.payload.values[0]
    assert 0 <= mass <= LIMITS["mass"], value
