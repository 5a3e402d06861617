"""MkDocs hook: the command-line page shows each command's ``--help`` as the program prints it.

A line ``<!-- kanegen-help COMMAND -->`` in a page becomes a text block with the help of
``kanegen COMMAND``, taken from the click command itself at build time, so the page
cannot disagree with the program. Paths of this checkout in defaults read ``<checkout>``.
Loaded by ``mkdocs.yml`` (``hooks``); not part of the package.
"""

from __future__ import annotations

import re
from pathlib import Path

import click

MARKER = re.compile(r"^<!-- kanegen-help ([a-z]+) -->$", re.MULTILINE)
WIDTH = 90
REPO = Path(__file__).resolve().parents[2]


def command_help(name: str) -> str:
    """The ``--help`` text of ``kanegen NAME``, wrapped at :data:`WIDTH` columns."""
    from codegen.cli import main

    command = main.commands[name]
    with click.Context(command, info_name=f"kanegen {name}", terminal_width=WIDTH,
                       max_content_width=WIDTH) as context:
        text = command.get_help(context)
    return text.replace(str(REPO), "<checkout>")


def on_page_markdown(markdown: str, **kwargs) -> str:
    """Replace every help marker of a page by the command's help in a text block."""
    return MARKER.sub(lambda m: f"```text\n{command_help(m[1])}\n```", markdown)
