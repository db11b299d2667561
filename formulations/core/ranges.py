"""What a value may be: ``Range``, the accepted values of a scenario parameter
(``formulations.core.scenario.PARAMETERS``, docs/model.md section 10) and of a method
setting (``formulations.core.settings``), with the docs' notation of both."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Callable

from formulations.core.errors import InputError


def is_number(x) -> bool:
    """A JSON number: int or float, not bool."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def is_int(x) -> bool:
    """A JSON integer: an int, not bool."""
    return isinstance(x, int) and not isinstance(x, bool)


@dataclass(frozen=True)
class Range:
    """The values one parameter or setting accepts (docs/model.md section 10, "accepted range").

    A number in ``[lo, hi]`` (``lo`` excluded when ``lo_open``), a JSON integer when
    ``integer``, or one of ``choices`` (strings). ``registered``, when set, returns the
    names accepted at run time (``choices`` are then the built-in ones the docs list, and
    plug-ins add the rest: link models). ``null``, when set, says what a null value (None)
    means, and then None is accepted too. ``text()`` is the docs' notation.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    integer: bool = False
    choices: tuple[str, ...] = ()
    registered: Callable[[], tuple[str, ...]] | None = None
    null: str = ""

    def check(self, value, where: str):
        """``value`` as the parameter's Python type, or InputError naming ``where`` and the range."""
        if value is None and self.null:
            return None
        if self.choices:
            allowed = self.registered() if self.registered else self.choices
            if value not in allowed:
                raise InputError(f"{where}: must be one of {', '.join(allowed)}, got {value!r}")
            return value
        if self.integer and not is_int(value):
            raise InputError(f"{where}: must be an integer, got {value!r}")
        if not self.integer and not (is_number(value) and math.isfinite(value)):
            raise InputError(f"{where}: must be a finite number, got {value!r}")
        if not self.within(value):
            raise InputError(f"{where}: must be {'an' if self.integer else 'in'} {self.text()}, got {value!r}")
        return int(value) if self.integer else float(value)

    def within(self, value):
        """Whether the number ``value`` lies in ``[lo, hi]`` (``lo`` excluded when ``lo_open``);
        elementwise for an array (nan is never within)."""
        low = True if self.lo is None else (value > self.lo if self.lo_open else value >= self.lo)
        return low & (True if self.hi is None else value <= self.hi)

    def text(self) -> str:
        """``(0, 1e7]``, ``integer in [1, 2048]``, ``a | b`` (``, or a registered one``)."""
        if self.choices:
            return " | ".join(f"`{c}`" for c in self.choices) + (", or a registered one" if self.registered else "")
        interval = f"{'(' if self.lo_open else '['}{num_text(self.lo)}, {num_text(self.hi)}]"
        text = f"integer in {interval}" if self.integer else interval
        return f"{text}, or null ({self.null})" if self.null else text


def num_text(v: float | None) -> str:
    """A number as the docs write it: ``1e7``, ``0.001``, ``4194304`` (integers exactly)."""
    short = re.sub(r"e\+?(-?)0*(\d)", r"e\1\2", f"{v:g}")
    return str(int(v)) if float(short) != v and float(v).is_integer() else short
