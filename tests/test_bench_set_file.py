"""The set file of uavfog-bench/1 (docs/bench.md "Set file", "Verification"): the released
file is the one whose SHA-256 the package publishes, any other file is verified as an
unreleased set (every certificate re-proved), repeated ids are refused, and a malformed
set file is one line naming the instance and the field, exit 2, for every command."""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path

import pytest

from compare.benchset import release
from compare.benchset.verify import DEEP_RTOL
from compare.cli import main
from formulations.core.result import relative_gap

ROOT = Path(__file__).resolve().parents[1]
RELEASED = release.released_path()
#: The released set file as parsed JSON: the tests mutate copies of its entries.
RAW = json.loads(RELEASED.read_text())
#: One entry of each shape: an assignment whose bound is the MILP's, a path, a mission.
MILP = next(e for e in RAW["instances"] if e["kind"] == "assignment" and e["certificate"]["bound_source"] == "milp")
PATH = next(e for e in RAW["instances"] if e["kind"] == "path")
MISSION = next(e for e in RAW["instances"] if e["kind"] == "mission")
ENTRIES = {"assignment": MILP, "path": PATH, "mission": MISSION}


def set_file(path: Path, entries) -> Path:
    """A set file holding ``entries`` (JSON objects), in the released file's layout."""
    lines = ",\n".join(json.dumps(e, separators=(",", ":")) for e in entries)
    path.write_text(json.dumps({"format": RAW["format"], "solved_gap": RAW["solved_gap"], "built": RAW["built"]})[:-1]
                    + ',"instances":[\n' + lines + "\n]}\n")
    return path


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("uavfog: error: ") and "Traceback" not in err, err
    return lines[0]


# ---------------------------------------------------------------------------------------
# The published digest
# ---------------------------------------------------------------------------------------


def test_the_shipped_set_file_has_the_published_digest():
    digest = hashlib.sha256(RELEASED.read_bytes()).hexdigest()
    assert release.RELEASED_SHA256 == digest
    assert digest in (ROOT / "docs" / "bench.md").read_text()


def test_a_byte_identical_copy_verifies_as_the_release(tmp_path, capsys):
    copied = tmp_path / "copy.json"
    copied.write_bytes(RELEASED.read_bytes())
    code, out, err = run(["bench", "verify", "--set", copied, "--family", "mission-uniform", "--json"], capsys)
    assert code == 0, err
    obj = json.loads(out)
    assert (obj["released"], obj["deep"], obj["sha256"], obj["verified"]) == (True, False, release.RELEASED_SHA256, 4)


def test_an_unreleased_set_file_is_verified_deep_and_said_to_be_unreleased(tmp_path, capsys):
    path = set_file(tmp_path / "one.json", [MILP])
    code, out, err = run(["bench", "verify", "--set", path, "--json"], capsys)
    assert code == 0, err
    obj = json.loads(out)
    assert (obj["released"], obj["deep"], obj["verified"]) == (False, True, 1)
    assert obj["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest() != release.RELEASED_SHA256


def test_a_raised_milp_bound_below_the_value_does_not_verify(tmp_path, capsys):
    """The MILP bound cannot be recomputed from stored numbers: a copy that raises it (and
    its gap to match, still below the value) is caught because it is not the release, so
    its bounds are re-proved (to ``DEEP_RTOL``: the widest MILP gap of the set is raised by
    half, far beyond it)."""
    widest = max((e for e in RAW["instances"] if e["certificate"]["bound_source"] == "milp"),
                 key=lambda e: e["certificate"]["gap"])
    assert widest["certificate"]["gap"] / 2 > 100 * DEEP_RTOL
    raised = copy.deepcopy(widest)
    c = raised["certificate"]
    c["bound"] = (c["bound"] + c["value"]) / 2
    c["gap"] = relative_gap(c["value"], c["bound"])
    assert c["lagrangian"]["value"] < c["bound"] < c["value"]
    path = set_file(tmp_path / "raised.json", [raised])
    code, out, err = run(["bench", "verify", "--set", path], capsys)
    assert code == 1 and out == ""
    line = one_error_line(err)
    assert widest["id"] in line and "bound: stored" in line and "unreleased" in line, line


def test_repeated_ids_are_refused_naming_the_id(tmp_path, capsys):
    path = set_file(tmp_path / "twice.json", [MILP, PATH, MILP])
    for action in (["verify"], ["list"]):
        code, out, err = run(["bench", *action, "--set", path, "--json"], capsys)
        assert code == 2 and out == ""
        line = one_error_line(err)
        assert MILP["id"] in line and "instances[2]" in line and "repeat" in line, line


# ---------------------------------------------------------------------------------------
# Malformed set files: exit 2, one line naming the instance and the field
# ---------------------------------------------------------------------------------------


def drop(*keys):
    def change(entry):
        *parents, last = keys
        target = entry
        for k in parents:
            target = target[k]
        del target[last]
    return change


def put(value, *keys):
    def change(entry):
        *parents, last = keys
        target = entry
        for k in parents:
            target = target[k]
        target[last] = value(target[last]) if callable(value) else value
    return change


def shorten(*fields):
    """Drop the last entry of these decision lists (together: the decision's own shapes
    agree, the scenario's do not)."""
    def change(entry):
        for f in fields:
            entry["certificate"]["decision"][f] = entry["certificate"]["decision"][f][:-1]
    return change


#: (kind of the entry changed, change, the field the message must name).
MALFORMED = {
    "no certificate": ("assignment", drop("certificate"), "certificate"),
    "no id": ("assignment", drop("id"), "id"),
    "bound as a string": ("assignment", put("1", "certificate", "bound"), "certificate.bound"),
    "zero levels": ("assignment", put(0, "certificate", "lagrangian", "n_levels"), "certificate.lagrangian.n_levels"),
    "a trillion levels": ("assignment", put(10**12, "certificate", "lagrangian", "n_levels"),
                          "certificate.lagrangian.n_levels"),
    "unknown map": ("path", put("Atlantis_0_256", "recipe", "map"), "recipe.map"),
    "unknown kind": ("assignment", put("puzzle", "kind"), "kind"),
    "unknown family": ("assignment", put("puzzles", "family"), "family"),
    "short digest": ("assignment", put("abc", "sha256"), "sha256"),
    "seed as a string": ("assignment", put("3", "recipe", "seed"), "recipe.seed"),
    "negative seed": ("mission", put(-1, "recipe", "seed"), "recipe.seed"),
    "position of one number": ("assignment", put([1.0], "recipe", "at"), "recipe.at"),
    "position outside the area": ("assignment", put([1e9, 5.0], "recipe", "at"), "recipe.at"),
    "override out of range": ("assignment", put({"K": -1}, "recipe", "overrides"), "recipe.overrides"),
    "unknown override": ("mission", put({"Kay": 3}, "recipe", "overrides"), "recipe.overrides"),
    "unknown preset": ("assignment", put("huge", "recipe", "preset"), "recipe.preset"),
    "recipe not an object": ("mission", put("paper", "recipe"), "recipe"),
    "null value": ("assignment", put(None, "certificate", "value"), "certificate.value"),
    "solved as a string": ("assignment", put("yes", "certificate", "solved"), "certificate.solved"),
    "unknown bound source": ("assignment", put("oracle", "certificate", "bound_source"), "certificate.bound_source"),
    "negative multiplier": ("assignment", put(-1.0, "certificate", "lagrangian", "lam"), "certificate.lagrangian.lam"),
    "no lagrangian": ("assignment", drop("certificate", "lagrangian"), "certificate.lagrangian"),
    "unknown site letter": ("assignment", put(lambda s: "X" + s[1:], "certificate", "decision", "site"),
                            "certificate.decision.site"),
    "channels of another length": ("assignment", put(lambda c: c[:-1], "certificate", "decision", "channels"),
                                   "certificate.decision.channels"),
    "fewer MDs than the scenario": ("mission", shorten("p_md", "f_md"), "decision.p_md"),
    "fractional path cell": ("path", put([[1.5, 2]], "certificate", "path"), "certificate.path[0]"),
    "no octile": ("path", drop("certificate", "octile"), "certificate.octile"),
    "stop cell of one number": ("mission", put([1], "certificate", "stop_cell"), "certificate.stop_cell"),
    "proof not an object": ("mission", put("trust me", "certificate", "proof"), "certificate.proof"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_a_malformed_set_file_is_one_line_naming_the_instance_and_field(case, tmp_path, capsys):
    kind, change, field = MALFORMED[case]
    entry = copy.deepcopy(ENTRIES[kind])
    change(entry)
    path = set_file(tmp_path / "bad.json", [entry, ENTRIES["path"] if kind != "path" else MILP])
    code, out, err = run(["bench", "verify", "--set", path, "--json"], capsys)
    assert code == 2 and out == "", err
    line = one_error_line(err)
    assert str(path) in line and field in line, line
    assert (entry["id"] if "id" in entry else "instances[0]") in line, line


@pytest.mark.parametrize("entry", [42, [], None, "paper-s0-start"])
def test_an_entry_that_is_not_an_object_is_named(entry, tmp_path, capsys):
    path = set_file(tmp_path / "bad.json", [MILP, entry])
    code, out, err = run(["bench", "list", "--set", path, "--json"], capsys)
    assert code == 2 and out == ""
    line = one_error_line(err)
    assert "instances[1]" in line and "must be an object" in line, line
