"""Every numeric option of every command refuses bad values before any work (issue 34).

The cases are generated from the click command definitions, so that a new option is
covered without editing this file: each numeric option (a :class:`FiniteFloat`, an
integer range, or a comma-separated list) gets non-finite, negative or below-range,
huge, empty and wrongly typed values; each must exit with status 1 or 2 and one line
``Error: ...`` naming the option, no traceback, and nothing written. Every numeric option
must declare both bounds (a huge value is refused by its range, not met by numpy).
"""

from __future__ import annotations

import math
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from descriptions import base_document, dumps

from codegen.cli import main
from codegen.cli.values import FiniteFloat, float_list


def _numeric(param: click.Parameter) -> bool:
    return isinstance(param, click.Option) and (
        isinstance(param.type, (FiniteFloat, click.types._NumberParamTypeBase))
        or param.callback is float_list)


NUMERIC = [(name, param) for name, command in sorted(main.commands.items())
           for param in command.params if _numeric(param)]


def _bad_values(param: click.Option) -> list[str]:
    """Values ``param`` must refuse, from its type's declared range."""
    bad = ["nan", "inf", "-inf", "", "abc", "1,,2" if param.callback is float_list else "1,2"]
    if param.callback is float_list:
        return [*bad, ",", "1,nan", "1,x", "1e308", "1,-1e308"]
    low, high = param.type.min, param.type.max
    integer = isinstance(param.type, click.IntRange)
    if integer:
        bad += ["1.5", str(high + 1), str(10**30), str(low - 1)]
    else:
        bad += ["1e308", "-1e308", f"{high * 10 + 1:g}",
                f"{low:g}" if param.type.min_open else f"{low - 1 - abs(low):g}"]
    return bad


CASES = [pytest.param(name, param.opts[0], value, id=f"{name} {param.opts[0]} {value!r}")
         for name, param in NUMERIC for value in _bad_values(param)]


def test_every_command_with_numbers_is_generated():
    """The generator sees the options the issue names (and so every new one)."""
    seen = {(name, param.opts[0]) for name, param in NUMERIC}
    for expected in [("cache", "--prune-older-than"), ("excite", "--period"),
                     ("excite", "--rate"), ("excite", "--periods"), ("excite", "--seed"),
                     ("identify", "--regularization"), ("identify", "--cutoff"),
                     ("show", "--q"), ("paper", "--dt"), ("sweep", "--workers")]:
        assert expected in seen


@pytest.mark.parametrize(("name", "param"), NUMERIC, ids=[f"{n} {p.opts[0]}" for n, p in NUMERIC])
def test_every_numeric_option_has_both_bounds(name, param):
    if param.callback is float_list:
        return   # lists: finiteness here, each command's range where it knows the robot
    low, high = param.type.min, param.type.max
    assert low is not None and high is not None, f"{name} {param.opts[0]}: declare min and max"
    assert math.isfinite(low) and math.isfinite(high) and low < high


@pytest.fixture
def scratch(tmp_path: Path, monkeypatch) -> Path:
    (tmp_path / "file").write_text("a file\n")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("KANEGEN_CACHE", str(tmp_path / "cache"))
    return tmp_path


def _arguments(command: click.Command, scratch: Path) -> list[str]:
    """Valid values of the command's required arguments (a shipped robot, a file)."""
    values = []
    for param in command.params:
        if isinstance(param, click.Argument) and param.required:
            values.append(str(scratch / "file") if isinstance(param.type, click.Path)
                          else "planar2")
    return values


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize(("name", "option", "value"), CASES)
def test_bad_numeric_value_is_one_line_and_no_work(scratch, name, option, value):
    before = _tree(scratch)
    argv = [name, option, value, *_arguments(main.commands[name], scratch)]
    result = CliRunner().invoke(main, argv)
    assert result.exit_code in (1, 2), (result.exit_code, result.output)
    assert isinstance(result.exception, SystemExit), result.exception
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: "), result.output
    assert f"'{option}'" in lines[0], lines[0]
    assert _tree(scratch) == before, sorted(_tree(scratch) - before)


@pytest.mark.parametrize(("q", "message"), [
    ("0,1e300", "slider: 1e+300 m is beyond ±1000 m"),
    ("-2e4,0", "shoulder: -20000 rad is beyond ±10000 rad"),
])
def test_show_refuses_a_configuration_out_of_range(scratch, q, message):
    """A huge prismatic (or revolute) q is named, with its joint and unit."""
    (scratch / "tiny.toml").write_text(dumps(base_document()))
    result = CliRunner().invoke(main, ["show", "tiny.toml", "--q", q, "--out", "p.png"])
    assert result.exit_code == 2, result.output
    assert message in result.stderr and "'--q'" in result.stderr, result.stderr
    assert not (scratch / "p.png").exists()


@pytest.mark.parametrize(("address", "expect"), [
    ("head", "expected auto, HOST:PORT"), ("", "expected auto"), ("h:0", "1..65535"),
    ("h:65536", "1..65535"), ("http://h:1", "unknown scheme http://"), (":::", "expected"),
    ("ray://", "expected"), ("ray://h:x", "expected"),
])
def test_unparsable_ray_addresses_are_refused(address, expect):
    from sim.sweep.address import AddressError, check_address

    with pytest.raises(AddressError, match=expect):
        check_address(address)


def test_a_client_address_needs_rays_client_extra(monkeypatch):
    from sim.sweep import address

    for text in ("auto", "local", "10.0.0.1:6379", "[::1]:6379", " head-1.example:6379 "):
        assert address.check_address(text) == text.strip()
    monkeypatch.setattr(address, "_installed", lambda module: module == "ray")
    with pytest.raises(address.AddressError, match=r'pip install "ray\[client\]"'):
        address.check_address("ray://head:10001")
    monkeypatch.setattr(address, "_installed", lambda module: True)
    assert address.check_address("ray://head:10001") == "ray://head:10001"


@pytest.mark.parametrize("days", [float("nan"), float("inf"), -1.0])
def test_prune_refuses_a_non_finite_or_negative_age(tmp_path, days):
    """nan compared false with every age: it pruned every entry, fresh ones too."""
    from sim.limits import OptionError
    from sim.toolchain.prune import prune

    entry = tmp_path / "_planar2_c" / ("0" * 24)
    entry.mkdir(parents=True)
    with pytest.raises(OptionError, match="max_age_days"):
        prune(days, tmp_path)
    assert entry.is_dir()


def test_excitation_memory_estimate_bounds_writing_it(tmp_path):
    """The estimate ``excite`` refuses on is an upper bound of what evaluating and writing
    the trajectory takes (traced numpy allocations), and not a wild one."""
    import tracemalloc

    import numpy as np

    from sim.identification.commands import excitation_bytes
    from sim.identification.data import Samples, write_samples
    from sim.identification.excitation import Fourier

    n, harmonics, samples = 3, 5, 20000
    rng = np.random.default_rng(0)
    trajectory = Fourier(np.zeros(n), rng.standard_normal((n, harmonics)),
                         rng.standard_normal((n, harmonics)), 10.0)
    tracemalloc.start()
    try:
        t = np.arange(0.0, samples * 1e-3, 1e-3)
        q, qd, qdd = trajectory.evaluate(t)
        write_samples(tmp_path / "x.csv", Samples(t, q, qd, qdd, None))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    estimate = excitation_bytes(samples, n, harmonics)
    assert estimate / 8 < peak <= estimate, (peak, estimate)
