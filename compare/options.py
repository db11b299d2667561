"""A method's settings from ``KEY=VALUE`` options (docs/interface.md "Method options").

``--option KEY=VALUE`` (``solve``, ``plan``) and ``--assign-option``, ``--planner-option``,
``--stop-option`` (``mission``) set fields of the method's settings dataclass
(``formulations.registry``): ``KEY`` is a field name, dots reach into a nested settings
dataclass (``relax.n_levels=300``, ``termination.patience=3``); ``VALUE`` is a JSON literal (``20``,
``0.5``, ``true``, ``null``, ``[1, 2]``, ``"text"``), else a Python literal (``True``,
``None``, ``(1, 2)``), else the bare text as a string (``solver=HIGHS``). Every value is
checked against the field's type (int, float, bool, str, tuple, optional, nested settings)
before the dataclass is built: an unknown key or a value of the wrong type is an
``InputError`` (exit 2) naming the option, the key and the valid keys (with a close match
when there is one). The same checks apply to ``options={...}`` of ``import uavfog``.
"""

from __future__ import annotations

import ast
import difflib
import math
import types
import typing
from dataclasses import MISSING, dataclass, fields, is_dataclass, replace

from formulations import registry
from formulations.core import jsonfile
from formulations.core.errors import InputError, one_line


@dataclass(frozen=True)
class SettingInfo:
    """One settings field, nested fields flattened to a dotted ``key``."""

    key: str
    type: str
    default: object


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


def check_values(cls, values: dict, option: str = "--option", *, method: str | None = None, prefix: str = "") -> dict:
    """``values`` checked against the fields of dataclass ``cls`` (module doc); returns them
    converted (ints for float fields become floats, lists become tuples), a nested group as
    its field's default with the given keys replaced."""
    hints = typing.get_type_hints(cls)
    defaults = {f.name: _default(f) for f in fields(cls)}
    out = {}
    for key, value in values.items():
        if key not in defaults:
            raise InputError(_unknown_key(cls, prefix, key, option, method))
        typ = hints[key]
        group = _dataclass_of(typ)
        if group is not None and isinstance(value, dict):
            inner = check_values(group, value, option, method=method, prefix=f"{prefix}{key}.")
            base = defaults[key]
            out[key] = _construct(replace, base, inner, option) if is_dataclass(base) else _construct(group, None, inner, option)
        elif group is not None and value is not None and not is_dataclass(value):
            keys = ", ".join(f"{prefix}{key}.{i.key}" for i in describe(group))
            raise InputError(f"{option}: {prefix}{key} is a group of settings: set its keys ({keys})")
        else:
            out[key] = _coerce(value, typ, f"{prefix}{key}", option)
    return out


def build(cls, values: dict | None, option: str = "--option", *, method: str | None = None):
    """The dataclass ``cls`` from checked ``values`` (defaults elsewhere)."""
    checked = check_values(cls, nested(values, option), option, method=method)
    try:
        return registry.build_settings(cls, checked)
    except (ValueError, TypeError) as exc:  # the dataclass's own checks (__post_init__)
        raise InputError(f"{option}: {one_line(exc)}") from None


def method_settings(spec: registry.MethodSpec, values: dict | None, *, time_limit: float | None = None,
                    option: str = "--option"):
    """The settings of a registered method from checked ``values`` and a time limit
    (``MethodSpec.make_settings``); None for a method without settings and no values."""
    values = nested(values, option)
    cls = spec.settings_class()
    if cls is None and values:
        raise InputError(f"{option}: method {spec.name!r} takes no settings, got {', '.join(sorted(values))}")
    checked = {} if cls is None else check_values(cls, values, option, method=spec.name)
    try:
        return spec.make_settings(checked, time_limit=time_limit)
    except InputError:
        raise
    except (ValueError, TypeError) as exc:
        raise InputError(f"{option}: {one_line(exc)}") from None


def _default(f):
    if f.default is not MISSING:
        return f.default
    return f.default_factory() if f.default_factory is not MISSING else None


def _construct(make, base, values: dict, option: str):
    """``replace(base, **values)`` or ``cls(**values)``; the dataclass's own checks as InputError."""
    try:
        return make(base, **values) if base is not None else make(**values)
    except (ValueError, TypeError) as exc:
        raise InputError(f"{option}: {one_line(exc)}") from None


def describe(cls) -> list[SettingInfo]:
    """Every field of dataclass ``cls`` with its type and default, nested groups flattened."""
    if cls is None:
        return []
    hints = typing.get_type_hints(cls)
    out = []
    for f in fields(cls):
        default = _default(f)
        group = _dataclass_of(hints[f.name])
        if group is not None and (default is None or is_dataclass(default)):
            for inner in describe(group):
                value = _dotted(default, inner.key) if is_dataclass(default) else inner.default
                out.append(SettingInfo(f"{f.name}.{inner.key}", inner.type, value))
        else:
            out.append(SettingInfo(f.name, type_name(hints[f.name]), default))
    return out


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


def _unknown_key(cls, prefix: str, key: str, option: str, method: str | None) -> str:
    if not fields(cls):
        return f"{option}: {f'method {method!r}' if method else cls.__name__} takes no settings, got {prefix}{key}"
    close = difflib.get_close_matches(key, [f.name for f in fields(cls)], n=1)
    where = f" of method {method!r}" if method else f" of {cls.__name__}"
    hint = f" (did you mean {prefix}{close[0]}?)" if close else ""
    valid = ", ".join(prefix + i.key for i in describe(cls)) or "none"
    return f"{option}: unknown setting {prefix}{key}{where}{hint}; valid keys: {valid}"

