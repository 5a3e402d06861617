"""The one checker of the tools' numeric options: type, finiteness, range, memory.

Every command checks its options with these before any work (the CLI's option type
:class:`codegen.cli.values.FiniteFloat` is :func:`check_number`), so a bad value is one
:class:`OptionError` naming the option, never a traceback from numpy or a solver, and a
run whose arrays would not fit is refused before it allocates them
(:func:`check_memory`, against :data:`MEMORY_LIMIT`).
"""

from __future__ import annotations

import math
import numbers

__all__ = ["MEMORY_LIMIT", "OptionError", "check_memory", "check_number"]

#: Memory a command's arrays may need before it is refused [bytes].
MEMORY_LIMIT = 2 * 1024**3


class OptionError(ValueError):
    """An option is invalid; ``option`` names it (a field name, ``dt``), ``options`` it and
    the others the message suggests changing."""

    def __init__(self, option: str, message: str, *also: str) -> None:
        super().__init__(f"{option}: {message}")
        self.option, self.message = option, message
        self.options = (option, *also)


def check_number(option: str, value: object, low: float | None = None,
                 high: float | None = None, low_open: bool = False) -> float:
    """``value`` as a finite float in [low, high] (``low_open``: > low), else
    :class:`OptionError`; booleans and non-numbers are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise OptionError(option, f"{value!r} is not a number")
    number = float(value)
    if not math.isfinite(number):
        raise OptionError(option, f"{value!r} is not a finite number")
    if low is not None and (number < low or (low_open and number == low)):
        raise OptionError(option, f"{number:g} must be {'>' if low_open else '>='} {low:g}")
    if high is not None and number > high:
        raise OptionError(option, f"{number:g} must be <= {high:g}")
    return number


def check_memory(option: str, need: float, what: str, fix: str, *also: str) -> None:
    """Refuse a run whose arrays need ``need`` bytes (an upper estimate) above
    :data:`MEMORY_LIMIT`: ``what`` says what they are, ``fix`` how to shrink them."""
    if not need <= MEMORY_LIMIT:
        raise OptionError(option, f"{what} needing ~{need / 2**30:.3g} GiB (limit "
                                  f"{MEMORY_LIMIT / 2**30:g} GiB); {fix}", *also)
