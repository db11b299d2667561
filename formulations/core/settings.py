"""Method settings: what every field accepts, declared once next to the field, and the one
checker that runs wherever a settings object is made (docs/interface.md section 10).

A method's settings are a frozen keyword-only dataclass deriving from ``Settings``. Each
field is declared with ``setting(default, Range(...), ...)``:

- ``Range`` (``formulations.core.ranges``, the parameter table's): the numbers or names
  the field accepts; a bool default accepts true or false;
- ``none``: what None means, where the field may be None (without it None is refused);
- ``rules``: conditions that involve other fields or the machine (``Rule``: ``n_elites``
  below ``pop_size``, an installed solver);
- ``scales``: the size of the problem the field multiplies in what the method allocates;
- ``uses`` and ``needs``, for a field holding nested settings (``termination``): the
  nested fields the method reads (the others must keep their defaults, and ``--option``
  does not offer them) and those it cannot do without (not None).

``Settings.__post_init__`` runs ``check``, so constructing, ``dataclasses.replace`` and
``--option`` all refuse a value outside what its field accepts with one ``SettingError``
(an ``InputError``, exit 2) naming the key and the range; a class never writes checks of
its own. Nested settings are checked by their own class when they are made.

What a setting allocates grows with the problem, which the settings do not know: before a
method runs, ``check_allocation`` multiplies every field that ``scales`` with its size of
the problem (``problem_sizes``) and refuses a product above ``MAX_ENTRIES``.
"""

from __future__ import annotations

import functools
from dataclasses import MISSING, dataclass, field, fields, is_dataclass
from typing import Callable

from formulations.core.errors import InputError
from formulations.core.ranges import Range, num_text

#: The most array entries one setting may make a method allocate: the setting times the
#: size it scales with (2^28 entries, 2 GiB of float64).
MAX_ENTRIES = 2**28
#: ``MAX_ENTRIES`` as the docs write it.
MAX_ENTRIES_TEXT = f"2^{MAX_ENTRIES.bit_length() - 1}"
#: The sizes a setting may scale with: ``tasks`` (n), ``genes`` (the length of a PSO
#: particle or GA genome, at most 5 per task and 2 per MD) and ``cells`` (of the grid).
SIZES = ("tasks", "genes", "cells")


class SettingError(InputError):
    """A settings value its field does not accept: ``key`` (dotted below a nested group)
    and ``reason``; ``owner`` the settings class (empty for a lone value)."""

    def __init__(self, owner: str, key: str, reason: str):
        super().__init__(f"{owner}: {key}: {reason}" if owner else f"{key}: {reason}")
        self.owner, self.key, self.reason = owner, key, reason


@dataclass(frozen=True)
class Rule:
    """A condition of one field that involves others or the machine: ``holds(settings)``;
    ``text`` what it requires, as the docs show it; ``detail()`` what the machine adds to
    the message (the installed solvers); ``key`` the dotted key it is reported on when it
    is not the field's own (a nested field)."""

    text: str
    holds: Callable[[object], bool]
    key: str | None = None
    detail: Callable[[], str] | None = None


def setting(default=MISSING, range: Range | None = None, *, none: str = "", rules: tuple[Rule, ...] = (),
            scales: str | None = None, uses: tuple[str, ...] | None = None, needs: tuple[str, ...] = ()):
    """A settings field (module doc): its default, ``Range``, what None means, ``rules``,
    the size it ``scales`` with (``SIZES``), and for nested settings the fields it
    ``uses`` and ``needs``."""
    if scales is not None and scales not in SIZES:
        raise ValueError(f"scales must be one of {SIZES}, got {scales!r}")
    return field(default=default, metadata={"range": range, "none": none, "rules": rules, "scales": scales,
                                            "uses": uses, "needs": needs})


class Settings:
    """Base class of every method's settings: construction runs ``check``."""

    def __post_init__(self):
        check(self)


def check(settings) -> None:
    """Every field of ``settings`` against its declaration, then every field's rules
    (``SettingError`` on the first that fails)."""
    owner = type(settings).__name__
    for f in fields(settings):
        check_value(f, getattr(settings, f.name), owner)
    for f in fields(settings):
        for rule in f.metadata.get("rules", ()):
            if not rule.holds(settings):
                key = rule.key or f.name
                extra = f" ({rule.detail()})" if rule.detail else ""
                raise SettingError(owner, key, f"must be {rule.text}{extra}, got {dotted(settings, key)!r}")


def dotted(obj, key: str):
    """``obj.a.b`` for ``key`` ``a.b``."""
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def check_value(f, value, owner: str, key: str | None = None):
    """``value`` of field ``f`` as it accepts it (an int stays an int, a number of a float
    field becomes a float), or ``SettingError`` naming ``key`` (default the field's name)."""
    key = key or f.name
    meta = f.metadata
    if value is None:
        if meta.get("none"):
            return None
        raise SettingError(owner, key, f"must be {accepted(f)}, got None")
    default = default_of(f)
    if isinstance(default, bool) and not isinstance(value, bool):
        raise SettingError(owner, key, f"must be true or false, got {value!r}")
    if is_dataclass(default):
        if not isinstance(value, type(default)):
            raise SettingError(owner, key, f"must be a {type(default).__name__}, got {value!r}")
        _check_nested(value, meta, owner, key)
    if meta.get("range") is None:
        return value
    try:
        return meta["range"].check(value, key)
    except InputError as exc:
        raise SettingError(owner, key, str(exc).removeprefix(f"{key}: ")) from None


def _check_nested(group, meta, owner: str, key: str) -> None:
    """The fields of nested settings ``group`` outside ``uses`` must keep their defaults,
    those in ``needs`` must not be None."""
    used = meta.get("uses")
    for f in fields(group):
        value = getattr(group, f.name)
        if used is not None and f.name not in used and value != default_of(f):
            raise SettingError(owner, f"{key}.{f.name}",
                               f"not used by this method (it reads {', '.join(f'{key}.{u}' for u in used)})")
        if value is None and f.name in meta.get("needs", ()):
            raise SettingError(owner, f"{key}.{f.name}", f"must be set for this method ({accepted(f, required=True)})")


def default_of(f):
    """A field's default (its factory's value), None without one."""
    if f.default is not MISSING:
        return f.default
    return f.default_factory() if f.default_factory is not MISSING else None


def uses(f) -> tuple[str, ...] | None:
    """The nested fields a method reads from field ``f`` holding nested settings (None: all)."""
    return f.metadata.get("uses")


def accepted(f, *, required: bool = False) -> str:
    """What field ``f`` accepts, in the docs' words: ``integer in [1, 100000]``, ``true or
    false``, ``cheap | dual``, its rules' texts; ``or null (no limit)`` where None is
    allowed (and not ``required`` by the settings holding it); ``n_ants x cells at most 2^28``
    where the field scales."""
    meta = f.metadata
    rng = meta.get("range")
    parts = [rng.text()] if rng is not None else ["true or false"] if isinstance(default_of(f), bool) else []
    parts += [r.text for r in meta.get("rules", ()) if r.key is None]
    text = "; ".join(parts)
    if meta.get("none") and not required:
        text = f"{text} or null ({meta['none']})" if text else f"null ({meta['none']})"
    if meta.get("scales"):
        text += f"; {f.name} x {meta['scales']} at most {MAX_ENTRIES_TEXT}"
    return text


def nested_rules(f, key: str) -> tuple[Rule, ...]:
    """The rules field ``f`` (nested settings) reports on its nested field ``key``."""
    return tuple(r for r in f.metadata.get("rules", ()) if r.key == f"{f.name}.{key}")


@functools.lru_cache(maxsize=None)
def _scaling_fields(cls) -> tuple:
    return tuple(f for f in fields(cls) if f.metadata.get("scales") or is_dataclass(default_of(f)))


def check_allocation(settings, sizes: dict[str, int], owner: str) -> None:
    """InputError (exit 2) naming ``owner`` (``method 'pso'``) when a field of ``settings``
    (nested ones included) that ``scales`` with a size in ``sizes`` makes a product above
    ``MAX_ENTRIES``; nothing for settings that do not derive from ``Settings``."""
    if not isinstance(settings, Settings):
        return
    for key, value, size in _scaled(settings):
        n = sizes.get(size, 0)
        if value * n > MAX_ENTRIES:
            raise InputError(f"{owner}: {key} = {value} times {n} {size} is {num_text(float(value * n))} "
                             f"entries, above the cap {MAX_ENTRIES_TEXT} (docs/interface.md section 10); lower {key}")


def _scaled(settings, prefix: str = ""):
    """``(dotted key, value, size)`` of every field that scales, nested settings included."""
    for f in _scaling_fields(type(settings)):
        value = getattr(settings, f.name)
        if isinstance(value, Settings):
            yield from _scaled(value, f"{prefix}{f.name}.")
        elif f.metadata.get("scales") and value is not None:
            yield f"{prefix}{f.name}", value, f.metadata["scales"]


def problem_sizes(*, scenario=None, grid=None) -> dict[str, int]:
    """``SIZES`` of a batch (``scenario``: its tasks, genes and grid cells) or of a grid."""
    out = {}
    if scenario is not None:
        n, K = scenario.n_tasks, scenario.K
        out.update(tasks=n, genes=5 * n + 2 * K)
        grid = scenario.grid
    if grid is not None:
        out["cells"] = grid.width * grid.height
    return out
