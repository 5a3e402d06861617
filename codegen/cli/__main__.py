"""``python -m codegen.cli``: the ``kanegen`` command."""

from codegen.cli import main

main()
