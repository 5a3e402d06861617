"""Tests of sim/toolchain/ and of the extension (templates/c/extension.c.j2 over the plain
templates/runtime/kg_extension.h) on a hand-written toy (the cache's hostile cases are in
tests/test_build_cache.py)."""

from __future__ import annotations

import dataclasses
import inspect
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from codegen.emit.context import Context
from codegen.manifest import Argument, Function, Manifest, ManifestError, Parameter
from codegen.templating import render, runtime_text
from sim import toolchain
from sim.toolchain import (
    CompilationFailed,
    CompilerUnavailable,
    compile_shared,
)

TOY_H = """\
#ifndef TOY_H
#define TOY_H
void toy_mass_matrix(const double *q, const double *p, double *out);
void toy_bias(const double *q, const double *qd, const double *p, double *out);
void toy_energy(const double *q, const double *qd, double *out);
#endif
"""

TOY_C = """\
#include <math.h>
#include "toy.h"

void toy_mass_matrix(const double *q, const double *p, double *out)
{
    double c = cos(q[1]);
    out[0] = p[0] + 2.0 * p[1] * c;
    out[1] = p[2] + p[1] * c;
    out[2] = out[1];
    out[3] = p[2] + SCALE * q[0];
}

void toy_bias(const double *q, const double *qd, const double *p, double *out)
{
    out[0] = -p[1] * sin(q[1]) * qd[1] * (2.0 * qd[0] + qd[1]);
    out[1] = p[1] * sin(q[1]) * qd[0] * qd[0];
}

void toy_energy(const double *q, const double *qd, double *out)
{
    out[0] = 0.5 * (qd[0] * qd[0] + qd[1] * qd[1]) + q[0] * q[1];
}
"""

DEFAULTS = (1.5, 0.25, 0.75)
#: Against the numpy references: the C fuses multiply-adds (-ffp-contract=fast), so entries
#: that cancel to ~1e-3 differ from numpy's by ~1e-14 relative; absolute 1e-14 on O(1) terms.
CLOSE = {"rtol": 1e-14, "atol": 1e-14}
PARAM_NAMES = ("m1", "l1", "g")


def toy_c(scale: float = 0.0) -> str:
    return f"#define SCALE {scale!r}\n" + TOY_C


def toy_spec(params: bool = True) -> Manifest:
    """The toy's manifest; without ``params``, p is an ordinary required input."""
    q, qd, p = Argument("q", (2,)), Argument("qd", (2,)), Argument("p", (3,))
    return Manifest(
        robot="toy",
        functions=(
            Function("mass_matrix", "toy_mass_matrix", "Toy mass matrix M(q).", (q, p),
                     Argument("M", (2, 2))),
            Function("bias", "toy_bias", 'Toy "bias" forces C(q, qd) qd.', (q, qd, p),
                     Argument("h", (2,))),
            Function("energy", "toy_energy", "Toy scalar energy.", (q, qd), Argument("E", ())),
        ),
        parameters=tuple(Parameter(n, v) for n, v in zip(PARAM_NAMES, DEFAULTS, strict=True))
        if params else (),
    ).validate()


def render_extension(manifest: Manifest, module: str) -> str:
    return render("c/extension.c.j2", Context(manifest, module=module, header="toy.h"))


def toy_sources(module: str = "_toy_c", params: bool = True) -> list:
    """The toy's extension source (rendered as the generator does) and its C."""
    return [toolchain.SourceText(f"{module}.c", render_extension(toy_spec(params), module)),
            "toy.c"]


def build_extension(directory: Path, module: str = "_toy_c", params: bool = True, **options):
    return toolchain.build_extension(directory, module, toy_sources(module, params), **options)


def ensure_built(directory: Path, module: str = "_toy_c", params: bool = True, **options):
    return toolchain.ensure_built(directory, module, toy_sources(module, params), **options)


def ref_mass_matrix(q, p, scale=0.0):
    q, p = np.asarray(q, float), np.asarray(p, float)
    c = np.cos(q[..., 1])
    m01 = p[..., 2] + p[..., 1] * c
    rows = [
        [p[..., 0] + 2.0 * p[..., 1] * c, m01],
        [m01, p[..., 2] + scale * q[..., 0]],
    ]
    shape = np.broadcast_shapes(q.shape[:-1], p.shape[:-1])
    return np.stack([np.stack([np.broadcast_to(x, shape) for x in r], -1) for r in rows], -2)


def ref_bias(q, qd, p):
    s = np.sin(q[..., 1])
    a = -p[..., 1] * s * qd[..., 1] * (2.0 * qd[..., 0] + qd[..., 1])
    b = p[..., 1] * s * qd[..., 0] ** 2
    return np.stack(np.broadcast_arrays(a, b), -1)


def ref_energy(q, qd):
    return 0.5 * (qd[..., 0] ** 2 + qd[..., 1] ** 2) + q[..., 0] * q[..., 1]


def write_toy(directory: Path, scale: float = 0.0) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "toy.h").write_text(TOY_H)
    (directory / "toy.c").write_text(toy_c(scale))
    (directory / "kg_extension.h").write_text(runtime_text("kg_extension.h"))  # as in a package
    return directory


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    path = tmp_path_factory.mktemp("kanegen_cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(toolchain.CACHE_ENV, str(path))
        mp.delenv(toolchain.CC_ENV, raising=False)
        yield path


@pytest.fixture(autouse=True)
def _cache_env(cache_dir, monkeypatch):
    monkeypatch.setenv(toolchain.CACHE_ENV, str(cache_dir))
    monkeypatch.delenv(toolchain.CC_ENV, raising=False)


@pytest.fixture(scope="session")
def toy_dir(tmp_path_factory):
    return write_toy(tmp_path_factory.mktemp("generated") / "toy")


@pytest.fixture(scope="session")
def ext(toy_dir, cache_dir):
    return build_extension(toy_dir)


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


# ---------------------------------------------------------------------------
# Values
# ---------------------------------------------------------------------------


def test_single_call(ext, rng):
    q, qd, p = rng.normal(size=2), rng.normal(size=2), rng.normal(size=3)
    m = ext.mass_matrix(q, p=p)
    assert m.shape == (2, 2) and m.dtype == np.float64
    np.testing.assert_allclose(m, ref_mass_matrix(q, p), **CLOSE)
    np.testing.assert_allclose(ext.bias(q, qd, p=p), ref_bias(q, qd, p), **CLOSE)
    e = ext.energy(q, qd)
    assert e.shape == ()
    np.testing.assert_allclose(e, ref_energy(q, qd), **CLOSE)


def test_batched_call(ext, rng):
    q, qd, p = rng.normal(size=(7, 2)), rng.normal(size=(7, 2)), rng.normal(size=(7, 3))
    m = ext.mass_matrix(q, p=p)
    assert m.shape == (7, 2, 2)
    np.testing.assert_allclose(m, ref_mass_matrix(q, p), **CLOSE)
    np.testing.assert_allclose(ext.bias(q, qd, p=p), ref_bias(q, qd, p), **CLOSE)
    np.testing.assert_allclose(ext.energy(q, qd), ref_energy(q, qd), **CLOSE)


def test_multidimensional_batch(ext, rng):
    q, qd = rng.normal(size=(3, 4, 5, 2)), rng.normal(size=(3, 4, 5, 2))
    p = rng.normal(size=(3, 4, 5, 3))
    b = ext.bias(q, qd, p=p)
    assert b.shape == (3, 4, 5, 2)
    np.testing.assert_allclose(b, ref_bias(q, qd, p), **CLOSE)
    assert ext.energy(q, qd).shape == (3, 4, 5)


def test_shared_inputs_across_batch(ext, rng):
    q, qd, p = rng.normal(size=(200, 2)), rng.normal(size=2), rng.normal(size=3)
    np.testing.assert_allclose(ext.mass_matrix(q, p=p), ref_mass_matrix(q, p), **CLOSE)
    np.testing.assert_allclose(ext.bias(q, qd, p=p), ref_bias(q, qd, p), **CLOSE)
    # batch taken from p when q is shared
    q1, pb = rng.normal(size=2), rng.normal(size=(6, 3))
    m = ext.mass_matrix(q1, p=pb)
    assert m.shape == (6, 2, 2)
    np.testing.assert_allclose(m, ref_mass_matrix(q1, pb), **CLOSE)


def test_out_filled_in_place(ext, rng):
    q, p = rng.normal(size=(5, 2)), rng.normal(size=3)
    out = np.full((5, 2, 2), -1.0)
    res = ext.mass_matrix(q, p=p, out=out)
    assert res is out
    np.testing.assert_allclose(out, ref_mass_matrix(q, p), **CLOSE)
    out1 = np.empty(2)
    assert ext.bias(q[0], q[1], p=p, out=out1) is out1
    np.testing.assert_allclose(out1, ref_bias(q[0], q[1], p), **CLOSE)
    assert ext.energy(q[0], q[1], out=None).shape == ()


def test_default_parameters(ext, rng):
    q = rng.normal(size=(4, 2))
    expected = ref_mass_matrix(q, np.array(DEFAULTS))
    np.testing.assert_allclose(ext.mass_matrix(q), expected, **CLOSE)
    np.testing.assert_allclose(ext.mass_matrix(q, p=None), expected, **CLOSE)
    np.testing.assert_allclose(ext.mass_matrix(q=q), expected, **CLOSE)
    assert ext.PARAM_DEFAULTS == DEFAULTS
    assert ext.PARAM_NAMES == PARAM_NAMES


def test_named_parameters_equal_p(ext, rng):
    q, qd = rng.normal(size=(5, 2)), rng.normal(size=2)
    p = np.array([70.0, DEFAULTS[1], 9.81])  # l1 left at its default
    m = ext.mass_matrix(q, m1=70.0, g=9.81)
    np.testing.assert_array_equal(m, ext.mass_matrix(q, p=p))
    np.testing.assert_allclose(m, ref_mass_matrix(q, p), **CLOSE)
    all_named = dict(zip(PARAM_NAMES, p.tolist(), strict=True))
    np.testing.assert_array_equal(ext.bias(q, qd, **all_named), ext.bias(q, qd, p=p))
    # with the inputs by keyword, p=None, out=, ints and numpy scalars
    out = np.empty(2)
    res = ext.bias(qd=qd, q=q[0], l1=np.float32(0.5), m1=2, p=None, out=out)
    assert res is out
    np.testing.assert_allclose(out, ref_bias(q[0], qd, np.array([2.0, 0.5, DEFAULTS[2]])))
    # the defaults are untouched by an earlier call with named parameters
    np.testing.assert_array_equal(ext.mass_matrix(q), ext.mass_matrix(q, p=np.array(DEFAULTS)))
    # non-finite values propagate like any other input
    assert np.isnan(ext.mass_matrix(q[0], m1=float("nan"))[0, 0])


def test_named_parameters_in_threads(ext, rng):
    q = rng.normal(size=(100, 2))
    values = rng.normal(size=(8, 3))

    def work(v):
        named = dict(zip(PARAM_NAMES, v.tolist(), strict=True))
        return [ext.mass_matrix(q, **named) for _ in range(50)]

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(work, values))
    for v, res in zip(values, results, strict=True):
        for m in res:
            np.testing.assert_array_equal(m, ext.mass_matrix(q, p=v))


def test_keyword_inputs(ext, rng):
    q, qd, p = rng.normal(size=2), rng.normal(size=2), rng.normal(size=3)
    expected = ref_bias(q, qd, p)
    np.testing.assert_allclose(ext.bias(p=p, qd=qd, q=q), expected, **CLOSE)
    np.testing.assert_allclose(ext.bias(q, p=p, qd=qd), expected, **CLOSE)


def test_array_likes_accepted(ext):
    q, p = [0.3, -0.2], [1, 2, 3]
    np.testing.assert_allclose(ext.mass_matrix(q, p=p), ref_mass_matrix(q, p), **CLOSE)
    np.testing.assert_allclose(
        ext.mass_matrix((0.3, -0.2), p=np.array(p, np.int64)), ref_mass_matrix(q, p), rtol=1e-14
    )
    q32 = np.array([[0.3, -0.2]] * 3, dtype=np.float32)
    np.testing.assert_allclose(
        ext.mass_matrix(q32, p=p), ref_mass_matrix(q32.astype(float), p), rtol=1e-14
    )
    # non-contiguous and byte-swapped arrays are copied, not rejected
    qs = np.asfortranarray(np.arange(12.0).reshape(6, 2))[::2]
    np.testing.assert_allclose(ext.mass_matrix(qs, p=p), ref_mass_matrix(qs, p), **CLOSE)
    qb = np.array([0.3, -0.2], dtype=">f8")
    np.testing.assert_allclose(ext.mass_matrix(qb, p=p), ref_mass_matrix(q, p), **CLOSE)


def test_nan_and_inf_propagate(ext):
    m = ext.mass_matrix([np.nan, 0.0], p=[1.0, 2.0, 3.0])
    assert np.isnan(m[1, 1]) and np.isfinite(m[0, 0])
    e = ext.energy([0.0, 0.0], [np.inf, 0.0])
    assert np.isinf(e)
    b = ext.bias([[0.0, np.nan], [0.0, 0.1]], [1.0, 1.0], p=[1.0, 1.0, 1.0])
    assert np.isnan(b[0]).all() and np.isfinite(b[1]).all()


def test_empty_batch(ext):
    m = ext.mass_matrix(np.empty((0, 2)))
    assert m.shape == (0, 2, 2)


def test_threads_match_serial(ext, rng):
    qs = [rng.normal(size=(n, 2)) for n in (1, 10, 65, 1000, 5000) for _ in range(4)]
    p = rng.normal(size=3)
    serial = [ext.mass_matrix(q, p=p) for q in qs]
    barrier = threading.Barrier(4)

    def work(i):
        barrier.wait()
        return [ext.mass_matrix(q, p=p) for q in qs[i::4] * 20]

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(work, range(4)))
    for i, res in enumerate(results):
        expected = serial[i::4] * 20
        for a, b in zip(res, expected, strict=True):
            np.testing.assert_array_equal(a, b)


def test_signature_and_docs(ext):
    sig = inspect.signature(ext.mass_matrix)
    assert str(sig) == "(q, *, m1=1.5, l1=0.25, g=0.75, p=None, out=None, threads=None)"
    kinds = {name: par.kind for name, par in sig.parameters.items()}
    assert kinds.pop("q") is inspect.Parameter.POSITIONAL_OR_KEYWORD
    assert set(kinds.values()) == {inspect.Parameter.KEYWORD_ONLY}
    assert [sig.parameters[n].default for n in PARAM_NAMES] == list(DEFAULTS)
    assert list(inspect.signature(ext.bias).parameters) == ["q", "qd", *PARAM_NAMES, "p", "out",
                                                            "threads"]
    assert str(inspect.signature(ext.energy)) == "(q, qd, *, out=None, threads=None)"
    assert 'Toy "bias" forces' in ext.bias.__doc__
    assert "l1 : float, default 0.25" in ext.mass_matrix.__doc__
    assert "NaN" in ext.__doc__ and "PARAM_NAMES" in ext.__doc__


# ---------------------------------------------------------------------------
# Errors
# ---------------------------------------------------------------------------


def test_wrong_input_shape(ext):
    with pytest.raises(
        ValueError,
        match=r"mass_matrix: q must have shape \(2,\) "
        r"or \(\.\.\., 2\), got \(3,\)",
    ):
        ext.mass_matrix(np.zeros(3))
    with pytest.raises(ValueError, match=r"bias: p must have shape \(3,\).*got \(4, 2\)"):
        ext.bias(np.zeros(2), np.zeros(2), p=np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"energy: qd .*got \(\)"):
        ext.energy(np.zeros(2), 1.0)


def test_mismatched_batch_shapes(ext):
    with pytest.raises(
        ValueError,
        match=r"bias: batch shape of qd is \(4,\) but q "
        r"has batch shape \(3,\)",
    ):
        ext.bias(np.zeros((3, 2)), np.zeros((4, 2)), p=np.zeros(3))
    with pytest.raises(ValueError, match=r"mass_matrix: batch shape of p"):
        ext.mass_matrix(np.zeros((3, 2)), p=np.zeros((1, 3)))
    with pytest.raises(ValueError, match=r"energy: batch shape of qd is \(3, 1\)"):
        ext.energy(np.zeros((3, 2)), np.zeros((3, 1, 2)))


def test_bad_out(ext):
    q = np.zeros((5, 2))
    with pytest.raises(TypeError, match=r"mass_matrix: out must have dtype float64"):
        ext.mass_matrix(q, out=np.zeros((5, 2, 2), np.float32))
    with pytest.raises(TypeError, match=r"mass_matrix: out must be a numpy.ndarray"):
        ext.mass_matrix(q, out=[[0.0] * 2] * 2)
    with pytest.raises(
        ValueError,
        match=r"mass_matrix: out must have shape "
        r"\(5, 2, 2\), got \(5, 4\)",
    ):
        ext.mass_matrix(q, out=np.zeros((5, 4)))
    with pytest.raises(ValueError, match=r"mass_matrix: out must be a C-contiguous"):
        ext.mass_matrix(q, out=np.zeros((5, 2, 4))[..., ::2])
    with pytest.raises(ValueError, match=r"mass_matrix: out must be a C-contiguous"):
        ext.mass_matrix(q, out=np.zeros((2, 2, 5)).transpose(2, 1, 0))
    ro = np.zeros((5, 2, 2))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match=r"mass_matrix: out must be writable"):
        ext.mass_matrix(q, out=ro)
    buf = np.zeros(4)
    with pytest.raises(ValueError, match=r"energy: out must have shape \(\)"):
        ext.energy(buf[:2], buf[2:], out=buf)
    shared = np.zeros(2)
    with pytest.raises(ValueError, match=r"bias: out must not share memory with input qd"):
        ext.bias(np.zeros(2), shared, p=np.zeros(3), out=shared)


def test_bad_arguments(ext):
    with pytest.raises(TypeError, match=r"bias\(\) missing required argument 'qd'"):
        ext.bias(np.zeros(2), p=np.zeros(3))
    with pytest.raises(TypeError, match=r"mass_matrix\(\) takes at most 1 positional"):
        ext.mass_matrix(np.zeros(2), np.zeros(3), np.zeros(4))
    with pytest.raises(TypeError, match=r"energy\(\) got an unexpected keyword argument 'p'"):
        ext.energy(np.zeros(2), np.zeros(2), p=np.zeros(3))
    with pytest.raises(TypeError, match=r"mass_matrix\(\) got multiple values for argument 'q'"):
        ext.mass_matrix(np.zeros(2), q=np.zeros(2))
    with pytest.raises(TypeError, match=r"mass_matrix: p could not be converted"):
        ext.mass_matrix(np.zeros(2), p=object())
    with pytest.raises(TypeError, match=r"mass_matrix: q could not be converted.*'safe'"):
        ext.mass_matrix("ab")  # strings are refused, not parsed
    with pytest.raises(TypeError, match=r"energy: q could not be converted"):
        ext.energy(np.zeros(2, complex), np.zeros(2))


def test_positional_p_rejected(ext):
    with pytest.raises(
        TypeError,
        match=r"mass_matrix\(\) takes at most 1 positional argument \(2 given\); "
        r"p and the parameters are keyword-only",
    ):
        ext.mass_matrix(np.zeros(2), np.zeros(3))
    with pytest.raises(TypeError, match=r"bias\(\) takes at most 2 positional arguments"):
        ext.bias(np.zeros(2), np.zeros(2), None)


def test_parameter_keyword_errors(ext):
    q = np.zeros(2)
    with pytest.raises(TypeError, match=r"mass_matrix: give the parameters either as p or by name"):
        ext.mass_matrix(q, p=np.ones(3), m1=1.0)
    with pytest.raises(TypeError, match=r"bias: give the parameters either as p or by name"):
        ext.bias(q, q, g=1.0, p=[1.0, 2.0, 3.0])
    with pytest.raises(
        TypeError,
        match=r"mass_matrix\(\) got an unexpected keyword argument 'mass' "
        r"\(accepted: q, m1, l1, g, p, out, threads\)",
    ):
        ext.mass_matrix(q, mass=1.0)
    with pytest.raises(
        TypeError, match=r"mass_matrix: parameter 'l1' must be a real number.*got str"
    ) as info:
        ext.mass_matrix(q, l1="0.5")
    assert isinstance(info.value.__cause__, TypeError)
    with pytest.raises(TypeError, match=r"bias: parameter 'g' must be a real number.*got list"):
        ext.bias(q, q, g=[9.81])
    with pytest.raises(TypeError, match=r"parameter 'm1' must be a real number.*got NoneType"):
        ext.mass_matrix(q, m1=None)
    with pytest.raises(OverflowError, match=r"mass_matrix: parameter 'm1' could not be converted"):
        ext.mass_matrix(q, m1=10**400)
    # functions without p take no parameter keywords
    with pytest.raises(
        TypeError,
        match=r"energy\(\) got an unexpected keyword argument 'm1' "
              r"\(accepted: q, qd, out, threads\)",
    ):
        ext.energy(q, q, m1=1.0)


def test_spec_without_parameters(toy_dir, rng):
    mod = build_extension(toy_dir, "_toy_noparams", params=False)
    assert mod.PARAM_NAMES == () and mod.PARAM_DEFAULTS == ()
    assert str(inspect.signature(mod.mass_matrix)) == "(q, p, *, out=None, threads=None)"
    q, p = rng.normal(size=(3, 2)), rng.normal(size=3)
    np.testing.assert_allclose(mod.mass_matrix(q, p), ref_mass_matrix(q, p), **CLOSE)
    with pytest.raises(TypeError, match=r"mass_matrix\(\) missing required argument 'p'"):
        mod.mass_matrix(q)
    with pytest.raises(
        TypeError, match=r"unexpected keyword argument 'm1' \(accepted: q, p, out, threads\)"
    ):
        mod.mass_matrix(q, p, m1=1.0)


def test_manifest_validation():
    spec = toy_spec()
    with pytest.raises(ManifestError, match="p has size 3 but there are 1 parameters"):
        dataclasses.replace(spec, parameters=spec.parameters[:1]).validate()
    with pytest.raises(ManifestError, match="not a valid C and Python identifier"):
        dataclasses.replace(spec, robot="bad-name").validate()
    with pytest.raises(ManifestError, match="finite"):
        dataclasses.replace(spec, parameters=(*spec.parameters[:2], Parameter("g", np.nan))
                            ).validate()
    for names, message in [
        (("m1", "m1", "g"), "duplicate parameter names"),
        (("m1", "l-1", "g"), "not a valid C and Python identifier"),
        (("m1", "lambda", "g"), "not a valid C and Python identifier"),
        (("m1", "qd", "g"), "'qd' clashes"),
        (("m1", "p", "g"), "'p' clashes"),
        (("out", "l1", "g"), "'out' clashes"),
    ]:
        params = tuple(Parameter(n, 1.0) for n in names)
        with pytest.raises(ManifestError, match=message):
            dataclasses.replace(spec, parameters=params).validate()


def test_manifest_round_trips_through_json():
    spec = toy_spec()
    assert Manifest.from_json(spec.to_json()) == spec
    assert spec.function("energy").output.size == 1
    assert spec.function("mass_matrix").output.size == 4
    with pytest.raises(ManifestError, match="malformed"):
        Manifest.from_json('{"robot": "toy", "functions": [{"name": "f"}]}')


# ---------------------------------------------------------------------------
# Building and caching
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("params", [True, False])
def test_extension_source_compiles_without_warnings(toy_dir, tmp_path, params):
    ext_c = tmp_path / "ext.c"
    ext_c.write_text(render_extension(toy_spec(params), "_toy_strict"))
    (tmp_path / "kg_extension.h").write_text(runtime_text("kg_extension.h"))
    compile_shared(
        [ext_c],
        tmp_path / "ext.so",
        include_dirs=[tmp_path, toy_dir, *toolchain.python_include_dirs()],
        cflags=[
            "-std=c99",
            "-O2",
            "-fPIC",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-Wshadow",
            "-Wstrict-prototypes",
        ],
    )
    # and the toy "generated" file passes the strict flags required of it
    compile_shared(
        [toy_dir / "toy.c"],
        tmp_path / "toy.so",
        cflags=[*toolchain.STRICT_FLAGS, "-fPIC"],
        extra_flags=["-lm"],
    )


def test_cache_reused_and_invalidated(tmp_path, ext):
    src = write_toy(tmp_path / "toy")
    first = ensure_built(src)
    # same sources as the session build (other folder): cache hit, no compile
    assert first.path == ext.__kanegen_build__.path
    assert not first.compiled
    mtime = first.path.stat().st_mtime_ns
    again = ensure_built(src)
    assert again.path == first.path and not again.compiled
    assert first.path.stat().st_mtime_ns == mtime

    write_toy(src, scale=2.0)  # change the generated source
    changed = build_extension(src)
    info = changed.__kanegen_build__
    assert info.compiled and info.path != first.path and info.key != first.key
    q, p = np.array([0.5, 0.1]), np.array(DEFAULTS)
    np.testing.assert_allclose(changed.mass_matrix(q), ref_mass_matrix(q, p, 2.0), **CLOSE)
    np.testing.assert_allclose(ext.mass_matrix(q), ref_mass_matrix(q, p), **CLOSE)
    assert build_extension(src) is changed
    assert first.path.stat().st_mtime_ns == mtime
    assert str(info.path).startswith(os.environ[toolchain.CACHE_ENV])


def test_concurrent_builds(tmp_path):
    src = write_toy(tmp_path / "toy", scale=3.0)
    cache = tmp_path / "cache"
    with ThreadPoolExecutor(3) as pool:
        infos = list(
            pool.map(lambda _: ensure_built(src, "_toy_conc", cache_dir=cache), range(3))
        )
    assert len({i.path for i in infos}) == 1
    leftovers = [f for f in infos[0].path.parent.iterdir() if f.name.endswith(".tmp")]
    assert leftovers == []
    mod = build_extension(src, "_toy_conc", cache_dir=cache)
    assert not mod.__kanegen_build__.compiled
    assert mod.mass_matrix([1.0, 0.0])[1, 1] == pytest.approx(DEFAULTS[2] + 3.0)


def test_bogus_compiler_argument(toy_dir, tmp_path):
    with pytest.raises(CompilerUnavailable, match="not found"):
        build_extension(
            toy_dir, "_toy_nocc", cc="/nonexistent/cc-kanegen", cache_dir=tmp_path
        )


def test_bogus_compiler_env(toy_dir, tmp_path, monkeypatch):
    monkeypatch.setenv(toolchain.CC_ENV, "no-such-compiler-kanegen -O2")
    with pytest.raises(CompilerUnavailable) as info:
        ensure_built(toy_dir, "_toy_nocc", cache_dir=tmp_path)
    assert info.value.cmd[0] == "no-such-compiler-kanegen"


def test_failing_compiler_reports_stderr(tmp_path):
    src = write_toy(tmp_path / "toy")
    (src / "toy.c").write_text(toy_c() + "\nthis is not C;\n")
    with pytest.raises(CompilationFailed) as info:
        build_extension(src, "_toy_broken")
    # a compiler that ran and failed is not "no compiler": no numpy fallback for it
    assert not isinstance(info.value, CompilerUnavailable)
    assert info.value.returncode != 0
    assert "error" in info.value.stderr and "toy.c" in info.value.stderr
    # the message shows the compiler's own diagnostic, not just an exit status
    first_error = next(line for line in info.value.stderr.splitlines() if "error" in line)
    assert first_error in str(info.value)
    assert not any(f.name.endswith(".tmp") for f in tmp_path.rglob("*"))
