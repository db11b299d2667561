"""Versions of the benchmark set and the horizon kind (docs/bench.md "Versions", "Horizon"):
``uavfog-bench/2`` holds every instance of ``uavfog-bench/1`` unchanged, ``--set`` takes a
version by name or a file, the horizon certificates rescore by the model, their export is
``uavfog scenario --epoch`` byte for byte, and the per-kind table covers every kind."""

import dataclasses
import hashlib
import json

import numpy as np
import pytest

from compare.benchset import VERSION_1, VERSION_2, VERSION_NAMES, instances, kinds, release, runner
from compare.benchset.kinds import KINDS, certificate_answer, judge
from compare.benchset.score import score
from compare.benchset.verify import mismatches
from compare.store import Store
from formulations.core import scenario as scenario_io
from formulations.stream.model import Stream, epoch_batch
from tests.support import exported, run_cli
from tests.test_registry_toy import TOY, registered

V1 = release.read(VERSION_1)
V2 = release.read(VERSION_2)
HORIZON = [e for e in V2.entries if e.instance.kind == "horizon"]
#: The horizon instance the default tests rescore: of the shortest horizon, the quickest to certify.
SHORT = min(HORIZON, key=lambda e: (e.instance.recipe["epochs"], e.certificate["time_s"]))


def lines_of(path) -> list[str]:
    return path.read_text().splitlines()


def test_version_2_holds_every_instance_of_version_1_byte_for_byte_then_the_horizon_fleet_and_fleet_mission_families():
    v1_lines = [ln.rstrip(",") for ln in lines_of(V1.path)[1:-1]]
    v2_lines = [ln.rstrip(",") for ln in lines_of(V2.path)[1:-1]]
    assert v2_lines[:len(v1_lines)] == v1_lines
    added = [e.instance.family for e in V2.entries[len(v1_lines):]]
    assert added[:len(HORIZON)] == ["horizon"] * len(HORIZON)
    assert added[len(HORIZON):] == sorted(added[len(HORIZON):], key=list(instances.FAMILIES_OF[VERSION_2]).index)
    assert set(added[len(HORIZON):]) == {*instances.FLEET_FAMILIES, *instances.FLEET_MISSION_FAMILIES}
    assert [i.id for i in instances.definitions(VERSION_2)] == [e.instance.id for e in V2.entries]
    assert {(e.instance.recipe["epochs"], e.instance.recipe["overrides"].get("md_layout", "uniform")) for e in HORIZON} \
        == {(10, "uniform"), (10, "clustered"), (30, "uniform"), (30, "clustered")}


def test_version_1_is_the_default_and_released_version_2_is_in_preparation():
    assert release.read(None).path == V1.path and V1.released and V1.version == VERSION_1
    assert V2.version == VERSION_2 and not V2.released and release.VERSIONS[VERSION_2].sha256 is None
    assert tuple(release.VERSIONS) == VERSION_NAMES  # the names the help offers are the files shipped


def test_the_horizon_certificates_hold_a_bound_below_the_value():
    for e in HORIZON:
        c = e.certificate
        assert c["bound"] <= c["value"] and len(c["trajectory"]) == e.instance.recipe["epochs"], e.instance.id
        assert c["proof"]["nodes_solved"] <= c["proof"]["nodes_reachable"]


def test_a_horizon_certificate_rescores_to_its_value_and_staying_costs_no_less(tmp_path):
    """The certificate's trajectory as an answer file, scored by ``bench score``'s judge,
    gets its stored value; the trajectory that hovers at the start is judged too and is no
    cheaper than the certified optimum, nor than its bound."""
    (tmp_path / f"{SHORT.instance.id}.json").write_text(json.dumps(certificate_answer(SHORT)))
    row = score([SHORT], tmp_path, "best-known")[0]
    assert row.feasible and row.objective == SHORT.certificate["value"] and row.gap_best == 0.0
    H = SHORT.instance.recipe["epochs"]
    stay = judge(SHORT.instance, {"trajectory": [None] * H})
    assert stay.feasible and stay.objective >= SHORT.certificate["value"] >= SHORT.certificate["bound"]


GRID = instances.build_scenario(SHORT.instance.recipe).grid
BLOCKED = [int(v) for v in np.argwhere(GRID.blocked)[0]]
START_CELL = list(Stream(instances.build_scenario(SHORT.instance.recipe), 1).start_cell)
#: A free cell two columns or rows from the start's cell: no single move from the start reaches it.
FAR = next([START_CELL[0] + dx, START_CELL[1] + dy] for dx, dy in ((2, 0), (-2, 0), (0, 2), (0, -2))
           if GRID.is_free((START_CELL[0] + dx, START_CELL[1] + dy)))


@pytest.mark.parametrize("trajectory, words", [
    ("cells", "malformed: trajectory: must be a list"),
    ([None], "malformed: trajectory: 1 cells for"),
    ([[0.5, 1]] + [None] * 9, "malformed: trajectory[0]: must be a cell"),
    ([BLOCKED] * 10, f"infeasible: trajectory[0]: cell {BLOCKED} is off the map or blocked"),
    ([[-5, 3]] * 10, "infeasible: trajectory[0]: cell [-5, 3] is off the map or blocked"),
    ([None, FAR] + [FAR] * 8, f"infeasible: trajectory[1]: cell {FAR} is not one allowed move"),
])
def test_a_bad_trajectory_is_a_verdict_naming_why(trajectory, words):
    verdict = judge(SHORT.instance, {"trajectory": trajectory})
    assert not verdict.feasible and verdict.objective is None and verdict.reason.startswith(words), verdict.reason


def test_the_set_is_chosen_by_name_or_file(tmp_path):
    code, out, _ = run_cli("bench", "list", "--set", VERSION_2, "--family", "horizon", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["version"] == VERSION_2 and not obj["released"] and obj["n_instances"] == len(HORIZON)
    path = tmp_path / "one.json"
    path.write_text(release.dumps([SHORT], built={}, version=VERSION_2))
    code, out, _ = run_cli("bench", "list", "--set", path, "--json")
    assert code == 0 and [r["id"] for r in json.loads(out)["instances"]] == [SHORT.instance.id]
    code, out, _ = run_cli("bench", "list", "--json")
    assert code == 0 and json.loads(out)["version"] == VERSION_1 and json.loads(out)["released"]


@pytest.mark.parametrize("argv, words", [
    (["bench", "list", "--set", "uavfog-bench/9"], "--set"),
    (["bench", "build", "--set", "{tmp}/x.json", "--out", "{tmp}/o.json", "--table", "{tmp}/t.csv"], "build takes a version"),
])
def test_an_unknown_set_is_one_line_exit_2(argv, words, tmp_path):
    code, out, err = run_cli(*[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1, err


def test_a_horizon_instance_is_refused_in_a_version_1_file(tmp_path):
    path = tmp_path / "v1.json"
    path.write_text(release.dumps([SHORT], built={}, version=VERSION_1))
    code, _, err = run_cli("bench", "list", "--set", path)
    assert code == 2 and "family" in err and SHORT.instance.id in err


@pytest.mark.parametrize("section, key, value, words", [
    ("certificate", "trajectory", [[1, 2, 3]], "certificate.trajectory[0]"),
    ("certificate", "bound_source", "milp", "certificate.bound_source"),
    ("recipe", "epochs", 0, "recipe.epochs"),
    ("recipe", "epochs", 2.5, "recipe.epochs"),
])
def test_a_malformed_horizon_entry_names_the_field(section, key, value, words, tmp_path):
    raw = SHORT.to_json()
    raw[section] = {**raw[section], key: value}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": VERSION_2, "instances": [raw]}))
    code, _, err = run_cli("bench", "list", "--set", path)
    assert code == 2 and words in err and SHORT.instance.id in err and len(err.strip().splitlines()) == 1, err


def test_version_2_vouches_for_its_copies_of_released_entries_only(tmp_path):
    assert release.vouched_ids(V2) == {e.instance.id for e in V1.entries}
    edited = [dataclasses.replace(V2.entries[0], certificate={**V2.entries[0].certificate,
                                                                "bound": V2.entries[0].certificate["bound"] * 0.5}),
              *V2.entries[1:3], SHORT]
    path = tmp_path / "edited.json"
    path.write_text(release.dumps(edited, built={}, version=VERSION_2))
    assert release.vouched_ids(release.read(path)) == {e.instance.id for e in V2.entries[1:3]}
    subset = tmp_path / "subset.json"
    subset.write_text(release.dumps(V1.entries[:2], built={}, version=VERSION_1))
    assert release.vouched_ids(release.read(subset)) == set()


def test_the_export_of_a_horizon_instance_is_uavfog_scenario_epoch_by_epoch(tmp_path):
    exported([SHORT], tmp_path, VERSION_2)
    head = json.loads((tmp_path / "x" / "scenarios" / f"{SHORT.instance.id}.json").read_text())
    assert head["epochs"] == len(head["batches"]) == SHORT.instance.recipe["epochs"]
    scen = instances.build_scenario(SHORT.instance.recipe)
    for e, name in enumerate(head["batches"]):
        data = (tmp_path / "x" / name).read_bytes()
        assert data == scenario_io.dumps(epoch_batch(scen, e)).encode()
    assert hashlib.sha256((tmp_path / "x" / head["batches"][0]).read_bytes()).hexdigest() == SHORT.sha256
    best = json.loads((tmp_path / "x" / "best-known" / f"{SHORT.instance.id}.json").read_text())
    (tmp_path / "trajectory.json").write_text(json.dumps(best["trajectory"]))
    code, out, err = run_cli("stream", tmp_path / "x" / head["batches"][0], "--trajectory", tmp_path / "trajectory.json",
                          "--seed", "0", "--json")
    assert code == 0 and json.loads(out)["J"] == SHORT.certificate["value"], err


def test_every_kind_of_every_version_is_in_the_one_table():
    used = {i.kind for v in (VERSION_1, VERSION_2) for i in instances.definitions(v)}
    assert used == set(KINDS)
    for kind in KINDS.values():
        assert all(callable(getattr(kind, f.name)) for f in dataclasses.fields(kind)
                   if f.name not in ("name", "recipe", "certificate", "generated", "answered_by", "solve", "capability",
                                     "missions"))
        assert (kind.solve is None) == (kind.answered_by is None)
    assert kinds.answered_kinds("assignment") == ("assignment", "mission")
    assert kinds.answered_kinds("mission") == ("fleet-mission",)


@pytest.mark.slow
def test_deep_verify_reproves_the_horizon_certificates():
    """Re-running the hindsight search gives the stored bounds (the H = 10 instances)."""
    for e in HORIZON:
        if e.instance.recipe["epochs"] == 10:
            assert mismatches(e, deep=True) == [], e.instance.id


def test_verify_of_a_version_2_file_reproves_only_what_no_digest_vouches_for(tmp_path):
    """A version-2 file holding a released version-1 entry unchanged and one with its bound
    halved: the first is vouched for, the second re-proved (and caught)."""
    kept, edited = V1.entries[0], V1.entries[1]
    lowered = dataclasses.replace(edited, certificate={**edited.certificate, "bound": edited.certificate["bound"] * 0.5})
    path = tmp_path / "two.json"
    path.write_text(release.dumps([kept], built={}, version=VERSION_2))
    code, out, err = run_cli("bench", "verify", "--set", path, "--json")
    obj = json.loads(out)
    assert code == 0 and (obj["version"], obj["released"], obj["re_proved"], obj["verified"]) == (VERSION_2, False, 0, 1), err
    path.write_text(release.dumps([kept, lowered], built={}, version=VERSION_2))
    code, out, err = run_cli("bench", "verify", "--set", path)
    assert code == 1 and f"{edited.instance.id}: " in err and f"{kept.instance.id}: " not in err, err


@pytest.fixture
def toy():
    yield from registered(TOY)


def test_a_run_on_version_2_answers_what_its_method_answers_and_shares_version_1_keys(toy, tmp_path):
    """``bench run`` on version 2: an assignment method answers the assignment instances and
    no horizon one; its store keys are the version-1 run's (the instances are the same)."""
    chosen = [e for e in V2.entries if e.instance.family in ("eps", "horizon")]
    todo = runner.applicable(chosen, "toy")
    assert {e.instance.kind for e in todo} == {"assignment"} and len(todo) == 12
    with Store(tmp_path / "r.sqlite") as store:
        rows = runner.run(todo[:2], "toy", store, progress=False)
        again = runner.run([release.by_id(V1.entries)[e.instance.id] for e in todo[:2]], "toy", store, progress=False)
        assert store.count() == 2
    assert all(r.feasible for r in rows) and [r.objective for r in again] == [r.objective for r in rows]
