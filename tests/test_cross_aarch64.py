"""The generated C on aarch64 (NEON): a cross-build without warnings, run under qemu-user.

Debian's ``gcc-aarch64-linux-gnu`` compiles the generated units and the fixed headers
(templates/runtime/kg_*.h) at ``-O3 -mcpu=neoverse-n1 -ffp-contract=fast`` with the project's
strict flags (:data:`sim.toolchain.STRICT_FLAGS`, ``-Werror``): ``kg_simd.h`` selects 2
NEON lanes there from the compiler's own macros. The program of tests/simd_program.py
(M, C, G, h, τ, q̈ scalar and in SIMD lanes; panda's derivatives too), built for aarch64
(static) and for this host, runs under ``qemu-aarch64``; its results equal the host
build's to 1e-12 (relative to each output's largest entry), and on aarch64 its SIMD
lanes equal its scalar code to 1e-13. Units the program does not link are compiled for
aarch64 as well: the simulation kernel (``<robot>_simulate.c``, kg_rk4.h,
kg_simulate_batch.h), the CPython extension (``<robot>_python.c``, kg_extension.h,
kg_outputs.h; ``-Wall -Wextra -Werror`` as on the host, since CPython's module slots
need a cast ``-pedantic`` rejects; the host's Python and numpy headers, an LP64 Linux
target like aarch64's) and the CasADi adapter (CasADi's own printed C with
``-Wno-unused-parameter``, as CasADi prints unused arguments). Every build goes
through the content-keyed build cache, so only the first run compiles.

Skipped, with the packages named, where the cross compiler or qemu is missing
(``.ci/run`` installs them).
"""

from __future__ import annotations

import functools
import shutil
import subprocess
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

from sim import toolchain
from sim.loader import read_manifest
from sim.toolchain import Kind

# Paths and tools (one place, for moves of the generated folders or the build toolchain).
GENERATED = Path(__file__).resolve().parents[1] / "generated"
CROSS_CC = "aarch64-linux-gnu-gcc"
QEMU = "qemu-aarch64"
PACKAGES = "gcc-aarch64-linux-gnu libc6-dev-arm64-cross qemu-user"

CROSS_FLAGS = ("-O3", "-mcpu=neoverse-n1", "-ffp-contract=fast", *toolchain.STRICT_FLAGS)
#: The extension's flags (sim.toolchain.STD_FLAGS) with warnings as errors.
EXTENSION_FLAGS = ("-O3", "-mcpu=neoverse-n1", "-ffp-contract=fast", *toolchain.STD_FLAGS,
                   "-Werror")

ROBOTS = ("planar2", "panda", "general7")
DERIVATIVES = {"panda": ("inverse_dynamics_derivatives", "forward_dynamics_derivatives")}
RTOL_TARGETS = 1e-12
RTOL_LANES = 1e-13


@pytest.fixture(scope="module")
def cross_tools(tmp_path_factory) -> str:
    """The cross compiler's path; skips where it, its C library or qemu is missing."""
    missing = [tool for tool in (CROSS_CC, QEMU) if shutil.which(tool) is None]
    if missing:
        pytest.skip(f"{' and '.join(missing)} not found: install Debian's {PACKAGES} "
                    f"(.ci/run does)")
    probe = tmp_path_factory.mktemp("aarch64") / "probe.c"
    probe.write_text("#include <math.h>\n#include <stdio.h>\n"
                     "int main(void) { return printf(\"%g\\n\", sqrt(4.0)) < 0; }\n")
    built = subprocess.run([CROSS_CC, "-static", str(probe), "-o", str(probe.with_suffix("")),
                            "-lm"], capture_output=True, text=True, check=False)
    if built.returncode != 0:
        pytest.skip(f"{CROSS_CC} cannot link a static C program (install Debian's "
                    f"{PACKAGES}): {built.stderr.strip()[-300:]}")
    return shutil.which(CROSS_CC)


def names_of(robot: str) -> tuple[str, ...]:
    return (*DYNAMICS, *DERIVATIVES.get(robot, ()))


@functools.cache
def host_results(robot: str) -> Results:
    folder = GENERATED / robot
    return run_program([str(build_program(folder, names_of(robot), "host", HOST_FLAGS))],
                       folder, names_of(robot))


@pytest.mark.parametrize("robot", ROBOTS)
def test_aarch64_run_equals_host(robot, cross_tools):
    folder = GENERATED / robot
    binary = build_program(folder, names_of(robot), "aarch64", CROSS_FLAGS, cc=cross_tools,
                           libs=("-static", "-lm"))
    arm, host = run_program([QEMU, str(binary)], folder, names_of(robot)), host_results(robot)
    assert arm.width == 2, "kg_simd.h chose no NEON lanes for aarch64"
    assert host.width > 1 and set(arm.simd) == set(host.simd) == set(DYNAMICS)
    for name in names_of(robot):
        for k, (got, want) in enumerate(zip(arm.scalar[name], host.scalar[name], strict=True)):
            assert np.all(np.isfinite(want)), f"{robot} {name}: the reference is not finite"
            assert_close(got, want, RTOL_TARGETS, f"{robot} {name} output {k}: aarch64")
    for name in DYNAMICS:
        assert_close(arm.simd[name], host.simd[name], RTOL_TARGETS,
                     f"{robot} {name}: aarch64 NEON lanes against the host's lanes")
        assert_close(arm.simd[name], arm.scalar[name][0], RTOL_LANES,
                     f"{robot} {name}: aarch64 NEON lanes against its scalar code")


@pytest.mark.parametrize("robot", ("planar2", "panda"))
def test_aarch64_units_outside_the_program_compile(robot, cross_tools):
    folder = GENERATED / robot
    manifest = read_manifest(folder)
    units = [([folder / f"{robot}_simulate.c"], CROSS_FLAGS, {}),
             ([folder / f"{robot}_python.c"], EXTENSION_FLAGS, {})]
    if robot == "planar2":   # CasADi's printed C is large for panda (0.6 MB)
        units.append(([folder / f"{robot}_casadi_adapter.c", folder / f"{robot}_casadi.c"],
                      CROSS_FLAGS, {f"{robot}_casadi.c": ["-Wno-unused-parameter"]}))
    for k, (files, flags, unit_flags) in enumerate(units):
        # a shared object: the other units' symbols (and CPython's) stay undefined
        toolchain.cached_build(f"{manifest.robot}_aarch64_unit_{k}", files, kind=Kind.SHARED,
                           flags=flags, include_dirs=[folder],
                           system_include_dirs=toolchain.python_include_dirs(), cc=cross_tools,
                           simd=True, unit_flags=unit_flags)
