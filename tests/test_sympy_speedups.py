"""codegen.sympy_speedups: Float.is_zero answers what SymPy's assumptions answer, and
Float's cached hash is SymPy's; installed explicitly (generate, the worker, the CLI), for
the pinned SymPy only, with an opt-out, and never by an import."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from codegen import sympy_speedups
from codegen.emit import pipeline
from codegen.emit.worker import Pending
from codegen.loaders import load_robot

REPO = Path(__file__).resolve().parents[1]


def sympy_answer(x: sp.Float) -> bool | None:
    """SymPy's own answer: its assumptions system's property, asked of ``x``."""
    return sympy_speedups.SYMPY_IS_ZERO.fget(x)


def sympys_own() -> bool:
    """Whether ``sympy.Float`` has SymPy's own is_zero and hash."""
    return ("is_zero" not in sp.Float.__dict__
            and sp.Float.__dict__["__hash__"] is sympy_speedups.SYMPY_FLOAT_HASH)


@pytest.fixture(autouse=True)
def speedups():
    """The speedups installed (tests/conftest.py installs them for the suite)."""
    sympy_speedups.install()
    assert sympy_speedups.active()
    yield
    sympy_speedups.install()


@pytest.fixture
def pristine(speedups):
    """SymPy's own Float for the test; the suite's install is back after it."""
    sympy_speedups.uninstall()
    assert sympys_own()
    yield
    sympy_speedups.uninstall()


def test_install_gives_float_the_direct_is_zero_and_the_cached_hash():
    assert isinstance(sp.Float.is_zero, property)
    assert sp.Float.is_zero.fget is sympy_speedups._float_is_zero
    assert sympy_speedups.SYMPY_IS_ZERO is sp.Basic.is_zero
    assert sp.Float.__hash__ is sympy_speedups._float_hash


def test_uninstall_gives_back_sympys_own(pristine):
    assert sp.Float.is_zero is sp.Basic.is_zero
    assert sp.Float.__hash__ is sympy_speedups.SYMPY_FLOAT_HASH
    assert sympy_speedups.install() is True and sympy_speedups.install() is False


def test_importing_kanegen_changes_nothing_in_sympy():
    """Every codegen module, the CLI and the simulation imported in a fresh interpreter
    leave sympy.Float as SymPy defines it (the issue's one-liner among them)."""
    names = sorted(".".join(p.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
                   for p in (REPO / "codegen").rglob("*.py") if p.name != "__main__.py")
    code = ("import json, sympy\nown = dict(sympy.Float.__dict__)\n"
            + "".join(f"import {name}\n" for name in [*names, "sim", "sim.simulate"])
            + "print(json.dumps([sympy.Float.__dict__.get(k) is own.get(k)"
              " for k in ('is_zero', '__hash__')] + [str(sympy.Float.__hash__)]))")
    env = os.environ | {"PYTHONPATH": str(REPO)}
    env.pop(sympy_speedups.OPT_OUT, None)
    result = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    same_is_zero, same_hash, printed = json.loads(result.stdout.splitlines()[-1])
    assert same_is_zero and same_hash
    assert printed.startswith("<function Float.__hash__ at ")   # SymPy's, by its name


def test_generate_installs_them_for_the_time_of_its_call(pristine, monkeypatch, tmp_path):
    seen = []

    class Stop(Exception):
        pass

    def derive(robot):
        seen.append(sympy_speedups.active())
        raise Stop

    monkeypatch.setattr(pipeline, "derive", derive)
    with pytest.raises(Stop):
        pipeline.generate(load_robot("planar2"), tmp_path)
    assert seen == [True] and sympys_own()
    with sympy_speedups.installed() as active:   # an outer install stays
        with pytest.raises(Stop):
            pipeline.generate(load_robot("planar2"), tmp_path)
        assert active and sympy_speedups.active()
    assert seen == [True, True] and sympys_own()
    assert not (tmp_path / "planar2").exists()


def test_the_worker_process_installs_them():
    assert Pending(sympy_speedups.active, in_worker=True).result() is True


def test_skipped_on_another_sympy_version(pristine, monkeypatch):
    monkeypatch.setattr(sp, "__version__", "1.13.3")
    assert not sympy_speedups.applicable()
    assert sympy_speedups.install() is False and sympys_own()
    with sympy_speedups.installed() as active:
        assert active is False and sympys_own()
    x = sp.Float(0.25)   # SymPy's own answers, its speed only
    assert x.is_zero is False and hash(x) == hash(0.25)


def test_the_pin_is_pyprojects():
    dependencies = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "dependencies"]
    assert f"sympy=={sympy_speedups.PINNED}" in dependencies
    assert sp.__version__ == sympy_speedups.PINNED   # the suite runs the pinned SymPy


@pytest.mark.parametrize(("value", "opted_out"), [("1", True), ("yes", True), ("0", False),
                                                  ("", False)])
def test_opt_out_by_the_environment(pristine, monkeypatch, value, opted_out):
    monkeypatch.setenv(sympy_speedups.OPT_OUT, value)
    assert sympy_speedups.install() is (not opted_out)
    assert sympys_own() is opted_out


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_the_same_answer_as_sympy_for_any_float(value):
    x = sp.Float(value)
    if not isinstance(x, sp.Float):   # SymPy's own singletons (none for finite floats)
        return
    assert x.is_zero is sympy_answer(x) is (value == 0.0)


def test_floats_of_arithmetic_and_other_assumptions_unchanged():
    a, b = sp.Float(0.1), sp.Float(-0.3)
    for x in (a * 3 + b, a - a, b * b, sp.Float(-0.0), sp.Float(5e-324), sp.Float(1e308)):
        assert x.is_zero is sympy_answer(x)
        v = float(x)   # the other facts, asked first after is_zero, against the value
        assert (x.is_positive, x.is_negative, x.is_nonzero) == (v > 0, v < 0, v != 0)
        assert x.is_real is True and x.is_finite is True
    assert (a - a).is_zero and not math.isnan(float(a - a))
    s = sp.Symbol("s", real=True)
    assert (sp.Float(2.0) * s).is_zero is None and (sp.Float(0.0) * s) == 0


@given(st.floats(allow_nan=False))
def test_the_cached_hash_is_sympys(value):
    x = sp.Float(value)
    if not isinstance(x, sp.Float):   # infinities are SymPy's singletons
        return
    expected = sympy_speedups.SYMPY_FLOAT_HASH(x)
    assert hash(x) == expected == hash(x)   # computed, then cached
    assert hash(sp.Float(value)) == expected and {x: 1}[sp.Float(value)] == 1
    if value == int(value) and abs(value) < 2 ** 53:   # equal numbers, equal hashes
        assert hash(x) == hash(float(value))
