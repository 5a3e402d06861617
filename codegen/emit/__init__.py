"""Code emission: symbolic model → straight-line programs → C, numpy and CasADi sources."""

from codegen.emit.pipeline import Report, generate

__all__ = ["Report", "generate"]
