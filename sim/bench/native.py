"""Native benchmark harnesses: compile (cached, :func:`sim.toolchain.cached_build`), run.

A harness is an executable built like every other compiled artefact (one key recipe,
verified cache entries, the :mod:`sim.toolchain` error family: ``NotCached`` when it may
not be compiled now). :func:`run_json` runs one and parses the JSON it prints.
"""

from __future__ import annotations

import json
import platform
import subprocess
from collections.abc import Sequence
from pathlib import Path

from sim import toolchain

#: The Jinja templates of the harnesses (rendered with :func:`codegen.templating.render`).
TEMPLATES = Path(__file__).resolve().parent / "templates"

__all__ = ["HarnessFailed", "compiler_version", "cpu_name", "executable", "run_json"]

compiler_version = toolchain.compiler_version


class HarnessFailed(RuntimeError):
    """A compiled harness did not run or printed no JSON (the message says why)."""


def cpu_name() -> str:
    """The CPU's model name from /proc/cpuinfo (or the platform's processor string)."""
    return (toolchain.cpuinfo(("model name", "Model", "Hardware")) or platform.processor()
            or platform.machine())


def executable(name: str, source: str, suffix: str, flags: Sequence[str], *,
               language: str = "c", inputs: Sequence[Path] = (),
               include_dirs: Sequence[Path] = (), system_include_dirs: Sequence[Path] = (),
               libs: Sequence[str] = (), identity: str = "",
               compile_allowed: bool = True) -> toolchain.Artefact:
    """The cached harness executable for ``source`` (compiled if needed and allowed).

    Parameters
    ----------
    name : str
        The executable's name.
    source : str
        Its main source text, written as ``<name><suffix>``.
    flags : sequence of str
        Compiler flags.
    language : ``"c"`` or ``"c++"``
        Picks the compiler (``$KANEGEN_CC`` / ``$KANEGEN_CXX``).
    inputs : sequence of Path
        Further sources compiled with it (their folders' headers enter the key).
    include_dirs, system_include_dirs, libs, identity
        As :func:`sim.toolchain.cached_build`.
    compile_allowed : bool
        ``False``: raise :class:`sim.toolchain.NotCached` rather than compile.

    Raises
    ------
    sim.toolchain.BuildError
        ``CompilerUnavailable``, ``CompilationFailed``, ``NotCached``, ...
    """
    return toolchain.cached_build(name, [toolchain.SourceText(f"{name}{suffix}", source), *inputs],
                              kind=toolchain.Kind.EXECUTABLE, flags=flags, language=language,
                              include_dirs=include_dirs,
                              system_include_dirs=system_include_dirs, libs=libs,
                              identity=identity, compile=compile_allowed)


def run_json(argv: Sequence[str | Path], timeout: float = 1800.0) -> dict:
    """Run a harness and parse the JSON it prints (:class:`HarnessFailed` otherwise)."""
    try:
        proc = subprocess.run([str(a) for a in argv], capture_output=True, text=True,
                              timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise HarnessFailed(f"harness did not run: {exc}") from exc
    if proc.returncode != 0:
        raise HarnessFailed(f"harness exited with status {proc.returncode}: "
                            f"{proc.stderr.strip()[-500:]}")
    try:
        return json.loads(proc.stdout)
    except json.JSONDecodeError as exc:
        raise HarnessFailed(f"harness printed no JSON ({exc}): {proc.stdout[:200]!r}") from exc
