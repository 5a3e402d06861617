"""``kanegen cache``: what the build cache holds, and pruning it by age."""

from __future__ import annotations

import time

import click
from rich.table import Table

from codegen.cli.common import console
from codegen.cli.values import FiniteFloat

#: The largest age --prune-older-than takes: a century [days] (an older entry cannot exist).
MAX_DAYS = 36525.0


@click.command()
@click.option("--prune-older-than", "days", type=FiniteFloat(min=0, max=MAX_DAYS),
              default=None, metavar="DAYS", help="Remove the entries built more than DAYS "
              "days ago, 0 to 36525 (what is still needed is rebuilt on its next use).")
def cache(days: float | None) -> None:
    """List the build cache ($KANEGEN_CACHE or ~/.cache/kanegen) by name, or prune it."""
    from sim.toolchain import BuildError, cache_root
    from sim.toolchain.prune import entries, prune

    try:
        root = cache_root()
        removed = prune(days, root) if days is not None else []
        held = entries(root)
    except BuildError as exc:   # an unsafe or misconfigured cache: one line
        raise click.ClickException(str(exc)) from None
    if days is not None:
        size = sum(e.size for e in removed) / 2**20
        console.print(f"{root}: removed {len(removed)} entries built more than {days:g} days "
                      f"ago ({size:.1f} MiB)")
    table = Table(title=f"{root}: {len(held)} entries, "
                        f"{sum(e.size for e in held) / 2**20:.1f} MiB")
    for column in ("name", "entries", "MiB", "newest build"):
        table.add_column(column, justify="left" if column == "name" else "right")
    names: dict[str, list] = {}
    for e in held:
        names.setdefault(e.name, []).append(e)
    for name, group in names.items():
        newest = time.strftime("%Y-%m-%d %H:%M", time.localtime(max(e.built for e in group)))
        table.add_row(name, str(len(group)), f"{sum(e.size for e in group) / 2**20:.1f}", newest)
    console.print(table)
