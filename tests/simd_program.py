"""A standalone C program evaluating a generated package's functions, scalar and SIMD.

Used by the tests that build the same generated C for several targets or vector paths
(tests/test_cross_aarch64.py, tests/test_simd_paths.py) and compare what it prints.
The program links ``<robot>.c`` and the SIMD parts ``<robot>_simd_<k>.c`` (as the
extension does) and needs nothing but libc and libm: no Python, no threads.

It makes :data:`N_STATES` states per function from a fixed integer generator
(splitmix64, so every target gets the same bits), each input entry uniform in [-2, 2)
and the runtime parameters p at their defaults, and writes to stdout, as raw
little-endian float64: KG_SIMD_W, then per function (in the order given) every
output of the scalar code, state after state ((N_STATES, *shape) each, in the
function's output order), then for a function with a SIMD variant its single output
evaluated KG_SIMD_W states per call, the states moved into and out of the lanes by
kg_simd.h's kg_vload_rows / kg_vstore_rows (the in-register transposes where the
target has them). :func:`read_results` parses that back.
"""

from __future__ import annotations

import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from math import prod
from pathlib import Path

import numpy as np
import pytest

from codegen.manifest import SIMD_PARTS, Function, Manifest
from sim import toolchain
from sim.loader import read_manifest

#: States per function: a multiple of every lane width (1, 2, 4, 8).
N_STATES = 24

#: The dynamics functions whose SIMD variants the programs evaluate.
DYNAMICS = ("mass_matrix", "coriolis_matrix", "gravity", "nonlinear_effects",
            "inverse_dynamics", "forward_dynamics")
#: Host builds: the extension's code generation (sim.toolchain.OPT_FLAGS) with the strict flags.
HOST_FLAGS = ("-O3", "-march=native", "-ffp-contract=fast", *toolchain.STRICT_FLAGS)


@dataclass(frozen=True)
class Results:
    """What one run printed: the lane width and, per function, its outputs."""

    width: int
    scalar: dict[str, tuple[np.ndarray, ...]]
    simd: dict[str, np.ndarray]


def sources(manifest: Manifest, folder) -> list:
    """The generated units a program links: ``<robot>.c`` and the SIMD parts."""
    robot = manifest.robot
    return [folder / f"{robot}.c", *(folder / f"{robot}_simd_{k}.c" for k in range(SIMD_PARTS))]


def _input_block(f: Function, k: int, manifest: Manifest) -> str:
    """C filling input k of f: p at its defaults, the others from the generator."""
    a = f.inputs[k]
    size = prod(a.shape)
    if a.name == "p":
        values = ", ".join(repr(float(v)) for v in manifest.param_defaults) or "0.0"
        return (f"    static const double p_{f.name}[{max(size, 1)}] = {{{values}}};\n"
                f"    const double *in{k} = p_{f.name};\n    const long step{k} = 0;\n")
    return (f"    static double buf{k}[N_STATES * {size}];\n"
            f"    const double *in{k} = buf{k};\n    const long step{k} = {size};\n"
            f"    fill(buf{k}, N_STATES * {size});\n")


def _function_block(f: Function, manifest: Manifest, simd: bool) -> str:
    """C evaluating f on N_STATES states (scalar, then SIMD when asked) and writing it."""
    n_in = len(f.inputs)
    sizes = [prod(o.shape) for o in f.outputs]
    lines = [f"    {{   /* {f.name} */\n"]
    lines += [_input_block(f, k, manifest) for k in range(n_in)]
    lines += [f"    static double out{j}[N_STATES * {s}];\n" for j, s in enumerate(sizes)]
    lines.append("    long s;\n    for (s = 0; s < N_STATES; ++s)\n")
    args = [f"in{k} + s * step{k}" for k in range(n_in)]
    args += [f"out{j} + s * {s}" for j, s in enumerate(sizes)]
    lines.append(f"        {f.c_name}({', '.join(args)});\n")
    lines += [f"    emit(out{j}, N_STATES * {s});\n" for j, s in enumerate(sizes)]
    if simd:
        sizes_in = [prod(a.shape) for a in f.inputs]
        lines.append("#if KG_SIMD_W > 1\n    for (s = 0; s < N_STATES; s += KG_SIMD_W) {\n")
        lines += [f"        kg_vd v{k}[{n}];\n" for k, n in enumerate(sizes_in)]
        lines.append(f"        kg_vd vout[{sizes[0]}];\n")
        lines += [f"        kg_vload_rows(v{k}, in{k} + s * step{k}, step{k}, {n});\n"
                  for k, n in enumerate(sizes_in)]
        lines.append(f"        {f.c_name}_simd({', '.join(f'v{k}' for k in range(n_in))}, "
                     f"vout);\n")
        lines.append(f"        kg_vstore_rows(out0 + s * {sizes[0]}, {sizes[0]}, vout, "
                     f"{sizes[0]});\n    }}\n")
        lines.append(f"    emit(out0, N_STATES * {sizes[0]});\n#endif\n")
    lines.append("    }\n")
    return "".join(lines)


def program(manifest: Manifest, names: tuple[str, ...]) -> str:
    """The C99 source of the program for the functions ``names`` of ``manifest``."""
    robot = manifest.robot
    blocks = "".join(_function_block(manifest.function(name), manifest, name in DYNAMICS)
                     for name in names)
    return f"""/* {robot}: scalar and SIMD results for tests/simd_program.py; raw float64 out. */
#include <stdint.h>
#include <stdio.h>

#include "{robot}.h"
#define KG_SIMD_PARTS {SIMD_PARTS}
#include "{robot}_simd.h"

#define N_STATES {N_STATES}

static uint64_t generator = 0x243f6a8885a308d3u;

/* splitmix64: n doubles uniform in [-2, 2), the same bits on every target */
static void fill(double *x, long n)
{{
    long i;
    for (i = 0; i < n; ++i) {{
        uint64_t z = (generator += 0x9e3779b97f4a7c15u);
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9u;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebu;
        z ^= z >> 31;
        x[i] = 4.0 * ((double)(z >> 11) * 0x1p-53) - 2.0;
    }}
}}

static void emit(const double *x, long n)
{{
    fwrite(x, sizeof(double), (size_t)n, stdout);
}}

int main(void)
{{
    const double width = KG_SIMD_W;
    emit(&width, 1);
{blocks}    return fflush(stdout) != 0;
}}
"""


def read_results(raw: bytes, manifest: Manifest, names: tuple[str, ...]) -> Results:
    """Parse a run's stdout (the layout of the module docstring)."""
    data = np.frombuffer(raw, dtype="<f8")
    width, at = int(data[0]), 1
    scalar: dict[str, tuple[np.ndarray, ...]] = {}
    simd: dict[str, np.ndarray] = {}

    def take(shape: tuple[int, ...]) -> np.ndarray:
        nonlocal at
        size = N_STATES * prod(shape)
        block = data[at:at + size].reshape(N_STATES, *shape)
        at += size
        return block

    for name in names:
        f = manifest.function(name)
        scalar[name] = tuple(take(o.shape) for o in f.outputs)
        if name in DYNAMICS and width > 1:
            simd[name] = take(f.outputs[0].shape)
    if at != data.size:
        raise ValueError(f"{manifest.robot}: {data.size} doubles printed, {at} expected")
    return Results(width, scalar, simd)


def build_program(folder: Path, names: tuple[str, ...], tag: str, flags: Sequence[str], *,
                  cc: str | None = None, libs: Sequence[str] = ("-lm",),
                  simd: bool = True) -> Path:
    """The program of the package in ``folder`` for ``names``, built through the build
    cache as ``<robot>_simd_program_<tag>``; skips where there is no host compiler."""
    manifest = read_manifest(folder)
    text = toolchain.SourceText(f"{manifest.robot}_simd_program.c", program(manifest, names))
    try:
        art = toolchain.cached_build(f"{manifest.robot}_simd_program_{tag}",
                                 [text, *sources(manifest, folder)], kind=toolchain.Kind.EXECUTABLE,
                                 flags=flags, include_dirs=[folder], libs=libs, cc=cc,
                                 simd=simd)
    except toolchain.CompilerUnavailable as exc:
        pytest.skip(f"no C compiler: {exc}")
    return art.path


def run_program(argv: Sequence[str], folder: Path, names: tuple[str, ...]) -> Results:
    """Run a built program (``argv``: its path, after an emulator if any) and parse it."""
    proc = subprocess.run(list(argv), capture_output=True, timeout=300, check=False)
    assert proc.returncode == 0, f"{argv}: exit {proc.returncode}: {proc.stderr.decode()}"
    return read_results(proc.stdout, read_manifest(folder), names)


def assert_close(got: np.ndarray, want: np.ndarray, rtol: float, what: str) -> None:
    """Equal to ``rtol`` relative to the largest entry of ``want``."""
    scale = max(float(np.max(np.abs(want))), 1e-300)
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * scale, err_msg=what)
