"""The released set file ``compare/bench/data/uavfog-bench-1.json`` (docs/bench.md "Set file").

One JSON object: ``format`` (``uavfog-bench/1``), ``solved_gap``, ``built`` (what built
it), ``instances``: per instance ``id``, ``family``, ``kind``, ``recipe``, ``sha256`` (of
``instances.scenario_bytes``) and ``certificate`` (``compare.bench.certify``). Written with
one instance per line, so a diff shows which instance changed.

``RELEASED_SHA256`` is the published digest of the released file's bytes: ``read`` says
whether a file is the release. Every entry is checked when it is read (``ENTRY_FIELDS``,
``RECIPE_FIELDS``, ``CERTIFICATE_FIELDS``: presence, type and range of every field the
commands use, ids unique), so a malformed file is one ``InputError`` naming the file, the
instance and the field, never a failure half-way through a command.
"""

from __future__ import annotations

import hashlib
import json
import math
import string
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from compare.bench import SOLVED_GAP, VERSION
from compare.bench.instances import FAMILIES, KINDS, Instance
from formulations.core.errors import InputError
from formulations.core.jsonfile import parse_json, read_text
from formulations.core.model import is_number
from formulations.core.result import json_value
from formulations.core.scenario import PRESETS, Range, fixed_eps, preset_params
from formulations.data import MAPS

FILE_NAME = "uavfog-bench-1.json"
#: The SHA-256 of the released set file's bytes, published here and in docs/bench.md: a set
#: file with another digest is not the release (``bench verify`` re-proves all of it).
RELEASED_SHA256 = "694e242356b13d10945274ba071717290cbe213ce78888f065d0dbb41603bc59"
#: Most channel levels a stored Lagrangian certificate may ask ``verify`` to recompute on
#: (the released set uses 600; the recomputation's memory grows with levels times tasks).
MAX_LEVELS = 10_000


@dataclass(frozen=True)
class Entry:
    """One released instance: the instance, its scenario hash and its certificate."""

    instance: Instance
    sha256: str
    certificate: dict

    def to_json(self) -> dict:
        i = self.instance
        return {"id": i.id, "family": i.family, "kind": i.kind, "recipe": i.recipe, "sha256": self.sha256,
                "certificate": self.certificate}


def released_path() -> Path:
    """The set file shipped with the package."""
    return Path(str(resources.files("compare.bench") / "data" / FILE_NAME))


@dataclass(frozen=True)
class SetFile:
    """A read set file: its ``path``, ``entries``, the ``sha256`` of its bytes and whether
    that is the published digest of the release (``released``)."""

    path: Path
    entries: list[Entry]
    sha256: str

    @property
    def released(self) -> bool:
        return self.sha256 == RELEASED_SHA256


def read(path: str | Path | None = None) -> SetFile:
    """A set file (default: the released one), every entry checked (module doc); the digest
    is of the very bytes parsed. InputError naming the file, instance and field otherwise."""
    path = Path(path) if path is not None else released_path()
    text = read_text(path, "benchmark set")
    obj = parse_json(text, str(path))
    if not isinstance(obj, dict) or obj.get("format") != VERSION or not isinstance(obj.get("instances"), list):
        raise InputError(f"{path}: not a {VERSION} set file")
    entries, first = [], {}
    for k, item in enumerate(obj["instances"]):
        where = _instance_name(k, item)
        try:
            entry = checked_entry(item)
        except InputError as exc:
            raise InputError(f"{path}: {where}: {exc}") from None
        if entry.instance.id in first:
            raise InputError(f"{path}: {where}: id: repeats instances[{first[entry.instance.id]}]'s id")
        first[entry.instance.id] = k
        entries.append(entry)
    return SetFile(path=path, entries=entries, sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())


def _instance_name(k: int, item) -> str:
    """``instances[k] (id 'x')``, or ``instances[k]`` for an entry without a string id."""
    name = item.get("id") if isinstance(item, dict) else None
    return f"instances[{k}]" + (f" (id {name!r})" if isinstance(name, str) else "")


def load(path: str | Path | None = None) -> list[Entry]:
    """The checked entries of a set file (``read``; default: the released one)."""
    return read(path).entries


# ---------------------------------------------------------------------------------------
# What an entry holds (docs/bench.md "Set file")
# ---------------------------------------------------------------------------------------


def _ranged(rng: Range):
    return lambda value, where: rng.check(value, where)


def _text(value, where: str) -> None:
    if not isinstance(value, str) or not value:
        raise InputError(f"{where}: must be a non-empty string, got {value!r:.40}")


def _flag(value, where: str) -> None:
    if not isinstance(value, bool):
        raise InputError(f"{where}: must be true or false, got {value!r:.40}")


def _digest(value, where: str) -> None:
    if not (isinstance(value, str) and len(value) == 64 and set(value) <= set(string.hexdigits.lower())):
        raise InputError(f"{where}: must be 64 lowercase hexadecimal digits (a SHA-256), got {value!r:.70}")


def _pair(kind: str, test):
    def check(value, where: str) -> None:
        if not (isinstance(value, list) and len(value) == 2 and all(map(test, value))):
            raise InputError(f"{where}: must be a pair of {kind} [x, y], got {value!r:.60}")
    return check


_cell = _pair("integers", lambda v: isinstance(v, int) and not isinstance(v, bool))
_point = _pair("finite numbers", lambda v: is_number(v) and math.isfinite(v))


def _optional(check):
    return lambda value, where: None if value is None else check(value, where)


def _list_of(check, *, non_empty: bool = False):
    def checks(value, where: str) -> None:
        if not isinstance(value, list) or (non_empty and not value):
            raise InputError(f"{where}: must be a {'non-empty ' if non_empty else ''}list")
        for k, v in enumerate(value):
            check(v, f"{where}[{k}]")
    return checks


def _object(fields: dict):
    """An object holding every key of ``fields`` (name -> check); other keys are allowed."""
    def check(value, where: str) -> None:
        if not isinstance(value, dict):
            raise InputError(f"{where + ': ' if where else ''}must be an object, got {type(value).__name__}")
        for key, field_check in fields.items():
            if key not in value:
                raise InputError(f"{where + '.' if where else ''}{key}: missing field")
            field_check(value[key], f"{where + '.' if where else ''}{key}")
    return check


NUMBER = _ranged(Range())
NON_NEGATIVE = _ranged(Range(lo=0.0, hi=sys.float_info.max))
SEED = _ranged(Range(lo=0, hi=2**64 - 1, integer=True))
LEVELS = _ranged(Range(lo=1, hi=MAX_LEVELS, integer=True))


def _numbers(value, where: str) -> None:
    """A list of finite numbers, checked in bulk (a decision holds thousands), the first bad
    entry named."""
    if not (isinstance(value, list) and all(map(is_number, value)) and all(map(math.isfinite, value))):
        _list_of(NUMBER)(value, where)


def _sites(value, where: str) -> None:
    if not isinstance(value, str) or set(value) - set("MUD"):
        raise InputError(f"{where}: must be a string of M (MD), U (UAV) and D (DC), one per task, got {value!r:.40}")


def _decision(value, where: str) -> None:
    """A compact decision (``answers.compact_decision``): per-task lists as long as ``site``,
    per-MD lists of one length; the scenario's own n and K are checked where it is built."""
    _object({"site": _sites, **{k: _numbers for k in ("channels", "p_md", "f_md", "p_uav", "f_uav")}})(value, where)
    for key in ("channels", "p_uav", "f_uav"):
        if len(value[key]) != len(value["site"]):
            raise InputError(f"{where}.{key}: {len(value[key])} entries for {len(value['site'])} tasks")
    if len(value["p_md"]) != len(value["f_md"]):
        raise InputError(f"{where}.f_md: {len(value['f_md'])} entries for {len(value['p_md'])} MDs in p_md")


ENTRY_FIELDS = {"id": _text, "family": _ranged(Range(choices=FAMILIES)), "kind": _ranged(Range(choices=KINDS)),
                "recipe": _object({}), "sha256": _digest, "certificate": _object({})}
_GENERATED = {"preset": _ranged(Range(choices=tuple(PRESETS))), "seed": SEED, "overrides": _object({})}
RECIPE_FIELDS = {
    "assignment": {**_GENERATED, "at": _point},
    "path": {"map": _ranged(Range(choices=MAPS)), "scen_row": SEED, "start": _cell, "goal": _cell,
             "optimal_length": NON_NEGATIVE},
    "mission": _GENERATED,
}
_PROVEN = {"value": NUMBER, "bound": NUMBER, "proof": _object({"procedure": _text}), "gap": NON_NEGATIVE,
           "solved": _flag, "time_s": NON_NEGATIVE}
CERTIFICATE_FIELDS = {
    "assignment": {**_PROVEN, "bound_source": _ranged(Range(choices=("milp", "lagrangian"))), "decision": _decision,
                   "lagrangian": _object({"lam": NON_NEGATIVE, "mu": NON_NEGATIVE, "n_levels": LEVELS, "value": NUMBER})},
    "path": {**_PROVEN, "bound_source": _ranged(Range(choices=("exact-planner",))), "path": _list_of(_cell, non_empty=True),
             "octile": _object({"value": NON_NEGATIVE, "movingai": NON_NEGATIVE}), "euclid_bound": NON_NEGATIVE},
    "mission": {**_PROVEN, "bound_source": _ranged(Range(choices=("global-stop",))), "stop_cell": _optional(_cell),
                "decision": _decision},
}


def checked_entry(item) -> Entry:
    """One entry of a set file, every field checked (``ENTRY_FIELDS``, then the kind's
    ``RECIPE_FIELDS`` and ``CERTIFICATE_FIELDS``, then the recipe's parameters and
    position), as an ``Entry``; InputError naming the field otherwise."""
    _object(ENTRY_FIELDS)(item, "")
    kind = item["kind"]
    _object(RECIPE_FIELDS[kind])(item["recipe"], "recipe")
    _object(CERTIFICATE_FIELDS[kind])(item["certificate"], "certificate")
    if kind != "path":
        _check_parameters(item["recipe"])
    return Entry(Instance(item["id"], item["family"], kind, item["recipe"]), item["sha256"], item["certificate"])


def _check_parameters(recipe: dict) -> None:
    """The recipe's preset with its overrides is a valid parameter set (``preset_params``),
    and an assignment's position lies in its area ``[0, S)^2``."""
    try:
        params = preset_params(recipe["preset"], recipe["overrides"])
        fixed_eps(recipe["overrides"], option="eps")
    except InputError as exc:
        raise InputError(f"recipe.overrides: {exc}") from None
    at = recipe.get("at")
    if at is not None and not all(0.0 <= v < params.S for v in at):
        raise InputError(f"recipe.at: {at} lies outside the area [0, {params.S:g})^2")


def dumps(entries, built: dict) -> str:
    """The set file's text (module doc)."""
    head = {"format": VERSION, "solved_gap": SOLVED_GAP, "built": built}
    lines = [json.dumps(json_value(e.to_json()), separators=(",", ":"), allow_nan=False) for e in entries]
    head_text = json.dumps(json_value(head), separators=(",", ":"))[:-1]
    return head_text + ',"instances":[\n' + ",\n".join(lines) + "\n]}\n"


def by_id(entries) -> dict[str, Entry]:
    return {e.instance.id: e for e in entries}
