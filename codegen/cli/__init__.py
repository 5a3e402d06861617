"""The ``kanegen`` command line: derive, generate, bench, paper, show, sweep, excite,
identify, cache.

The one package that sees both sides: the generator (``codegen``) and the runtime and
tools (``sim``). It is the single documented exception to "codegen never imports sim"
(tests/test_layering.py enforces both the rule and that no other module imports this
package), kept here because ``codegen.cli:main`` is the installed ``kanegen`` entry
point; ``sim`` is imported inside the commands that need it, after
:func:`require_own_packages`. One module per command family: :mod:`.generation` (derive,
generate), :mod:`.bench`, :mod:`.paper`, :mod:`.show`, :mod:`.sweep`,
:mod:`.identification` (excite, identify), :mod:`.cache`; :mod:`.common` what they share and
:mod:`.values` the option types.
"""

from __future__ import annotations

import click


def require_own_packages() -> None:
    """Exit with one line when a foreign ``sim`` or ``codegen`` shadows kanegen's.

    Importing ``sim`` checks ``codegen`` (:func:`sim.require`); ``sim``'s own marker is
    checked here.
    """
    try:
        import sim
    except ImportError as exc:   # sim's check of codegen, or no sim at all
        raise SystemExit(f"kanegen: {exc}") from None
    if getattr(sim, "__kanegen__", None) is not True:
        where = getattr(sim, "__file__", None) or ", ".join(getattr(sim, "__path__", []))
        raise SystemExit(f"kanegen: the module 'sim' imported from {where} is not kanegen's "
                         f"(no __kanegen__ marker): another package named 'sim' comes first "
                         f"on sys.path; install kanegen in its own virtual environment, or "
                         f"uninstall or rename the other 'sim'")


require_own_packages()

from codegen.cli import bench, cache, generation, identification, paper, show, sweep  # noqa: E402
from codegen.cli.values import CommandGroup  # noqa: E402


@click.group(cls=CommandGroup)
def main() -> None:
    """Symbolic code generation of robot dynamics (POE + Kane) and sliding-mode control."""
    from codegen import sympy_speedups

    sympy_speedups.install()   # the command's process is kanegen's own: for all of it


for command in (generation.derive, generation.generate, bench.bench, paper.paper,
                identification.excite, show.show, sweep.sweep, identification.identify,
                cache.cache):
    main.add_command(command)
