"""The benchmark set uavfog-bench/1 (docs/bench.md): certificates recompute, answers are
judged by the model, the export is ``uavfog scenario`` byte for byte, plug-ins run.

The default tests verify a documented sample (``SAMPLE``: the first instance of every
family); ``test_verify_whole_set`` (slow) verifies all of them.
"""

import hashlib
import json
from dataclasses import replace

import pytest

from compare.benchset import SOLVED_GAP, VERSION_1, instances, release, runner
from compare.benchset.answers import expand_decision
from compare.benchset.kinds import KINDS, certificate_answer, certify, judge
from compare.benchset.score import score
from compare.benchset.verify import mismatches, verify
from compare.cli import main
from compare.store import Store
from formulations import registry
from tests.test_registry_toy import TOY, all_local_cost, registered

ENTRIES = release.load()
BY_ID = release.by_id(ENTRIES)


def first_of_each_family(entries):
    seen = {}
    for e in entries:
        seen.setdefault(e.instance.family, e)
    return list(seen.values())


#: The sample the default tests verify: the first instance of every family.
SAMPLE = first_of_each_family(ENTRIES)


@pytest.fixture
def toy():
    yield from registered(TOY)


def test_the_released_set_has_every_family_and_bounds_below_values():
    families = {e.instance.family for e in ENTRIES}
    assert families == set(instances.FAMILIES_OF[VERSION_1])
    assert len({e.instance.id for e in ENTRIES}) == len(ENTRIES) >= 100
    for e in ENTRIES:
        c = e.certificate
        assert c["bound"] <= c["value"] * (1 + 1e-12), e.instance.id
        assert not c["solved"] or c["gap"] <= SOLVED_GAP, e.instance.id


def test_the_family_table_still_defines_the_released_instances():
    """The definitions the build reads give exactly the released ids and recipes (version 1 is fixed)."""
    defined = instances.definitions()
    assert [i.id for i in defined] == [e.instance.id for e in ENTRIES]
    assert all(i.recipe == BY_ID[i.id].instance.recipe for i in defined)


@pytest.mark.parametrize("entry", SAMPLE, ids=lambda e: e.instance.id)
def test_a_sample_certificate_recomputes(entry):
    assert mismatches(entry) == []


@pytest.mark.slow
def test_verify_whole_set():
    assert verify(ENTRIES) == {}


@pytest.mark.slow
@pytest.mark.parametrize("family", ["eps", "paths"])
def test_deep_verify_reruns_the_proofs_and_gets_the_stored_bounds(family):
    assert verify([e for e in ENTRIES if e.instance.family == family], deep=True) == {}


def test_a_mission_certificate_and_its_deep_bound_agree():
    """A small mission instance: its certificate (the global stop) has its bound below its
    value, and the deep re-run of the proof derives the same bound."""
    inst = instances.Instance(id="mission-tiny", family="mission-uniform", kind="mission",
                              recipe={"preset": "small", "seed": 8,
                                      "overrides": {"S": 800.0, "G": 8, "N_o_min": 10, "N_o_max": 10}})
    cert = certify(inst)
    assert cert["bound"] <= cert["value"] and cert["proof"]["procedure"] == "mission.global_stop"
    assert KINDS["mission"].deep_bound(inst) == cert["bound"]


def tampered(entry, **changes):
    cert = {**entry.certificate, **changes}
    return replace(entry, certificate=cert)


def test_verify_catches_a_changed_value_bound_multiplier_or_recipe():
    entry = next(e for e in ENTRIES if e.instance.kind == "assignment" and e.certificate["bound_source"] == "lagrangian")
    c = entry.certificate
    assert any(m.startswith("value") for m in mismatches(tampered(entry, value=c["value"] * 0.999)))
    assert any(m.startswith("bound") for m in mismatches(tampered(entry, bound=c["value"] * 1.01)))
    lagr = {**c["lagrangian"], "lam": c["lagrangian"]["lam"] * 1.5 + 0.1}
    assert any(m.startswith("lagrangian") for m in mismatches(tampered(entry, lagrangian=lagr)))
    recipe = {**entry.instance.recipe, "seed": entry.instance.recipe["seed"] + 1}
    moved = replace(entry, instance=replace(entry.instance, recipe=recipe))
    assert mismatches(moved) == ["sha256: the recipe's scenario bytes hash differently"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "export"
    assert main(["bench", "export", "--out", str(out), "--json"]) == 0
    return out


@pytest.mark.parametrize("family", ["channel-tight", "mission-clustered"])
def test_export_is_uavfog_scenario_byte_for_byte(family, exported, tmp_path):
    entry = next(e for e in ENTRIES if e.instance.family == family)
    out = exported
    exported = (out / "scenarios" / f"{entry.instance.id}.json").read_bytes()
    r = entry.instance.recipe
    sets = [f"--set={k}={json.dumps(v)}" for k, v in r["overrides"].items()]
    made = tmp_path / "made.json"
    assert main(["scenario", "--preset", r["preset"], "--seed", str(r["seed"]), *sets, "--out", str(made)]) == 0
    assert exported == made.read_bytes()
    assert hashlib.sha256(exported).hexdigest() == entry.sha256
    index = json.loads((out / "index.json").read_text())
    assert [row["id"] for row in index] == [e.instance.id for e in ENTRIES]


def test_scoring_the_exported_best_known_answers_reproduces_the_certificates(exported, tmp_path):
    out = tmp_path / "score"
    assert main(["bench", "score", "--answers", str(exported / "best-known"), "--family", "mission-uniform",
                 "--out", str(out), "--json"]) == 0
    rows = json.loads((out / "rows.json").read_text())
    assert len(rows) == 4 and all(r["feasible"] and r["gap_best"] == 0.0 for r in rows)
    assert (out / "profile.png").stat().st_size > 0


def test_verify_exits_1_naming_a_tampered_certificate(tmp_path, capsys):
    entries = [e for e in ENTRIES if e.instance.family == "eps"]
    bad = tampered(entries[1], value=entries[1].certificate["value"] * 1.001)
    path = tmp_path / "set.json"
    path.write_text(release.dumps([entries[0], bad, *entries[2:]], built={}))
    assert main(["bench", "verify", "--set", str(path), "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == "" and bad.instance.id in captured.err and entries[0].instance.id not in captured.err
    assert main(["bench", "verify", "--set", str(path), "--family", "paper"]) == 2  # not in this set


def write(path, obj):
    path.write_text(obj if isinstance(obj, str) else json.dumps(obj))


def test_score_judges_optimal_infeasible_malformed_and_missing_answers(tmp_path):
    a, b, c, d = [e for e in ENTRIES if e.instance.family == "paper"][:4]
    write(tmp_path / f"{a.instance.id}.json", certificate_answer(a))
    over = expand_decision(b.certificate["decision"])
    over["channels"] = [1e3] * len(over["channels"])  # far beyond C_max and N_c
    over["site"] = ["UAV"] * len(over["site"])
    write(tmp_path / f"{b.instance.id}.json", {"decision": over})
    write(tmp_path / f"{c.instance.id}.json", "{not json")
    rows = {r.id: r for r in score([a, b, c, d], tmp_path, "hand")}
    assert rows[a.instance.id].feasible and rows[a.instance.id].gap_best == 0.0
    assert rows[a.instance.id].gap_bound == pytest.approx(a.certificate["gap"], rel=1e-9, abs=1e-15)
    assert not rows[b.instance.id].feasible and rows[b.instance.id].reason.startswith("infeasible:")
    assert rows[c.instance.id].reason.startswith("malformed:") and rows[c.instance.id].objective is None
    assert rows[d.instance.id].reason == "missing"


def test_a_path_answer_must_use_allowed_moves():
    entry = next(e for e in ENTRIES if e.instance.kind == "path")
    cells = entry.certificate["path"]
    assert judge(entry.instance, {"path": cells}).objective == pytest.approx(entry.certificate["value"], rel=1e-12)
    jump = [cells[0], cells[-1]]
    assert judge(entry.instance, {"path": jump}).reason.startswith("infeasible:")
    assert judge(entry.instance, {"path": "cells"}).reason.startswith("malformed:")


def test_run_scores_a_toy_plugin_and_resumes(toy, tmp_path):
    entries = [e for e in ENTRIES if e.instance.family == "eps"][:3]
    with Store(tmp_path / "r.sqlite") as store:
        rows = runner.run(entries, "toy", store, progress=False)
        assert store.count() == 3
        again = runner.run(entries, "toy", store, progress=False)
        assert store.count() == 3
    assert [r.objective for r in rows] == [r.objective for r in again]
    for entry, row in zip(entries, rows):
        scen = instances.build_scenario(entry.instance.recipe)
        assert row.feasible and row.objective == pytest.approx(all_local_cost(scen, 1e9), rel=1e-12)
        assert row.gap_bound >= 0 and row.objective >= entry.certificate["bound"]


@pytest.mark.slow
def test_run_with_two_workers_runs_a_method_registered_at_run_time(toy, tmp_path):
    """The workers' registries lack ``toy`` (no entry point): its spec travels with each
    instance, and two workers give the rows of one."""
    entries = [e for e in ENTRIES if e.instance.family == "eps"][:4]
    with Store(tmp_path / "one.sqlite") as one, Store(tmp_path / "two.sqlite") as two:
        serial = runner.run(entries, "toy", one, progress=False)
        parallel = runner.run(entries, "toy", two, jobs=2, progress=False)
    assert [(r.id, r.objective, r.feasible) for r in parallel] == [(r.id, r.objective, r.feasible) for r in serial]
    assert all(r.feasible for r in parallel)


def test_bench_run_cli_writes_rows_table_and_profile(toy, tmp_path):
    out = tmp_path / "out"
    assert main(["bench", "run", "--method", "toy", "--family", "eps", "--option", "frequency=2e9",
                 "--out", str(out), "--json"]) == 0
    assert {"rows.csv", "rows.json", "leaderboard.md", "profile.png", "profile.csv"} <= {p.name for p in out.iterdir()}
    rows = json.loads((out / "rows.json").read_text())
    assert len(rows) == sum(e.instance.family == "eps" for e in ENTRIES) and all(r["feasible"] for r in rows)


def test_run_rejects_an_unknown_method_and_option(toy, tmp_path):
    assert main(["bench", "run", "--method", "nope", "--out", str(tmp_path)]) == 2
    assert main(["bench", "run", "--method", "toy", "--option", "colour=red", "--out", str(tmp_path)]) == 2
    assert main(["bench", "run", "--method", "sketch:exact", "--out", str(tmp_path)]) == 2
    assert "toy" in registry.names("assignment")
    assert runner.resolve("exact").kind == "assignment" and runner.resolve("planner:exact").kind == "planner"
    assert {e.instance.kind for e in runner.applicable(ENTRIES, "planner:exact")} == {"path"}
