"""``bench export``: the set as plain files for tools outside uavfog (docs/bench.md "Export").

``DIR/scenarios/<id>.json``, written by the instance's kind (``kinds.KINDS``): an
assignment or mission instance's ``uavfog-scenario/1`` file (byte for byte what ``uavfog
scenario`` writes for its recipe; its SHA-256 is the instance's), a path instance's
``uavfog-bench-path/1`` object ``{"map", "start", "goal", "phi", "optimal_length"}`` naming
``DIR/maps/<map>.map`` (the shipped Moving AI file, whose SHA-256 is the instance's), or a
horizon instance's ``uavfog-bench-horizon/1`` object naming one scenario file per epoch in
``DIR/batches/<id>/``. ``DIR/best-known/<id>.json``: the certificate's
answer in the answer format (``compare.benchset.answers``). ``DIR/index.json``: per instance
``id, family, kind, position, bound, best_known, gap, solved, scenario, sha256`` (a
fleet-assignment's position: its list of U points); ``DIR/index.csv`` the same with the
position as two columns ``x, y`` (one value per field; a fleet's U values ``;``-separated).
``DIR/README.md``: what the files hold, their units and 0-based indices, the answer
format and the command that scores a folder of answers (``data/export-README.md``).
"""

from __future__ import annotations

import csv
import json
from importlib import resources
from pathlib import Path

from compare.benchset.instances import sha256
from compare.benchset.kinds import KINDS, certificate_answer
from formulations.core.errors import InputError
from formulations.core.result import json_value

INDEX_FIELDS = ("id", "family", "kind", "position", "bound", "best_known", "gap", "solved", "scenario", "sha256")
#: ``index.csv``'s columns: ``INDEX_FIELDS`` with the position as ``x, y`` (metres; blank
#: for path, mission, fleet-mission and horizon instances; one entry per UAV, ``;``-separated, for a fleet).
CSV_FIELDS = tuple(c for f in INDEX_FIELDS for c in (("x", "y") if f == "position" else (f,)))


def export(entries, out: str | Path) -> dict:
    """Write the files of the module doc; InputError if a recipe no longer hashes as released."""
    out = Path(out)
    for sub in ("scenarios", "maps", "best-known"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    index = [_write_instance(e, out) for e in entries]
    (out / "index.json").write_text(json.dumps(json_value(index), indent=1) + "\n")
    with open(out / "index.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=CSV_FIELDS)
        w.writeheader()
        for row in index:
            w.writerow(csv_row(row))
    (out / "README.md").write_text(resources.files("compare.benchset").joinpath("data", "export-README.md").read_text())
    return {"out": str(out), "instances": len(index), "index": str(out / "index.csv")}


def csv_row(row: dict) -> dict:
    """An ``index.json`` row under ``CSV_FIELDS``: the position split into ``x`` and ``y``;
    a fleet's positions (a list of points) as ``x = "x_0;x_1;..."``, ``y = "y_0;y_1;..."``
    (UAV u's the u-th entry of each)."""
    position = row["position"]
    points = [] if position is None else position if isinstance(position[0], list) else [position]
    x, y = (";".join(repr(p[axis]) for p in points) for axis in (0, 1))
    return {**{k: v for k, v in row.items() if k != "position"}, "x": x, "y": y}


def _write_instance(entry, out: Path) -> dict:
    inst, c = entry.instance, entry.certificate
    kind = KINDS[inst.kind]
    data = kind.scenario_bytes(inst)
    if sha256(data) != entry.sha256:
        raise InputError(f"{inst.id}: the recipe's scenario no longer hashes as released (run bench verify)")
    kind.export(inst, data, out)
    answer = {"instance": inst.id, **certificate_answer(entry)}
    (out / "best-known" / f"{inst.id}.json").write_text(json.dumps(json_value(answer)) + "\n")
    return {"id": inst.id, "family": inst.family, "kind": inst.kind,
            "position": inst.recipe.get("at"), "bound": c["bound"], "best_known": c["value"], "gap": c["gap"],
            "solved": c["solved"], "scenario": f"scenarios/{inst.id}.json", "sha256": entry.sha256}
