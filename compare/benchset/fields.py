"""The checks of a set file's fields (docs/bench.md "Set file"): each takes ``(value,
where)`` and raises an ``InputError`` naming ``where`` unless the value is of its type and in
its range. ``compare.benchset.kinds`` composes them into each kind's recipe and certificate.
"""

from __future__ import annotations

import math
import string
import sys

from formulations.core.errors import InputError
from formulations.core.model import is_number
from formulations.core.scenario import Range

#: Most channel levels a stored Lagrangian certificate may ask ``verify`` to recompute on
#: (the released set uses 600; the recomputation's memory grows with levels times tasks).
MAX_LEVELS = 10_000


def ranged(rng: Range):
    return lambda value, where: rng.check(value, where)


def text(value, where: str) -> None:
    if not isinstance(value, str) or not value:
        raise InputError(f"{where}: must be a non-empty string, got {value!r:.40}")


def flag(value, where: str) -> None:
    if not isinstance(value, bool):
        raise InputError(f"{where}: must be true or false, got {value!r:.40}")


def digest(value, where: str) -> None:
    if not (isinstance(value, str) and len(value) == 64 and set(value) <= set(string.hexdigits.lower())):
        raise InputError(f"{where}: must be 64 lowercase hexadecimal digits (a SHA-256), got {value!r:.70}")


def pair(kind: str, test):
    def check(value, where: str) -> None:
        if not (isinstance(value, list) and len(value) == 2 and all(map(test, value))):
            raise InputError(f"{where}: must be a pair of {kind} [x, y], got {value!r:.60}")
    return check


cell = pair("integers", lambda v: isinstance(v, int) and not isinstance(v, bool))
point = pair("finite numbers", lambda v: is_number(v) and math.isfinite(v))


def optional(check):
    return lambda value, where: None if value is None else check(value, where)


def list_of(check, *, non_empty: bool = False):
    def checks(value, where: str) -> None:
        if not isinstance(value, list) or (non_empty and not value):
            raise InputError(f"{where}: must be a {'non-empty ' if non_empty else ''}list")
        for k, v in enumerate(value):
            check(v, f"{where}[{k}]")
    return checks


def obj(fields: dict):
    """An object holding every key of ``fields`` (name -> check); other keys are allowed."""
    def check(value, where: str) -> None:
        if not isinstance(value, dict):
            raise InputError(f"{where + ': ' if where else ''}must be an object, got {type(value).__name__}")
        for key, field_check in fields.items():
            if key not in value:
                raise InputError(f"{where + '.' if where else ''}{key}: missing field")
            field_check(value[key], f"{where + '.' if where else ''}{key}")
    return check


NUMBER = ranged(Range())
NON_NEGATIVE = ranged(Range(lo=0.0, hi=sys.float_info.max))
SEED = ranged(Range(lo=0, hi=2**64 - 1, integer=True))
LEVELS = ranged(Range(lo=1, hi=MAX_LEVELS, integer=True))
INDEX = ranged(Range(lo=0, hi=2**63 - 1, integer=True))


def numbers(value, where: str) -> None:
    """A list of finite numbers, checked in bulk (a decision holds thousands), the first bad
    entry named."""
    if not (isinstance(value, list) and all(map(is_number, value)) and all(map(math.isfinite, value))):
        list_of(NUMBER)(value, where)


def sites(value, where: str) -> None:
    if not isinstance(value, str) or set(value) - set("MUD"):
        raise InputError(f"{where}: must be a string of M (MD), U (UAV) and D (DC), one per task, got {value!r:.40}")


def decision(value, where: str) -> None:
    """A compact decision (``answers.compact_decision``): per-task lists as long as ``site``,
    per-MD lists of one length; the scenario's own n and K are checked where it is built."""
    obj({"site": sites, **{k: numbers for k in ("channels", "p_md", "f_md", "p_uav", "f_uav")}})(value, where)
    for key in ("channels", "p_uav", "f_uav"):
        if len(value[key]) != len(value["site"]):
            raise InputError(f"{where}.{key}: {len(value[key])} entries for {len(value['site'])} tasks")
    if len(value["p_md"]) != len(value["f_md"]):
        raise InputError(f"{where}.f_md: {len(value['f_md'])} entries for {len(value['p_md'])} MDs in p_md")


def fleet_decision(value, where: str) -> None:
    """A compact fleet decision: a ``decision`` with ``uav``, one integer UAV index >= 0
    per task (its range ``[0, U)`` is the model's check, ``uav[k]``)."""
    decision(value, where)
    obj({"uav": list_of(INDEX)})(value, where)
    if len(value["uav"]) != len(value["site"]):
        raise InputError(f"{where}.uav: {len(value['uav'])} entries for {len(value['site'])} tasks")


def points(value, where: str) -> None:
    """A non-empty list of points ``[x, y]`` (a fleet's positions, one per UAV)."""
    list_of(point, non_empty=True)(value, where)


def prices(value, where: str) -> None:
    """A non-empty list of numbers >= 0 (a fleet's budget prices, one per UAV)."""
    list_of(NON_NEGATIVE, non_empty=True)(value, where)
