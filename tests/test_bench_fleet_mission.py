"""The fleet-mission kind of ``uavfog-bench/2`` (docs/bench.md "Fleet-mission families"): its
certificates rescore by the model to their value and re-prove, the first UAV's certified
stop with the others at their starts is a fleet answer no cheaper than the bound, malformed
and infeasible answers are verdicts naming why, ``bench run`` answers it with fleet methods,
and ``bench build --keep`` leaves every line of the set file as it is."""

import json

import numpy as np
import pytest

from compare.benchset import SOLVED_GAP, VERSION_2, instances, release, runner
from compare.benchset.build import build
from compare.benchset.kinds import certificate_answer, judge
from compare.benchset.score import score
from compare.benchset.verify import mismatches
from compare.store import Store
from formulations.assignment import best
from formulations.core.model import decision_from_json, evaluate, links
from formulations.mission.global_stop import flight_cost, flight_field
from tests.support import exported, run_cli
from tests.test_registry_toy import TOY, registered

V2 = release.read(VERSION_2)
MISSIONS = [e for e in V2.entries if e.instance.kind == "fleet-mission"]
#: The quickest certificate of each family (the tests re-prove these, about 2 s each).
QUICK = {fam: min((e for e in MISSIONS if e.instance.family == fam), key=lambda e: e.certificate["time_s"])
         for fam in instances.FLEET_MISSION_FAMILIES}
ONE = min(QUICK.values(), key=lambda e: e.certificate["time_s"])
#: A certificate in which some UAV flies (a stop cell, not its start).
FLOWN = next(e for e in MISSIONS if any(c is not None for c in e.certificate["stop_cells"]))


def n_uav(entry) -> int:
    return entry.instance.recipe["overrides"]["n_uav"]


def test_the_families_cover_every_size_and_layout_on_shared_seeds():
    found = {(e.instance.family, n_uav(e), e.instance.recipe["seed"]) for e in MISSIONS}
    seeds = {fam: range(base, base + instances.FLEET_MISSION_PER)
             for fam, (base, _) in instances.FLEET_MISSION_FAMILIES.items()}
    assert found == {(fam, U, s) for fam in seeds for U in instances.FLEET_MISSION_SIZES for s in seeds[fam]}
    assert {e.instance.recipe["overrides"].get("md_layout", "uniform") for e in MISSIONS} == {"uniform", "clustered"}


def test_every_certificate_rescores_to_its_value_and_holds_one_stop_per_uav():
    for e in MISSIONS:
        assert mismatches(e) == [], e.instance.id
        c = e.certificate
        assert len(c["stop_cells"]) == len(set(c["decision"]["uav"]) | set(range(n_uav(e)))) == n_uav(e)
        assert c["solved"] == (c["proof"]["status"] == "optimal" and c["gap"] <= SOLVED_GAP)
        assert 1 <= c["proof"]["n_solves"] <= c["proof"]["n_tuples"]


def test_the_certified_value_is_the_model_at_the_stops_plus_each_uavs_flight():
    """Recomputed here from the model alone: the fleet's cost at the stop positions plus
    ``eps T_u E_u`` of each UAV's shortest-path slots from its own start."""
    scen = instances.build_scenario(FLOWN.instance.recipe)
    answer = certificate_answer(FLOWN)
    at, flights = [], 0.0
    for q0, cell in zip(scen.uav_starts, answer["stop_cells"]):
        at.append(q0 if cell is None else scen.grid.centre(np.array(cell)))
        flights += 0.0 if cell is None else flight_cost(scen, int(flight_field(scen, q0).slots[tuple(cell)]))
    ev = evaluate(scen, decision_from_json(answer["decision"], scen), link=links(scen, np.array(at)))
    assert bool(ev.feasible) and float(ev.objective) + flights == pytest.approx(FLOWN.certificate["value"], rel=1e-9)


@pytest.mark.parametrize("entry", list(QUICK.values()), ids=list(QUICK))
def test_each_familys_quickest_bound_is_re_proved(entry):
    assert mismatches(entry, deep=True) == []


@pytest.mark.parametrize("entry", [FLOWN, ONE], ids=["flown", "quickest"])
def test_the_first_uavs_stop_with_the_others_at_their_starts_scores_at_least_the_bound(entry, tmp_path):
    """UAV 0 at its certified stop, every other UAV at its start, ``best``'s fleet decision
    there: a feasible answer worth the model's cost plus UAV 0's flight, never below the
    certified bound."""
    scen = instances.build_scenario(entry.instance.recipe)
    cell = entry.certificate["stop_cells"][0]
    at = np.array(scen.uav_starts, dtype=float)
    flight = 0.0
    if cell is not None:
        at[0] = scen.grid.centre(np.array(cell))
        flight = flight_cost(scen, int(flight_field(scen, scen.uav_starts[0]).slots[tuple(cell)]))
    res = best.solve(scen, at=at, rng=0)
    answer = {"stop_cells": [cell] + [None] * (n_uav(entry) - 1), "decision": res.decision.to_json()}
    (tmp_path / f"{entry.instance.id}.json").write_text(json.dumps(answer))
    row = score([entry], tmp_path, "first-uav")[0]
    assert row.feasible and row.objective == pytest.approx(res.objective + flight, rel=1e-12)
    assert row.objective >= entry.certificate["bound"] * (1 - 1e-9)


def _blocked_cell(scen) -> list:
    return [int(v) for v in np.argwhere(scen.grid.blocked)[0]]


def _with(**changes) -> dict:
    return {**certificate_answer(FLOWN), **changes}


def test_malformed_and_infeasible_answers_are_verdicts_naming_why():
    scen = instances.build_scenario(FLOWN.instance.recipe)
    cells = FLOWN.certificate["stop_cells"]
    U = n_uav(FLOWN)
    uav = list(FLOWN.certificate["decision"]["uav"])
    offloaded = FLOWN.certificate["decision"]["site"].index("U")
    uav[offloaded] = U
    cases = [
        ({"decision": certificate_answer(FLOWN)["decision"]}, "malformed: stop_cells: missing field"),
        (_with(stop_cells=cells[:-1]), f"malformed: stop_cells: expected a list of {U} entries"),
        (_with(stop_cells=cells + [None]), f"malformed: stop_cells: expected a list of {U} entries"),
        (_with(stop_cells=cells[0]), "malformed: stop_cells: expected a list"),
        (_with(stop_cells=[[1.5, 2]] + cells[1:]), "malformed: stop_cells[0]: must be a pair of integers"),
        (_with(stop_cells=cells[:-1] + [_blocked_cell(scen)]),
         f"infeasible: stop_cells[{U - 1}]: {_blocked_cell(scen)} is not a free cell reachable from UAV {U - 1}'s start"),
        (_with(stop_cells=[[scen.grid.width, 0]] + cells[1:]), "infeasible: stop_cells[0]: "),
        (_with(decision={**certificate_answer(FLOWN)["decision"], "uav": uav}), f"infeasible: uav[{offloaded}]"),
        (_with(decision=None), "malformed: decision: missing field"),
    ]
    for answer, words in cases:
        verdict = judge(FLOWN.instance, answer)
        assert not verdict.feasible and verdict.objective is None and words in verdict.reason, (words, verdict.reason)


def test_null_and_empty_stop_cells_are_the_starts():
    """MATLAB's ``jsonencode`` writes an empty matrix as ``[]``: the same answer as null."""
    none = _with(stop_cells=[None] * n_uav(FLOWN))
    empty = _with(stop_cells=[[]] * n_uav(FLOWN))
    scen = instances.build_scenario(FLOWN.instance.recipe)
    res = best.solve(scen, at=np.array(scen.uav_starts, dtype=float), rng=0)
    for answer in (none, empty):
        verdict = judge(FLOWN.instance, {**answer, "decision": res.decision.to_json()})
        assert verdict.feasible and verdict.objective == pytest.approx(res.objective, rel=1e-12)


def test_a_fleet_mission_entry_with_a_wrong_stop_list_is_named(tmp_path):
    raw = FLOWN.to_json()
    raw["certificate"] = {**raw["certificate"], "stop_cells": [[1, 2, 3]]}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"format": VERSION_2, "instances": [raw]}))
    code, _, err = run_cli("bench", "list", "--set", path)
    assert code == 2 and "certificate.stop_cells[0]" in err and FLOWN.instance.id in err, err


@pytest.fixture
def toy():
    yield from registered(TOY)


def test_bench_run_answers_fleet_missions_with_fleet_methods_only(toy, tmp_path):
    """``best`` (a fleet method) flies the certified placement: judged by the model at its
    stops, never below the bound; the toy plug-in (no ``fleet``) is not asked."""
    assert runner.applicable(MISSIONS, "toy") == []
    assert runner.applicable(MISSIONS, "best") == MISSIONS
    with Store(tmp_path / "r.sqlite") as store:
        rows = runner.run([ONE], "best", store, progress=False)
    assert len(rows) == 1 and rows[0].feasible and rows[0].kind == "fleet-mission"
    assert rows[0].objective >= ONE.certificate["bound"] * (1 - 1e-9)


def test_bench_run_flies_the_named_fleet_placements_on_the_fleet_missions_only(tmp_path):
    """``mission:stay`` (every UAV at its start) and ``mission:kmeans`` answer the
    fleet-mission instances alone, judged by the model, never below the certified bound."""
    assert runner.applicable(V2.entries, "mission:kmeans") == MISSIONS
    with Store(tmp_path / "r.sqlite") as store:
        stay, kmeans = (runner.run([ONE], f"mission:{m}", store, progress=False)[0] for m in ("stay", "kmeans"))
        answer = next(iter(store.get([runner.run_key(ONE, "mission:stay", {}, 1)]).values()))["outputs"]["answer"]
    assert answer["stop_cells"] == [None] * n_uav(ONE)
    for row in (stay, kmeans):
        assert row.feasible and row.objective >= ONE.certificate["bound"] * (1 - 1e-9), row


@pytest.mark.parametrize("method, words", [
    ("mission:tdo", "mission:tdo: its stops lie on straight segments"),
    ("mission:ours", "mission:ours: not a fleet placement"),
])
def test_bench_run_refuses_a_mission_that_is_no_fleet_placement_by_name(method, words, tmp_path):
    code, _, err = run_cli("bench", "run", "--set", VERSION_2, "--method", method, "--out", tmp_path / "o")
    assert code == 2 and words in err and "mission:kmeans" in err and len(err.strip().splitlines()) == 1, err
    code, _, err = run_cli("bench", "run", "--set", VERSION_2, "--method", "mission:stay", "--option", "a=1",
                           "--out", tmp_path / "o")
    assert code == 2 and "--option" in err and len(err.strip().splitlines()) == 1, err


def test_export_writes_the_fleet_scenario_and_the_answer_format(tmp_path):
    out = exported([FLOWN], tmp_path, VERSION_2)
    scen = json.loads((out / "scenarios" / f"{FLOWN.instance.id}.json").read_text())
    assert len(scen["uav_starts"]) == n_uav(FLOWN)
    answer = json.loads((out / "best-known" / f"{FLOWN.instance.id}.json").read_text())
    assert answer["stop_cells"] == FLOWN.certificate["stop_cells"]
    row = score([FLOWN], out / "best-known", "best-known")[0]
    assert row.feasible and row.objective == pytest.approx(FLOWN.certificate["value"], rel=1e-12)


def test_build_keep_leaves_every_line_of_the_set_file_byte_for_byte(tmp_path):
    """Every definition of version 2 unchanged (the fleet-mission families added nothing
    to the others): ``build --keep`` of the shipped file certifies nothing and writes its
    instance lines as they are."""
    out = tmp_path / "out.json"
    summary = build(out, table=tmp_path / "t.csv", version=VERSION_2, keep=V2, progress=False)
    assert summary["instances"] == len(V2.entries)
    assert out.read_text().splitlines()[1:] == V2.path.read_text().splitlines()[1:]
