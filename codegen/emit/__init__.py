"""Code emission: symbolic model → straight-line programs → the backends' sources.

``generate`` and ``Report`` (:mod:`codegen.emit.pipeline`) load on first use, so that the
runtime reads the backend registry (:mod:`codegen.emit.backends`) without the generator.
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Report", "generate"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        return getattr(importlib.import_module("codegen.emit.pipeline"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
