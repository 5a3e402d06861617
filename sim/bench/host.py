"""The machine a benchmark ran on: CPU model, vector width, load.

Every bench prints :func:`header` and stores :meth:`Host.as_dict` beside its figures, so
a ratio is read with the CPU it was measured on and how busy that machine was. The
vector width is read from /proc/cpuinfo's flags (x86: ``avx512f``, ``avx2``; Arm:
``asimd``), or, where /proc/cpuinfo says nothing, from the macros the C compiler
defines at ``-march=native`` (``__AVX512F__``, ``__AVX2__``, ``__ARM_NEON``); never assumed.
"""

from __future__ import annotations

import os
import subprocess
from dataclasses import asdict, dataclass

from sim import toolchain
from sim.bench import native

#: Vector width -> (the /proc/cpuinfo flag, the compiler macro), widest first.
WIDTHS = (("AVX-512", "avx512f", "__AVX512F__"), ("AVX2", "avx2", "__AVX2__"),
          ("NEON", "asimd", "__ARM_NEON"))
SCALAR = "scalar"


@dataclass(frozen=True)
class Host:
    """CPU model, vector width, logical CPUs and the load averages (1, 5, 15 min)."""

    cpu: str
    vector_width: str
    cpus: int
    load: tuple[float, float, float]

    def as_dict(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        one, five, fifteen = self.load
        return (f"CPU: {self.cpu} ({self.vector_width}, {self.cpus} CPUs); "
                f"load {one:.2f} {five:.2f} {fifteen:.2f}")


def width_from_flags(flags: str) -> str | None:
    """The vector width named by a /proc/cpuinfo ``flags``/``Features`` line, or None."""
    words = set(flags.split())
    return next((width for width, flag, _ in WIDTHS if flag in words), None)


def width_from_macros(macros: str) -> str:
    """The vector width of a compiler's ``-dM -E`` macro dump."""
    names = {line.split()[1] for line in macros.splitlines() if line.startswith("#define ")}
    return next((width for width, _, macro in WIDTHS if macro in names), SCALAR)


def vector_width() -> str:
    """AVX-512, AVX2, NEON or scalar: /proc/cpuinfo, else the compiler at -march=native."""
    flags = toolchain.cpuinfo(("flags", "Features"))
    if flags is not None:
        return width_from_flags(flags) or SCALAR
    try:
        proc = subprocess.run([*toolchain.compiler_command(), "-march=native", "-dM", "-E", "-"],
                              input="", capture_output=True, text=True, timeout=60, check=True)
    except (toolchain.BuildError, OSError, subprocess.SubprocessError):
        return SCALAR
    return width_from_macros(proc.stdout)


def load() -> tuple[float, float, float]:
    """/proc/loadavg's three load averages (``os.getloadavg`` reads the same)."""
    one, five, fifteen = os.getloadavg()
    return one, five, fifteen


def host() -> Host:
    """The machine now."""
    return Host(native.cpu_name(), vector_width(), os.cpu_count() or 1, load())


def header() -> str:
    """The one-line header of a bench's output (:meth:`Host.line`)."""
    return host().line()
