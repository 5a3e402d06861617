"""The project's folders, resolved in one place for a checkout and for an installed wheel.

Stdlib only: the runtime (``sim.loader``, ``sim.toolchain``) imports it next to the
generator. Two layouts are recognised:

checkout
    ``ROOT`` is the repository (it holds ``pyproject.toml`` and ``templates/``);
    templates are ``ROOT/templates``, generation writes ``ROOT/generated`` by default.
installed (wheel or sdist, not editable)
    ``ROOT`` is the ``site-packages`` folder holding the ``codegen``, ``sim`` and
    ``generated`` packages; the wheel maps the checkout's ``templates/`` to
    ``codegen/templates/`` (see ``setup.py``), and generation writes ``./<robot>/``
    (the current folder, importable from it as ``import <robot>``) by default, never
    into ``site-packages``; not ``./generated``, which the installed ``generated``
    package would hide.

In both, a manifest's ``source`` is relative to ``ROOT`` (the shipped robot files sit
at ``ROOT/codegen/robots`` either way), so a folder generated in a checkout and
shipped in the wheel is checked against the same description file.
"""

from __future__ import annotations

from pathlib import Path

#: The ``codegen`` package folder.
PACKAGE = Path(__file__).resolve().parent
#: The folder holding the ``codegen``, ``sim`` and ``generated`` packages: the checkout,
#: or ``site-packages`` when installed.
ROOT = PACKAGE.parent
#: True when running from a checkout (editable install or ``PYTHONPATH``), False when
#: installed from a wheel or sdist.
CHECKOUT = (ROOT / "pyproject.toml").is_file() and (ROOT / "templates").is_dir()
#: Jinja templates and the plain C/H files they include.
TEMPLATES = ROOT / "templates" if CHECKOUT else PACKAGE / "templates"
#: The shipped robot descriptions (TOML, URDF).
ROBOTS = PACKAGE / "robots"
#: The ``generated`` package: one folder per shipped robot.
GENERATED = ROOT / "generated"
#: Environment variable naming the folder of compiled artefacts (read by ``sim.toolchain``).
CACHE_ENV = "KANEGEN_CACHE"


def default_output() -> Path:
    """Where ``kanegen generate`` writes ``<robot>/`` without ``--out``: the checkout's
    ``generated/`` in a checkout, the current folder when installed."""
    return GENERATED if CHECKOUT else Path(".")


def default_cache_root() -> Path:
    """The folder of compiled artefacts when ``$KANEGEN_CACHE`` is unset:
    ``~/.cache/kanegen`` (outside the checkout and ``site-packages`` alike)."""
    return Path.home() / ".cache" / "kanegen"


def project_relative(path: Path) -> str:
    """``path`` relative to :data:`ROOT` when inside it (POSIX form, deterministic), else
    its absolute form: how manifests record a description file."""
    path = Path(path).resolve()
    return path.relative_to(ROOT).as_posix() if path.is_relative_to(ROOT) else str(path)


def resolve_source(source: str) -> Path:
    """The inverse of :func:`project_relative`: a manifest's ``source`` as a path."""
    return ROOT / source
