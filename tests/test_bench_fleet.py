"""The fleet-assignment kind of ``uavfog-bench/2`` (docs/bench.md "Fleet families"): its
certificates rescore by the model (and by ``uavfog evaluate`` at the U positions), a bad
``uav`` is a verdict naming why, the first UAV alone is a fleet answer no cheaper than the
certified bound, the drawn positions follow their rule, the export and ``bench run`` carry
the fleet, a malformed entry is named, and ``bench build --keep`` keeps unchanged lines."""

import csv
import dataclasses
import json

import numpy as np
import pytest

from compare.benchset import SOLVED_GAP, VERSION_1, VERSION_2, instances, release, runner
from compare.benchset.build import build
from compare.benchset.certify import certify_assignment
from compare.benchset.kinds import certificate_answer, judge
from compare.benchset.score import score
from compare.benchset.verify import mismatches
from compare.store import Store
from formulations.assignment import best
from formulations.core.result import relative_gap
from tests.support import exported, run_cli
from tests.test_registry_toy import TOY, registered

V2 = release.read(VERSION_2)
FLEET = [e for e in V2.entries if e.instance.kind == "fleet-assignment"]
#: The quickest fleet certificate of each family (the default tests re-prove these).
QUICK = {fam: min((e for e in FLEET if e.instance.family == fam), key=lambda e: e.certificate["time_s"])
         for fam in instances.FLEET_FAMILIES}
ONE = QUICK["fleet-clustered"]


def n_uav(entry) -> int:
    return entry.instance.recipe["overrides"]["n_uav"]


def test_the_fleet_families_cover_every_size_and_layout_on_shared_seeds():
    sizes = {(e.instance.family, n_uav(e), e.instance.recipe["seed"]) for e in FLEET}
    seeds = {fam: range(base, base + instances.FLEET_PER) for fam, (base, _) in instances.FLEET_FAMILIES.items()}
    assert sizes == {(fam, U, s) for fam in seeds for U in instances.FLEET_SIZES for s in seeds[fam]}
    assert {e.instance.recipe["overrides"].get("md_layout", "uniform") for e in FLEET} == {"uniform", "clustered"}


def test_every_fleet_certificate_recomputes_from_its_stored_data():
    """Value by the model, bound <= value, the Lagrangian from the stored per-UAV prices."""
    for e in FLEET:
        assert mismatches(e) == [], e.instance.id
        c = e.certificate
        assert len(c["lagrangian"]["lam"]) == len(c["lagrangian"]["mu"]) == n_uav(e)
        assert c["gap"] <= 1e-3 and c["solved"] == (c["proof"]["milp_status"] == "optimal" and c["gap"] <= SOLVED_GAP)


@pytest.mark.parametrize("entry", list(QUICK.values()), ids=list(QUICK))
def test_the_fleet_bound_is_re_proved_by_exact(entry):
    assert mismatches(entry, deep=True) == []


def test_the_certificate_rescored_by_uavfog_evaluate_at_every_uav_equals_its_value(tmp_path):
    """The exported scenario and best-known answer, through ``uavfog evaluate --at`` once
    per UAV (the positions of ``index.csv``): the stored value."""
    exported([ONE], tmp_path, VERSION_2)
    with open(tmp_path / "x" / "index.csv", newline="") as fh:
        row = next(csv.DictReader(fh))
    at = [f"{x},{y}" for x, y in zip(row["x"].split(";"), row["y"].split(";"))]
    assert [[float(v) for v in p.split(",")] for p in at] == ONE.instance.recipe["at"]
    answer = json.loads((tmp_path / "x" / "best-known" / f"{ONE.instance.id}.json").read_text())
    (tmp_path / "d.json").write_text(json.dumps(answer["decision"]))
    argv = ["evaluate", tmp_path / "x" / "scenarios" / f"{ONE.instance.id}.json", tmp_path / "d.json"]
    code, out, err = run_cli(*argv, *[a for p in at for a in ("--at", p)], "--json")
    assert code == 0, err
    assert json.loads(out)["objective"] == pytest.approx(ONE.certificate["value"], rel=1e-12)
    code, _, err = run_cli(*argv, "--at", at[0], "--json")
    assert code == 2 and "n_uav" in err


def _answer_with(**changes) -> dict:
    decision = certificate_answer(ONE)["decision"]
    return {"decision": {**decision, **changes}}


def _offloaded_task() -> int:
    return ONE.certificate["decision"]["site"].index("U")


def test_a_bad_uav_value_is_a_verdict_naming_why():
    uav = list(ONE.certificate["decision"]["uav"])
    k = _offloaded_task()
    uav[k] = n_uav(ONE)
    out_of_range = judge(ONE.instance, _answer_with(uav=uav))
    assert not out_of_range.feasible and out_of_range.reason.startswith("infeasible:") \
        and f"uav[{k}]" in out_of_range.reason, out_of_range.reason
    no_uav = {"decision": {k_: v for k_, v in certificate_answer(ONE)["decision"].items() if k_ != "uav"}}
    for answer, words in ((no_uav, "decision.uav: missing field"),
                          (_answer_with(uav=[0.5] * len(uav)), "decision.uav: must hold integer"),
                          (_answer_with(uav=uav[:-1]), "decision.uav: ")):
        verdict = judge(ONE.instance, answer)
        assert not verdict.feasible and verdict.reason.startswith("malformed:") and words in verdict.reason, verdict.reason


def _offloaded_channels(entry) -> float:
    c = entry.certificate["decision"]
    return sum(ch for ch, s in zip(c["channels"], c["site"]) if s != "M")


def test_moving_every_task_onto_one_uav_breaks_its_own_budget_by_name():
    """The fleet certificate using the most channels, every task given to UAV 0 (channels
    kept): more than one UAV's ``N_c``, so UAV 0's channel budget is named."""
    entry = max(FLEET, key=_offloaded_channels)
    assert _offloaded_channels(entry) > instances.build_scenario(entry.instance.recipe).params.N_c
    decision = certificate_answer(entry)["decision"]
    verdict = judge(entry.instance, {"decision": {**decision, "uav": [0] * len(decision["uav"])}})
    assert not verdict.feasible and "channel_budget[0]" in verdict.reason, verdict.reason


@pytest.mark.parametrize("entry", list(QUICK.values()), ids=list(QUICK))
def test_the_first_uav_alone_is_a_fleet_answer_no_cheaper_than_the_bound(entry, tmp_path):
    """``best`` for the same seed with one UAV at the fleet's first position, its decision
    given ``uav = 0`` for every task: scored on the fleet instance it is feasible, worth
    what the one-UAV model says, and at least the fleet's certified bound."""
    recipe = entry.instance.recipe
    alone = instances.build_scenario({**recipe, "overrides": {**recipe["overrides"], "n_uav": 1}})
    res = best.solve(alone, at=np.asarray(recipe["at"][0]), rng=0)
    decision = {**res.decision.to_json(), "uav": [0] * alone.n_tasks}
    (tmp_path / f"{entry.instance.id}.json").write_text(json.dumps({"decision": decision}))
    row = score([entry], tmp_path, "first-uav")[0]
    assert row.feasible and row.objective == pytest.approx(res.objective, rel=1e-12)
    assert row.objective >= entry.certificate["bound"] * (1 - 1e-9)
    assert row.gap_bound == pytest.approx(relative_gap(row.objective, entry.certificate["bound"]))


def test_a_larger_fleet_of_a_seed_is_never_proved_dearer_than_a_smaller_ones_answer():
    """Nested fleets (the first U positions of U + 1's): the optimum with U + 1 UAVs is at
    most that with U, so the bound of U + 1 is at most the value of U."""
    by_size = {(e.instance.family, e.instance.recipe["seed"], n_uav(e)): e.certificate for e in FLEET}
    pairs = [(c, by_size[(fam, seed, U + 1)]) for (fam, seed, U), c in by_size.items() if (fam, seed, U + 1) in by_size]
    assert len(pairs) == len(FLEET) - len(by_size) // len(instances.FLEET_SIZES)
    for smaller, larger in pairs:
        assert larger["bound"] <= smaller["value"] * (1 + 1e-9)


def test_the_drawn_positions_are_free_nested_near_an_md_and_not_the_starts():
    for e in FLEET:
        scen = instances.build_scenario(e.instance.recipe)
        at = np.asarray(e.instance.recipe["at"])
        assert at.shape == (n_uav(e), 2) and all(scen.grid.is_free(scen.grid.cell_of(q)) for q in at)
        assert not np.allclose(at, scen.uav_starts)
        nearest = np.linalg.norm(at[:, None, :] - scen.mds[None, :, :], axis=2).min(axis=1)
        assert np.all(nearest <= scen.params.R_comm / 2), e.instance.id
        larger = instances.drawn_fleet_positions(scen, e.instance.recipe["seed"], n_uav(e) + 1)
        assert larger[:n_uav(e)] == e.instance.recipe["at"]


def test_one_uav_certificates_keep_their_shape():
    """A version-1 assignment certified again holds the same fields (no ``uav``, one price)
    and the same value: the fleet kind changed nothing of U = 1."""
    entry = min((e for e in release.read(VERSION_1).entries if e.instance.family == "paper"),
                key=lambda e: e.certificate["time_s"])
    again = certify_assignment(entry.instance)
    stored = entry.certificate
    assert set(again["decision"]) == set(stored["decision"]) and "uav" not in again["decision"]
    assert isinstance(again["lagrangian"]["lam"], float) and again["value"] == pytest.approx(stored["value"], rel=1e-9)


@pytest.mark.parametrize("section, change, words", [
    ("recipe", lambda r: {**r, "at": r["at"][:-1]}, "recipe.at: "),
    ("recipe", lambda r: {**r, "at": [[1.0, 2.0, 3.0]] + r["at"][1:]}, "recipe.at[0]"),
    ("recipe", lambda r: {**r, "at": [[-1.0, 2.0]] + r["at"][1:]}, "recipe.at[0]: [-1.0, 2.0] lies outside"),
    ("certificate", lambda c: {**c, "decision": {k: v for k, v in c["decision"].items() if k != "uav"}},
     "certificate.decision.uav: missing field"),
    ("certificate", lambda c: {**c, "decision": {**c["decision"], "uav": c["decision"]["uav"][:-1]}},
     "certificate.decision.uav: "),
    ("certificate", lambda c: {**c, "lagrangian": {**c["lagrangian"], "lam": 0.0}}, "certificate.lagrangian.lam"),
])
def test_a_malformed_fleet_entry_names_the_field(section, change, words, tmp_path):
    raw = ONE.to_json()
    raw[section] = change(raw[section])
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": VERSION_2, "instances": [raw]}))
    code, _, err = run_cli("bench", "list", "--set", path)
    assert code == 2 and words in err and ONE.instance.id in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("kind", ["assignment", "mission", "horizon"])
def test_a_one_uav_kind_with_a_fleet_is_refused_by_name(kind, tmp_path):
    entry = next(e for e in V2.entries if e.instance.kind == kind)
    raw = entry.to_json()
    raw["recipe"] = {**raw["recipe"], "overrides": {**raw["recipe"]["overrides"], "n_uav": 2}}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": VERSION_2, "instances": [raw]}))
    code, _, err = run_cli("bench", "list", "--set", path)
    assert code == 2 and "recipe.overrides.n_uav" in err and entry.instance.id in err, err


@pytest.fixture
def toy():
    yield from registered(TOY)


def test_bench_run_answers_fleets_with_fleet_methods_only(toy, tmp_path):
    """RAN (a fleet method) answers the fleet instances, judged by the model at the U
    positions and never below the bound; the toy plug-in (no ``fleet``) is not asked."""
    assert [e for e in runner.applicable(FLEET, "toy")] == []
    assert runner.applicable(FLEET, "ran") == FLEET
    with Store(tmp_path / "r.sqlite") as store:
        rows = runner.run(list(QUICK.values()), "ran", store, progress=False)
    assert len(rows) == len(QUICK) and all(r.feasible for r in rows)
    for row, entry in zip(rows, QUICK.values()):
        assert row.objective >= entry.certificate["bound"] * (1 - 1e-9) and row.kind == "fleet-assignment"


def test_build_keeps_unchanged_lines_and_certifies_a_changed_definition(tmp_path):
    """``build --keep``: an entry whose definition is unchanged is copied byte for byte; one
    whose recipe differs (a moved UAV) is certified again from its definition."""
    family = ONE.instance.family
    ours = [e for e in V2.entries if e.instance.family == family]
    moved = dataclasses.replace(ours[0], instance=dataclasses.replace(
        ours[0].instance, recipe={**ours[0].instance.recipe, "at": [[5.0, 5.0]] + ours[0].instance.recipe["at"][1:]}))
    keep = tmp_path / "keep.json"
    keep.write_text(release.dumps([moved, *ours[1:]], built={}, version=VERSION_2))
    out = tmp_path / "out.json"
    build(out, table=tmp_path / "t.csv", family=family, version=VERSION_2, keep=release.read(keep), progress=False)
    lines = [ln.rstrip(",") for ln in out.read_text().splitlines()[1:-1]]
    shipped = {e.instance.id: ln.rstrip(",") for e, ln in zip(V2.entries, V2.path.read_text().splitlines()[1:-1])}
    assert lines[1:] == [shipped[e.instance.id] for e in ours[1:]]
    rebuilt = release.by_id(release.read(out).entries)[ours[0].instance.id]
    assert rebuilt.instance == ours[0].instance and mismatches(rebuilt) == []
    assert rebuilt.certificate["value"] == pytest.approx(ours[0].certificate["value"], rel=1e-6)


def test_build_refuses_a_keep_file_of_another_version(tmp_path):
    code, _, err = run_cli("bench", "build", "--set", VERSION_2, "--keep", VERSION_1, "--family", "fleet-uniform",
                           "--out", tmp_path / "o.json", "--table", tmp_path / "t.csv")
    assert code == 2 and "--keep" in err and VERSION_1 in err and len(err.strip().splitlines()) == 1, err


@pytest.mark.slow
def test_verify_re_proves_every_fleet_certificate():
    for family in instances.FLEET_FAMILIES:
        code, out, err = run_cli("bench", "verify", "--set", VERSION_2, "--family", family, "--json")
        assert code == 0 and json.loads(out)["re_proved"] == len([e for e in FLEET if e.instance.family == family]), err
