"""The SIMD batches of the compiled extension (``<robot>_simd.h``) against the scalar C.

The reference is the same package built with ``KANEGEN_SIMD=0`` (the scalar loop over
``<robot>.c``, as before SIMD existed): every function of every shipped robot, at
random states, for batch sizes around the lane width W (tails), 1000, and 10⁵ for
panda. The two builds may contract multiply-adds differently, so the bound is 1e-13
relative to the output's largest entry, not bitwise. Threads: any thread count gives
bitwise the same result. ``KANEGEN_SIMD=0`` is part of the build key and gives a
module without lanes (``SIMD_WIDTH == 1``).
"""

from __future__ import annotations

import functools
import importlib

import numpy as np
import pytest
from conftest import SHIPPED

from codegen.gains import BASELINES
from codegen.task_gains import TASK_LAWS
from sim import toolchain
from sim.loader import build_extension, imported_extension, read_manifest
from sim.toolchain.key import cpuinfo

RTOL = 1e-13


def expected_width() -> int:
    """W from the CPU's flags, as kg_simd.h chooses it under -march=native."""
    flags = set((cpuinfo(("flags",)) or "").split())
    if "avx512f" in flags:
        return 8
    if "avx" in flags:
        return 4
    return 2 if "sse2" in flags or cpuinfo(("Features",)) else 1


@functools.cache
def modules(name: str):
    """(SIMD module, scalar module) of a shipped robot."""
    package = importlib.import_module(f"generated.{name}")
    if package.BACKEND != "c":
        pytest.skip("no C compiler")
    return package.PACKAGE.c, scalar_module(name)


def scalar_module(name: str):
    package = importlib.import_module(f"generated.{name}")
    folder = package.PACKAGE.folder
    with pytest.MonkeyPatch.context() as env:
        env.setenv(toolchain.SIMD_ENV, "0")
        return build_extension(folder, imported_extension(read_manifest(folder)))


def random_inputs(manifest, f, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Batched inputs of ``f`` (the runtime parameters left at their defaults)."""
    dof, args = manifest.dof, []
    for a in f.inputs:
        if a.name == "p" and manifest.parameters:
            continue
        if a.name == "gains" and f.name in BASELINES.values():   # PDGains: [kp, kd]
            args.append(rng.uniform(1, 20, (n, a.size)))
        elif a.name == "gains" and f.name in TASK_LAWS.values():
            # TaskGains: [c (3), beta (3), k (3), phi (3), p, q, r, damping, null_damping]
            g = np.concatenate([rng.uniform(1, 20, (n, 9)), rng.uniform(0, 0.2, (n, 3)),
                                np.tile([5.0, 3.0, 3.0, 0.05, 1.0], (n, 1))], axis=1)
            g[: n // 2, 9:12] = 0.0                        # sgn(s) for half of them
            args.append(g)
        elif a.name == "gains":
            g = np.concatenate([rng.uniform(1, 20, (n, 3 * dof)), rng.uniform(0, 0.2, (n, dof)),
                                np.tile([5.0, 3.0, 3.0, 0.0, 1.0], (n, 1))], axis=1)
            g[: n // 2, 3 * dof: 4 * dof] = 0.0           # sgn(s) for half of them
            g[::3, 4 * dof + 3] = 1.0                      # mass-scaled switching
            args.append(g)
        else:
            args.append(rng.uniform(-np.pi, np.pi, (n, a.size)))
    return args


def assert_close(got: np.ndarray, want: np.ndarray, what: str) -> None:
    scale = max(float(np.max(np.abs(want))), 1e-300)
    np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale, err_msg=what)


@pytest.mark.parametrize("name", SHIPPED)
def test_simd_equals_scalar_c(name, rng):
    simd, scalar = modules(name)
    assert scalar.SIMD_WIDTH == 1 and simd.SIMD_WIDTH == expected_width()
    w = simd.SIMD_WIDTH
    manifest = read_manifest(importlib.import_module(f"generated.{name}").PACKAGE.folder)
    for f in manifest.functions:
        for n in sorted({1, max(w - 1, 1), w, w + 1, 1000}):
            args = random_inputs(manifest, f, n, rng)
            want = getattr(scalar, f.name)(*args, threads=1)
            assert_close(getattr(simd, f.name)(*args), want, f"{name} {f.name} batch {n}")


def test_large_batch_and_shared_inputs(rng):
    simd, scalar = modules("panda")
    manifest = read_manifest(importlib.import_module("generated.panda").PACKAGE.folder)
    for f in manifest.functions:
        args = random_inputs(manifest, f, 100_000, rng)
        assert_close(getattr(simd, f.name)(*args), getattr(scalar, f.name)(*args),
                     f"panda {f.name} batch 1e5")
    # shared (unbatched) inputs are broadcast into every lane; p batched as well
    q, qd, tau = (rng.uniform(-2, 2, (13, 7)) for _ in range(3))
    p = np.full((13, 1), 9.81) * rng.uniform(0.5, 1.5, (13, 1))
    for args in ((q, qd[0], tau), (q[0], qd, tau[0])):
        assert_close(simd.forward_dynamics(*args, p=p), scalar.forward_dynamics(*args, p=p),
                     "shared inputs")


def test_unbatched_call_and_out(rng):
    simd, scalar = modules("panda")
    q = rng.uniform(-2, 2, 7)
    assert_close(simd.mass_matrix(q), scalar.mass_matrix(q), "one state")
    out = np.empty((9, 7, 7))
    result = simd.mass_matrix(np.tile(q, (9, 1)), out=out)
    assert result is out
    assert_close(out[8], scalar.mass_matrix(q), "out=")


def test_sincos_lanes_out_of_range_and_nonfinite(rng):
    """Lanes with |q| beyond the reduction's range, inf or NaN take libm's values, as the
    scalar kg_sincos does, without disturbing the other lanes of their block."""
    simd, scalar = modules("panda")
    q = rng.uniform(-2, 2, (19, 7))
    q[3, 1], q[4, 2], q[5, 0], q[11, 5] = 1e7, np.inf, np.nan, -3e12
    got, want = simd.gravity(q), scalar.gravity(q)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(want))
    finite = np.all(np.isfinite(want), axis=1)
    assert finite.sum() >= 15
    assert_close(got[finite], want[finite], "finite lanes")
    for row in (3, 11):
        np.testing.assert_allclose(got[row], want[row], rtol=1e-12, atol=1e-12)


def test_threads_give_identical_results(rng):
    simd, _ = modules("panda")
    q, qd, tau = (rng.uniform(-2, 2, (10_007, 7)) for _ in range(3))
    one = simd.forward_dynamics(q, qd, tau, threads=1)
    for threads in (2, 3, 7):
        np.testing.assert_array_equal(simd.forward_dynamics(q, qd, tau, threads=threads), one)
    np.testing.assert_array_equal(simd.forward_dynamics(q, qd, tau), one)
    # a state's result does not depend on its batch or its lane (batches of >= W states)
    w = max(simd.SIMD_WIDTH, 1)
    np.testing.assert_array_equal(simd.forward_dynamics(q[5:5 + w], qd[5:5 + w],
                                                        tau[5:5 + w])[0], one[5])
    # fewer states than lanes run the scalar code: the same to 1e-13
    assert_close(simd.forward_dynamics(q[5:6], qd[5:6], tau[5:6])[0], one[5], "one state")


def test_streamed_output_any_alignment_and_threads(rng):
    """The lanes' rows leave through a line-aligned stage (kg_vlines): every whole 64-byte
    line of out by one store, non-temporal for outputs of 16 MB or more, plain below;
    the partial line shared by two blocks is carried to the next block, the first and
    last lines of a thread's run are partial. Into out= at every offset of a line, for
    1-3 threads, streamed (45 003 states of M, a tail block) and not (1 003 states of M,
    2 011 of G), the bits are those of small calls over the same states, and those equal
    the scalar build to 1e-13; the doubles just outside out are not touched."""
    simd, scalar = modules("panda")
    if simd.SIMD_WIDTH == 1:
        pytest.skip("no SIMD lanes")
    for name, n, shape in (("mass_matrix", 45_003, (7, 7)), ("mass_matrix", 1_003, (7, 7)),
                           ("gravity", 2_011, (7,))):
        fn, size = getattr(simd, name), int(np.prod(shape))
        q = rng.uniform(-2, 2, (n, 7))
        want = np.concatenate([fn(q[k:k + 1000]) for k in range(0, n, 1000)])
        assert_close(want, getattr(scalar, name)(q), f"{name} in batches of 1000")
        buffer = np.empty(n * size + 16)
        first = (-buffer.ctypes.data // 8) % 8      # the buffer's first 64-byte-aligned double
        for shift in range(8):
            start = first + shift
            buffer[:] = -1.0
            out = buffer[start:start + n * size].reshape(n, *shape)
            out[:] = np.nan
            fn(q, out=out, threads=1 + shift % 3)
            np.testing.assert_array_equal(out, want, err_msg=f"{name} {n}: out at {shift}")
            assert np.all(buffer[:start] == -1.0) and np.all(buffer[start + n * size:] == -1.0)


def test_threads_keyword_is_checked():
    simd, scalar = modules("planar2")
    q = np.zeros((3, 2))
    for module in (simd, scalar):
        with pytest.raises(ValueError, match="gravity: threads must be >= 1"):
            module.gravity(q, threads=0)
        with pytest.raises(TypeError, match="gravity: threads must be an int"):
            module.gravity(q, threads=1.5)
        np.testing.assert_array_equal(module.gravity(q, threads=None), module.gravity(q))
    assert "threads" in simd.gravity.__doc__


def test_simd_switch_is_part_of_the_build_key(monkeypatch):
    folder = importlib.import_module("generated.planar2").PACKAGE.folder
    manifest = read_manifest(folder)
    ext = imported_extension(manifest)
    vector = toolchain.ensure_built(folder, ext.module, ext.sources)
    monkeypatch.setenv(toolchain.SIMD_ENV, "0")
    scalar = toolchain.ensure_built(folder, ext.module, ext.sources)
    assert scalar.key != vector.key and scalar.path != vector.path
    monkeypatch.setenv(toolchain.SIMD_ENV, "maybe")
    with pytest.raises(toolchain.ConfigurationError, match="KANEGEN_SIMD='maybe' must be 0"):
        toolchain.ensure_built(folder, ext.module, ext.sources)


def test_lanes_bench_out_offset_and_against():
    """sim.bench.lanes: out placed at a given offset of a 64-byte line; --against adds a
    second build's column (here the same package, so the same module)."""
    from sim.bench.lanes import evaluation, line_offset_empty

    for offset in (0, 16, 56):
        a = line_offset_empty((5, 7, 7), offset)
        assert a.ctypes.data % 64 == offset and a.shape == (5, 7, 7)
    with pytest.raises(ValueError, match="multiple of 8"):
        line_offset_empty((3,), 12)
    modules("panda")
    folder = importlib.import_module("generated.panda").PACKAGE.folder
    lines = evaluation("panda", states=40, repeats=1, functions=("gravity",), threads=1,
                       against=str(folder), out_offset=16)
    assert len(lines) == 2 and "16 bytes past a line" in lines[0]
    assert lines[1].startswith("gravity") and "this / against" in lines[1]
