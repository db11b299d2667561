"""The released set file ``compare/benchset/data/uavfog-bench-1.json`` (docs/bench.md "Set file").

One JSON object: ``format`` (``uavfog-bench/1``), ``solved_gap``, ``built`` (what built
it), ``instances``: per instance ``id``, ``family``, ``kind``, ``recipe``, ``sha256`` (of
``instances.scenario_bytes``) and ``certificate`` (``compare.benchset.certify``). Written with
one instance per line, so a diff shows which instance changed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from compare.benchset import SOLVED_GAP, VERSION
from compare.benchset.instances import Instance
from formulations.core.errors import InputError
from formulations.core.jsonfile import load_json
from formulations.core.result import json_value

FILE_NAME = "uavfog-bench-1.json"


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
    return Path(str(resources.files("compare.benchset") / "data" / FILE_NAME))


def load(path: str | Path | None = None) -> list[Entry]:
    """The entries of a set file (default: the released one); InputError if it is not one."""
    path = Path(path) if path is not None else released_path()
    obj = load_json(path, "benchmark set")
    if not isinstance(obj, dict) or obj.get("format") != VERSION or not isinstance(obj.get("instances"), list):
        raise InputError(f"{path}: not a {VERSION} set file")
    return [Entry(Instance(e["id"], e["family"], e["kind"], e["recipe"]), e["sha256"], e["certificate"])
            for e in obj["instances"]]


def dumps(entries, built: dict) -> str:
    """The set file's text (module doc)."""
    head = {"format": VERSION, "solved_gap": SOLVED_GAP, "built": built}
    lines = [json.dumps(json_value(e.to_json()), separators=(",", ":"), allow_nan=False) for e in entries]
    head_text = json.dumps(json_value(head), separators=(",", ":"))[:-1]
    return head_text + ',"instances":[\n' + ",\n".join(lines) + "\n]}\n"


def by_id(entries) -> dict[str, Entry]:
    return {e.instance.id: e for e in entries}
