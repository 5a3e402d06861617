"""kanegen's runtime (loader, build toolchain) and the tools on top (simulation, paper, bench).

``__kanegen__`` marks this package as kanegen's; :func:`require` checks the same
marker on the other top-level packages, and runs it for ``codegen`` when ``sim`` is
first imported, so that every runtime module (the loader a generated package imports
first) fails with one line if a foreign ``codegen`` shadows kanegen's (see
docs/guide/install.md).
"""

from __future__ import annotations

import importlib
from types import ModuleType

__kanegen__ = True


class ForeignPackageError(ImportError):
    """A top-level package named like one of kanegen's (``codegen``, ``sim``,
    ``generated``) is another project's and shadows kanegen's."""


def foreign_package_message(name: str, module: ModuleType) -> str:
    """The one-line error for a foreign ``name`` found first on ``sys.path``."""
    where = getattr(module, "__file__", None) or ", ".join(getattr(module, "__path__", []))
    return (f"the module {name!r} imported from {where} is not kanegen's (no __kanegen__ "
            f"marker): another package named {name!r} comes first on sys.path; install "
            f"kanegen in its own virtual environment, or uninstall or rename the other "
            f"{name!r}")


def require(name: str) -> ModuleType:
    """Import ``name`` after checking that its top-level package is kanegen's.

    Raises
    ------
    ForeignPackageError
        When the package found first on ``sys.path`` lacks ``__kanegen__ = True``;
        the message names its path and the fix.
    """
    top = name.partition(".")[0]
    package = importlib.import_module(top)
    if getattr(package, "__kanegen__", None) is not True:
        raise ForeignPackageError(foreign_package_message(top, package))
    return importlib.import_module(name)


# Every ``sim.*`` module runs this first, before its own ``from codegen... import``.
require("codegen")
