"""A Griffe extension for the API reference: Sphinx roles in docstrings as Markdown code.

kanegen's docstrings cross-reference with Sphinx roles (``:class:`Robot```,
``:func:`~sim.rk4.linearize```), which mkdocstrings would print verbatim. This rewrites
each role to inline code of its target (the last dotted part with ``~``), so the rendered
page reads ``Robot`` and ``linearize``. Loaded by ``mkdocs.yml`` (mkdocstrings' python
handler, ``extensions``); not part of the package.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

#: ``:role:`target``` or ``:py:role:`target```, the target optionally ``~``-prefixed.
ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|data|obj|exc|const):`(~?)([^`]+)`")


def plain(text: str) -> str:
    """``text`` with every Sphinx role replaced by inline code of its target."""
    return ROLE.sub(lambda m: f"`{m[2].rsplit('.', 1)[-1] if m[1] else m[2]}`", text)


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every loaded object's docstring."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain(obj.docstring.value)
