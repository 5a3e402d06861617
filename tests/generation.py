"""Helpers to generate robots into temporary folders and import them as packages."""

from __future__ import annotations

import difflib
import importlib
import sys
from pathlib import Path

from codegen.emit import generate
from codegen.loaders import codegen_options, load_robot

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"


def folder_bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()
            and p.suffix != ".pyc"}


def diff_folders(expected: dict[str, bytes], actual: dict[str, bytes]) -> str:
    """A short unified diff of two folders' files, '' when identical."""
    lines: list[str] = []
    for name in sorted(expected.keys() | actual.keys()):
        a, b = expected.get(name), actual.get(name)
        if a == b:
            continue
        if a is None or b is None:
            lines.append(f"{name}: only in {'generated' if b is None else 'fresh output'}")
            continue
        diff = difflib.unified_diff(a.decode(errors="replace").splitlines(),
                                    b.decode(errors="replace").splitlines(),
                                    f"checked-in/{name}", f"fresh/{name}", lineterm="", n=1)
        lines.extend(list(diff)[:20])
    return "\n".join(lines)


def import_generated(root: Path, name: str):
    """Import ``root/name`` as a top-level package (fresh, not cached: its submodules,
    e.g. ``name.name_numpy`` of another folder's package of that name, too)."""
    for key in [k for k in sys.modules if k == name or k.startswith(f"{name}.")]:
        del sys.modules[key]
    sys.path.insert(0, str(root))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(root))


def generate_into(root: Path, name: str, **kwargs):
    """Generate ``name`` into ``root`` with its own options (derivatives: panda) unless
    ``kwargs`` say otherwise."""
    kwargs.setdefault("derivatives", codegen_options(name)["derivatives"])
    return generate(load_robot(name), root, **kwargs)
