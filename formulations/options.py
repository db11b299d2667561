"""A method's settings from ``KEY=VALUE`` options (docs/interface.md "Method options").

``--option KEY=VALUE`` (``solve``, ``plan``) and ``--assign-option``, ``--planner-option``,
``--stop-option`` (``mission``) set fields of the method's settings dataclass
(``formulations.registry``): ``KEY`` is a field name, dots reach into a nested settings
dataclass (``relax.n_levels=300``, ``termination.patience=3``; of a nested group only the
fields the method uses, ``formulations.core.settings.uses``); ``VALUE`` is a JSON literal
(``20``, ``0.5``, ``true``, ``null``, ``[1, 2]``, ``"text"``), else a Python literal
(``True``, ``None``, ``(1, 2)``), else the bare text as a string (``solver=SCS``). Every
value is checked against the field's type (int, float, bool, str, tuple, optional, nested
settings) before the dataclass is built, and the dataclass checks its range when it is
built (``formulations.core.settings``): an unknown key, a value of the wrong type or out of
range is an ``InputError`` (exit 2) naming the option and the key (for an unknown key the
valid keys, with the one most likely meant: ``closest_key``). The same checks apply to
``options={...}`` of ``import uavfog``.
"""

from __future__ import annotations

import ast
import difflib
import math
import types
import typing
from dataclasses import dataclass, fields, is_dataclass, replace

from formulations import registry
from formulations.core import jsonfile
from formulations.core import settings as settings_rules
from formulations.core.errors import InputError, one_line
from formulations.core.settings import SettingError


@dataclass(frozen=True)
class SettingInfo:
    """One settings field, nested fields flattened to a dotted ``key``; ``range``: what it
    accepts (``formulations.core.settings.accepted``)."""

    key: str
    type: str
    default: object
    range: str = ""


def parse_value(text: str):
    """``VALUE`` of ``KEY=VALUE``: JSON literal, else Python literal, else the text itself."""
    try:
        return jsonfile.loads(text)
    except (ValueError, RecursionError):
        pass
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return text


def parse_items(items, option: str = "--option") -> dict:
    """``["a=1", "t.b=2"]`` -> ``{"a": 1, "t": {"b": 2}}`` (InputError naming ``option``)."""
    values: dict = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key or any(not part for part in key.split(".")):
            raise InputError(f"{option}: expected KEY=VALUE (KEY may be dotted, e.g. relax.n_levels=300), got {item!r}")
        _put(values, key.split("."), parse_value(raw), option)
    return values


def nested(values: dict | None, option: str = "options") -> dict:
    """A dict whose dotted keys (``{"termination.xi": 0.1}``) are nested like ``parse_items``'s."""
    out: dict = {}
    for key, value in (values or {}).items():
        if not isinstance(key, str) or not key:
            raise InputError(f"{option}: keys must be non-empty strings, got {key!r}")
        _put(out, key.split("."), nested(value, option) if isinstance(value, dict) else value, option)
    return out


def _put(values: dict, path: list[str], value, option: str) -> None:
    head, *rest = path
    if not rest:
        if isinstance(values.get(head), dict) and isinstance(value, dict):
            for k, v in value.items():
                _put(values[head], [k], v, option)
        else:
            values[head] = value
        return
    inner = values.setdefault(head, {})
    if not isinstance(inner, dict):
        raise InputError(f"{option}: {head} is given both as a value and as a group of settings")
    _put(inner, rest, value, option)


def check_values(cls, values: dict, option: str = "--option", *, method: str | None = None, prefix: str = "",
                 root=None, allowed=None) -> dict:
    """``values`` checked against the fields of dataclass ``cls`` (module doc; ``allowed``:
    the field names a nested group offers, None for all); returns them converted (ints for
    float fields become floats, lists become tuples), a nested group as its field's default
    with the given keys replaced. Messages name keys from the top (``root``, default
    ``cls``) with ``prefix``."""
    root = cls if root is None else root
    hints = typing.get_type_hints(cls)
    by_name = {f.name: f for f in fields(cls) if allowed is None or f.name in allowed}
    out = {}
    for key, value in values.items():
        if key not in by_name:
            raise InputError(_unknown_key(root, f"{prefix}{key}", option, method))
        typ = hints[key]
        group = _dataclass_of(typ)
        if group is not None and isinstance(value, dict):
            f = by_name[key]
            inner = check_values(group, value, option, method=method, prefix=f"{prefix}{key}.", root=root,
                                 allowed=settings_rules.uses(f))
            base = settings_rules.default_of(f)
            out[key] = (_construct(replace, base, inner, option, f"{prefix}{key}.") if is_dataclass(base)
                        else _construct(group, None, inner, option, f"{prefix}{key}."))
        elif group is not None and value is not None and not is_dataclass(value):
            keys = ", ".join(i.key for i in describe(root) if i.key.startswith(f"{prefix}{key}."))
            raise InputError(f"{option}: {prefix}{key} is a group of settings: set its keys ({keys})")
        else:
            out[key] = _coerce(value, typ, f"{prefix}{key}", option)
    return out


def build(cls, values: dict | None, option: str = "--option", *, method: str | None = None):
    """The dataclass ``cls`` from checked ``values`` (defaults elsewhere)."""
    checked = check_values(cls, nested(values, option), option, method=method)
    return _construct(lambda **given: registry.build_settings(cls, given), None, checked, option)


def method_settings(spec: registry.MethodSpec, values: dict | None, *, time_limit: float | None = None,
                    option: str = "--option"):
    """The settings of a registered method from checked ``values`` and a time limit
    (``MethodSpec.make_settings``); None for a method without settings and no values."""
    values = nested(values, option)
    time_limit = spec.time_limit(time_limit)
    cls = spec.settings_class()
    if cls is None and values:
        raise InputError(f"{option}: method {spec.name!r} takes no settings, got {', '.join(sorted(values))}")
    checked = {} if cls is None else check_values(cls, values, option, method=spec.name)
    try:
        return spec.make_settings(checked, time_limit=time_limit)
    except SettingError as exc:
        raise InputError(f"{option}: {exc.key}: {exc.reason}") from None
    except InputError:
        raise
    except (ValueError, TypeError) as exc:
        raise InputError(f"{option}: {one_line(exc)}") from None


def _construct(make, base, values: dict, option: str, prefix: str = ""):
    """``make(base, **values)`` (``replace``, ``build_settings``) or ``make(**values)``;
    what the settings refuse as InputError naming ``option`` and the dotted key."""
    try:
        return make(base, **values) if base is not None else make(**values)
    except SettingError as exc:
        raise InputError(f"{option}: {prefix}{exc.key}: {exc.reason}") from None
    except (ValueError, TypeError) as exc:  # a plug-in's own checks (__post_init__)
        raise InputError(f"{option}: {one_line(exc)}") from None


def describe(cls) -> list[SettingInfo]:
    """Every field of dataclass ``cls`` with its type, default and range, nested groups
    flattened to the fields the method uses (``formulations.core.settings.uses``)."""
    if cls is None:
        return []
    hints = typing.get_type_hints(cls)
    out = []
    for f in fields(cls):
        default = settings_rules.default_of(f)
        group = _dataclass_of(hints[f.name])
        if group is not None and (default is None or is_dataclass(default)):
            offered = settings_rules.uses(f)
            for inner in describe(group):
                if offered is not None and inner.key.split(".")[0] not in offered:
                    continue
                value = _dotted(default, inner.key) if is_dataclass(default) else inner.default
                needed = inner.key in f.metadata.get("needs", ())
                text = settings_rules.accepted(_field(group, inner.key), required=True) if needed else inner.range
                text = "; ".join([text, *(r.text for r in settings_rules.nested_rules(f, inner.key))])
                kind = inner.type.removesuffix(" | None") if needed else inner.type
                out.append(SettingInfo(f"{f.name}.{inner.key}", kind, value, text))
        else:
            out.append(SettingInfo(f.name, type_name(hints[f.name]), default, settings_rules.accepted(f)))
    return out


def _field(cls, key: str):
    """The field of dataclass ``cls`` named by the one-part ``key``."""
    return next(f for f in fields(cls) if f.name == key)


def _dotted(obj, key: str):
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def type_name(typ) -> str:
    """``int``, ``float | None``, ``tuple[str, ...]``: the type as a reader writes it."""
    if isinstance(typ, type) and not typing.get_args(typ):
        return typ.__name__
    return str(typ).replace("typing.", "").replace("NoneType", "None")


def _dataclass_of(typ):
    """The dataclass in ``typ`` (``Termination`` or ``Termination | None``), else None."""
    options = typing.get_args(typ) if _is_union(typ) else (typ,)
    found = [t for t in options if isinstance(t, type) and is_dataclass(t)]
    return found[0] if found else None


def _is_union(typ) -> bool:
    return typing.get_origin(typ) in (typing.Union, types.UnionType)


def _coerce(value, typ, key: str, option: str):
    """``value`` as field type ``typ`` (InputError naming ``key`` if it is not one)."""
    try:
        return _as(value, typ)
    except _Mismatch:
        raise InputError(f"{option}: {key}: expected {type_name(typ)}, got {value!r}") from None


class _Mismatch(Exception):
    pass


def _as(value, typ):
    if typ is typing.Any or typ is object:
        return value
    if _is_union(typ):
        for option in typing.get_args(typ):
            try:
                return _as(value, option)
            except _Mismatch:
                continue
        raise _Mismatch
    if typ is type(None):
        if value is None:
            return None
        raise _Mismatch
    if typ is bool:
        if isinstance(value, bool):
            return value
        raise _Mismatch
    if typ is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _Mismatch
    if typ is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
            return float(value)
        raise _Mismatch
    if typ is str:
        if isinstance(value, str):
            return value
        raise _Mismatch
    origin = typing.get_origin(typ) or typ
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise _Mismatch
        args = typing.get_args(typ)
        if not args:
            return tuple(value)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_as(v, args[0]) for v in value)
        if len(args) != len(value):
            raise _Mismatch
        return tuple(_as(v, t) for v, t in zip(value, args))
    if origin is dict:
        if isinstance(value, dict):
            return dict(value)
        raise _Mismatch
    if isinstance(origin, type) and isinstance(value, origin):
        return value
    raise _Mismatch


def _unknown_key(cls, key: str, option: str, method: str | None) -> str:
    where = f"method {method!r}" if method else cls.__name__
    if not fields(cls):
        return f"{option}: {where} takes no settings, got {key}"
    valid = [i.key for i in describe(cls)]
    close = closest_key(key, valid)
    hint = f" (did you mean {close}?)" if close else ""
    return f"{option}: unknown setting {key} of {where}{hint}; valid keys: {', '.join(valid) or 'none'}"


def closest_key(key: str, valid: list[str]) -> str | None:
    """The valid dotted key ``key`` most likely meant: one whose last part is ``key``'s last
    part (``patience`` -> ``termination.patience``), else the closest whole key, else the
    key whose last part is closest to ``key``'s."""
    last = key.rsplit(".", 1)[-1]
    same = [v for v in valid if v.rsplit(".", 1)[-1] == last]
    if same:
        return same[0]
    whole = difflib.get_close_matches(key, valid, n=1)
    if whole:
        return whole[0]
    tails = {v.rsplit(".", 1)[-1]: v for v in reversed(valid)}
    near = difflib.get_close_matches(last, list(tails), n=1)
    return tails[near[0]] if near else None


def settings_from(spec: registry.MethodSpec, options, label: str = "options", *, defaults: dict | None = None):
    """The method's settings from ``options``: a dict of values, ``KEY=VALUE`` texts, or a
    settings object taken as it is (checked when it was made); ``defaults``: values taken
    where the settings have the key, before ``options``."""
    if options is not None and not isinstance(options, (dict, list, tuple)):
        return options
    values = option_values(options, label)
    given = {}
    if defaults:
        keys = {i.key for i in describe(spec.settings_class())}
        given = {k: v for k, v in defaults.items() if k in keys}
    return method_settings(spec, {**given, **nested(values, label)}, option=label)


def option_values(options, label: str) -> dict | None:
    """Setting values from a dict, or from ``KEY=VALUE`` texts (``parse_items``)."""
    return parse_items(options, label) if isinstance(options, (list, tuple)) else options
