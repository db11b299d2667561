"""The set files: the versions shipped in ``compare/benchset/data`` (docs/bench.md "Versions",
"Set file") and any other (a rebuilt set).

One JSON object: ``format`` (the version, ``uavfog-bench/1`` or ``uavfog-bench/2``),
``solved_gap``, ``built`` (what built it), ``instances``: per instance ``id``, ``family``,
``kind``, ``recipe``, ``sha256`` (of the kind's scenario bytes) and ``certificate``
(``compare.benchset.kinds``). Written with one instance per line, so a diff shows which
instance changed.

``VERSIONS`` names the shipped files and their published digests (none while a version is
in preparation): ``read`` says whether a file is its version's release. Every entry is
checked when it is read (``entry_fields`` and the kind's fields in ``kinds.KINDS``:
presence, type and range of every field the commands use, ids unique), so a malformed file
is one ``InputError`` naming the file, the instance and the field, never a failure half-way
through a command.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from compare.benchset import DEFAULT_SET, SOLVED_GAP, VERSION_1, VERSION_2
from compare.benchset import fields as f
from compare.benchset.instances import FAMILIES_OF, Instance
from compare.benchset.kinds import KINDS
from formulations.core.errors import InputError
from formulations.core.jsonfile import parse_json, read_text
from formulations.core.result import json_value
from formulations.core.scenario import Range, fixed_eps, preset_params


@dataclass(frozen=True)
class Version:
    """A version shipped with the package: its ``name``, its file in ``compare/benchset/data``
    and the published SHA-256 of that file's bytes (None: in preparation, not released)."""

    name: str
    file_name: str
    sha256: str | None

    @property
    def path(self) -> Path:
        return Path(str(resources.files("compare.benchset") / "data" / self.file_name))


VERSIONS = {v.name: v for v in (
    Version(VERSION_1, "uavfog-bench-1.json", "694e242356b13d10945274ba071717290cbe213ce78888f065d0dbb41603bc59"),
    Version(VERSION_2, "uavfog-bench-2.json", None),
)}
#: The SHA-256 of version 1's released file, published here and in docs/bench.md: a set
#: file with another digest is not that release (``bench verify`` re-proves it).
RELEASED_SHA256 = VERSIONS[VERSION_1].sha256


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
    """Version 1's set file shipped with the package."""
    return VERSIONS[VERSION_1].path


@dataclass(frozen=True)
class SetFile:
    """A read set file: its ``path``, ``version`` (its ``format``), ``entries``, the
    ``sha256`` of its bytes and whether that is its version's published digest (``released``)."""

    path: Path
    version: str
    entries: list[Entry]
    sha256: str

    @property
    def released(self) -> bool:
        return self.sha256 == VERSIONS[self.version].sha256


def set_path(source: str | Path | None) -> Path:
    """The file of ``source``: a shipped version by name (``VERSIONS``; None: ``DEFAULT_SET``)
    or a set file's path."""
    if source is None or str(source) in VERSIONS:
        return VERSIONS[str(source or DEFAULT_SET)].path
    return Path(source)


def read(source: str | Path | None = None) -> SetFile:
    """A set file (``set_path``: a version's name, a path, None for ``DEFAULT_SET``), every
    entry checked (module doc); the digest is of the very bytes parsed. InputError naming
    the file, instance and field otherwise."""
    path = set_path(source)
    text = read_text(path, "benchmark set")
    obj = parse_json(text, str(path))
    version = obj.get("format") if isinstance(obj, dict) else None
    if version not in VERSIONS or not isinstance(obj.get("instances"), list):
        raise InputError(f"{path}: not a set file of {' or '.join(VERSIONS)} (its format)")
    entries, first = [], {}
    for k, item in enumerate(obj["instances"]):
        where = _instance_name(k, item)
        try:
            entry = checked_entry(item, version)
        except InputError as exc:
            raise InputError(f"{path}: {where}: {exc}") from None
        if entry.instance.id in first:
            raise InputError(f"{path}: {where}: id: repeats instances[{first[entry.instance.id]}]'s id")
        first[entry.instance.id] = k
        entries.append(entry)
    return SetFile(path=path, version=version, entries=entries, sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())


def _instance_name(k: int, item) -> str:
    """``instances[k] (id 'x')``, or ``instances[k]`` for an entry without a string id."""
    name = item.get("id") if isinstance(item, dict) else None
    return f"instances[{k}]" + (f" (id {name!r})" if isinstance(name, str) else "")


def vouched_ids(set_file: SetFile) -> set[str]:
    """The ids of the entries whose bounds a published digest vouches for: all of a released
    file's; of a file of another version, each entry equal (as JSON) to the entry of the same
    id in a released version's shipped file (a later version's copy of an earlier one's
    instance). A file of a released version with another digest (an edited copy, a subset)
    has none: every one of its bounds is re-proved."""
    if set_file.released:
        return {e.instance.id for e in set_file.entries}
    out = set()
    for version in VERSIONS.values():
        if version.sha256 is None or version.name == set_file.version:
            continue
        shipped = read(version.name)
        if not shipped.released:
            continue
        theirs = by_id(shipped.entries)
        out |= {e.instance.id for e in set_file.entries
                if e.instance.id in theirs and theirs[e.instance.id].to_json() == e.to_json()}
    return out


def load(source: str | Path | None = None) -> list[Entry]:
    """The checked entries of a set file (``read``)."""
    return read(source).entries


# ---------------------------------------------------------------------------------------
# What an entry holds (docs/bench.md "Set file")
# ---------------------------------------------------------------------------------------


def entry_fields(version: str) -> dict:
    """The fields every entry of a ``version`` set file holds (then its kind's, ``KINDS``)."""
    return {"id": f.text, "family": f.ranged(Range(choices=FAMILIES_OF[version])),
            "kind": f.ranged(Range(choices=tuple(KINDS))), "recipe": f.obj({}), "sha256": f.digest,
            "certificate": f.obj({})}


def checked_entry(item, version: str = VERSION_1) -> Entry:
    """One entry of a ``version`` set file, every field checked (``entry_fields``, then the
    kind's recipe and certificate fields, ``kinds.KINDS``, then the recipe's parameters and
    position), as an ``Entry``; InputError naming the field otherwise."""
    f.obj(entry_fields(version))(item, "")
    kind = KINDS[item["kind"]]
    f.obj(kind.recipe)(item["recipe"], "recipe")
    f.obj(kind.certificate)(item["certificate"], "certificate")
    if kind.generated:
        _check_parameters(item["recipe"], kind.name)
    return Entry(Instance(item["id"], item["family"], kind.name, item["recipe"]), item["sha256"], item["certificate"])


def _check_parameters(recipe: dict, kind: str) -> None:
    """The recipe's preset with its overrides is a valid parameter set (``preset_params``)
    of one UAV unless ``kind`` is a fleet's (``FLEET_KINDS``), an assignment's position lies
    in its area ``[0, S)^2``, and a fleet-assignment's positions do, one per UAV (``n_uav``)."""
    try:
        params = preset_params(recipe["preset"], recipe["overrides"])
        fixed_eps(recipe["overrides"], option="eps")
    except InputError as exc:
        raise InputError(f"recipe.overrides: {exc}") from None
    fleet = kind in FLEET_KINDS
    if not fleet and params.n_uav != 1:
        raise InputError(f"recipe.overrides.n_uav: a {kind} instance has one UAV (a fleet's kinds: {', '.join(FLEET_KINDS)})")
    if "at" not in recipe:
        return
    points = recipe["at"] if fleet else [recipe["at"]]
    if fleet and len(points) != params.n_uav:
        raise InputError(f"recipe.at: {len(points)} positions for a fleet of n_uav = {params.n_uav} UAVs")
    for k, point in enumerate(points):
        if not all(0.0 <= v < params.S for v in point):
            where = "recipe.at" + (f"[{k}]" if fleet else "")
            raise InputError(f"{where}: {point} lies outside the area [0, {params.S:g})^2")


#: The kinds whose recipe may have ``n_uav > 1`` (every other kind has one UAV).
FLEET_KINDS = ("fleet-assignment", "fleet-mission")


def dumps(entries, built: dict, version: str = VERSION_1) -> str:
    """The text of a ``version`` set file (module doc)."""
    head = {"format": version, "solved_gap": SOLVED_GAP, "built": built}
    lines = [json.dumps(json_value(e.to_json()), separators=(",", ":"), allow_nan=False) for e in entries]
    head_text = json.dumps(json_value(head), separators=(",", ":"))[:-1]
    return head_text + ',"instances":[\n' + ",\n".join(lines) + "\n]}\n"


def by_id(entries) -> dict[str, Entry]:
    return {e.instance.id: e for e in entries}
