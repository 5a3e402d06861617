"""Every vector path of kg_simd.h gives the scalar code's results (to 1e-13).

kg_simd.h picks its lanes from the compiler's target macros: 8 with AVX-512F, 4 with
AVX (AVX2 and FMA where present: kg_solve.h's masked stores, fused multiply-adds), 2
with SSE2 or NEON, 1 with ``KG_SIMD=0``; a build may also ask for a width
(``-DKG_SIMD_W``), wider than the registers. The program of tests/simd_program.py (M,
C, G, h, τ, q̈ scalar and in lanes; panda's derivatives, whose LDLᵀ solves run in
lanes inside the scalar code) is built natively (``-march=native``, the extension's
code generation) and with the wider extensions switched off, on the paths this CPU
has; every path's scalar and lane results equal the scalar-only build's to 1e-13
(relative to each output's largest entry: the paths contract multiply-adds
differently). A path needing an extension the CPU lacks is skipped, naming it.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
from simd_program import (
    DYNAMICS,
    HOST_FLAGS,
    Results,
    assert_close,
    build_program,
    run_program,
)

from sim.toolchain.key import cpuinfo

# Paths (one place, for moves of the generated folders).
GENERATED = Path(__file__).resolve().parents[1] / "generated"

ROBOTS = ("planar2", "panda")
DERIVATIVES = {"panda": ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")}
RTOL = 1e-13

#: name: (flags added to HOST_FLAGS, CPU flags it needs, KG_SIMD_W it must select).
#: "native" is -march=native itself (AVX-512 where the CPU has it); "avx2" switches
#: AVX-512 off, so it is built only where "native" is AVX-512.
PATHS = {
    "native": ((), (), None),
    "avx2": (("-mno-avx512f",), ("avx512f", "avx2", "fma"), 4),
    "avx": (("-mno-avx512f", "-mno-avx2", "-mno-fma"), ("avx",), 4),
    "sse2": (("-mno-avx",), ("sse2",), 2),
    "eight_lanes": (("-mno-avx512f", "-DKG_SIMD_W=8", "-Wno-psabi"), ("avx2",), 8),
}
# eight_lanes: 8 lanes in two AVX registers. GCC notes (-Wpsabi) that kg_simd.h's static
# inline helpers then pass 64-byte vectors by value in a different ABI than an AVX-512
# build would; no external function does (the SIMD variants take pointers).


def cpu_flags() -> set[str]:
    return set((cpuinfo(("flags",)) or "").split())


def native_width() -> int:
    """W under -march=native, as kg_simd.h chooses it."""
    flags = cpu_flags()
    return 8 if "avx512f" in flags else 4 if "avx" in flags else 2 if "sse2" in flags else 1


def names_of(robot: str) -> tuple[str, ...]:
    return (*DYNAMICS, *DERIVATIVES.get(robot, ()))


def results(robot: str, tag: str, flags: tuple[str, ...], simd: bool = True) -> Results:
    folder = GENERATED / robot
    binary = build_program(folder, names_of(robot), tag, flags, simd=simd)
    return run_program([str(binary)], folder, names_of(robot))


@functools.cache
def scalar_results(robot: str) -> Results:
    return results(robot, "scalar", HOST_FLAGS, simd=False)


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("robot", ROBOTS)
def test_vector_path_equals_the_scalar_build(robot, path):
    if not cpu_flags() & {"sse2", "avx"}:
        pytest.skip("not an x86-64 CPU (the paths are x86's; tests/test_cross_aarch64.py "
                    "checks NEON)")
    added, needs, width = PATHS[path]
    missing = [flag for flag in needs if flag not in cpu_flags()]
    if path == "avx2" and "avx512f" in missing:
        pytest.skip("no AVX-512 on this CPU: the native path is its AVX2 path")
    if missing:
        pytest.skip(f"the {path} path needs the CPU's {', '.join(missing)}")
    # the native build is also the cross test's host build (one cache entry)
    got = results(robot, "host" if path == "native" else path, (*HOST_FLAGS, *added))
    want = scalar_results(robot)
    assert want.width == 1 and not want.simd
    assert got.width == (native_width() if width is None else width)
    for name in names_of(robot):
        for k, (a, b) in enumerate(zip(got.scalar[name], want.scalar[name], strict=True)):
            assert np.all(np.isfinite(b)), f"{robot} {name}: the reference is not finite"
            assert_close(a, b, RTOL, f"{robot} {name} output {k}: {path}'s scalar code")
    for name in DYNAMICS:
        assert_close(got.simd[name], want.scalar[name][0], RTOL,
                     f"{robot} {name}: {path}'s {got.width} lanes")
