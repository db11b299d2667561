"""The fleet's heuristic missions (formulations.mission.fleet_missions, docs/model.md section
13) and the fleet through the one mission entry point and ``uavfog mission``: the certified
placement's bound below every baseline, the baselines' own definitions, U = 1 the paper's TDO."""

import itertools
import json

import numpy as np
import pytest

from compare.cli import main
from compare.testing import make_scenario
from formulations import registry
from formulations.core import scenario as scenario_io
from formulations.core.model import evaluate
from formulations.core.scenario import preset_params
from formulations.mission import fleet_missions as fm
from formulations.mission import fleet_stop as fs
from formulations.mission import run as mission
from formulations.mission.global_stop import flight_field
from tests.support import fly

COARSE4 = {"S": 400.0, "G": 4, "N_o_min": 2, "N_o_max": 2, "M": preset_params("small").M / 10}


def test_weighted_kmeans_finds_the_optimum_of_a_tiny_set():
    # the best 2-partition of six weighted points by enumeration, against Lloyd's answer
    rng = np.random.default_rng(4)
    points, weights = rng.uniform(0, 100, (6, 2)), rng.uniform(0.5, 3, 6)

    def cost(labels):
        total = 0.0
        for j in (0, 1):
            m = labels == j
            if m.any():
                c = weights[m] @ points[m] / weights[m].sum()
                total += float(weights[m] @ np.sum((points[m] - c) ** 2, axis=1))
        return total

    best = min(cost(np.array(ls)) for ls in itertools.product((0, 1), repeat=6))
    centres, labels = fm.weighted_kmeans(points, weights, 2, 0)
    assert cost(labels) == pytest.approx(best, rel=1e-9)
    for j in (0, 1):  # a fixed point: each centre the weighted mean of its points
        m = labels == j
        np.testing.assert_allclose(centres[j], weights[m] @ points[m] / weights[m].sum())


def test_kmeans_stops_are_the_candidates_nearest_the_centres():
    scen = make_scenario("small", 3, **COARSE4, n_uav=2)
    res = fm.solve(scen, "kmeans", assign="ran", seed=0)
    centres, _ = fm.weighted_kmeans(scen.mds, fm.md_work(scen), 2, res.seed)
    for u, stop in enumerate(res.stops):
        field = flight_field(scen, scen.uav_starts[u])
        cells = np.argwhere(field.candidates)
        nearest = [tuple(cells[np.argmin(np.hypot(*(scen.grid.centre(cells) - c).T))]) for c in centres]
        assert tuple(stop["cell"]) in nearest
        assert stop["slots"] == field.slots[tuple(stop["cell"])]


def test_stay_is_the_assignment_at_the_starts():
    scen = make_scenario("small", 2, **COARSE4, n_uav=3)
    res = fm.solve(scen, "stay", assign="ca", seed=5)
    direct = registry.load("assignment", "ca").solve(scen, at=scen.uav_starts, rng=5)
    assert res.L == float(evaluate(scen, direct.decision, at=scen.uav_starts).objective)
    assert res.flight_energy == 0 and all(s["cell"] is None for s in res.stops)


def test_one_uav_tdo_is_the_papers_tdo_mission():
    scen = make_scenario("small", 1)
    fleet = fm.solve(scen, "tdo", seed=3)
    paper = fly(scen, "tdo", seed=3)
    assert fleet.L == pytest.approx(paper.L, rel=1e-12)
    np.testing.assert_allclose(fleet.at[0], paper.to_json()["stop"])


@pytest.mark.parametrize("seed", [0, 3])
def test_the_certified_bound_is_below_every_grid_placement(seed):
    # kmeans and stay place the UAVs where the global search does (starts, cell centres);
    # tdo stops between cell centres on segments through obstacles, so it may come out below
    scen = make_scenario("small", seed, **COARSE4, n_uav=2, K=4)
    glob = fs.solve(scen, seed=0)
    assert glob.status == "optimal"
    for kind in ("kmeans", "stay"):
        for assign in ("best", "ca"):
            other = fm.solve(scen, kind, assign=assign, seed=0)
            assert glob.lower_bound <= other.L, (kind, assign)
            if assign == "best":  # the same leaf method: the placement can only be better, within best's gap
                assert glob.L <= other.L * (1 + 1e-3), kind


def test_same_seed_same_baselines():
    scen = make_scenario("small", 4, **COARSE4, n_uav=3)
    for kind in fm.KINDS:
        a, b = (fm.solve(scen, kind, assign="ca", seed=11) for _ in range(2))
        assert (a.L, a.stops) == (b.L, b.stops)


def _cli(capsys, *args):
    code = main(["mission", *args])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 and "--json" in args else None), err


@pytest.fixture
def fleet_file(tmp_path):
    path = tmp_path / "fleet.json"
    scenario_io.save(make_scenario("small", 3, **COARSE4, n_uav=2), path)
    return path


def test_cli_fleet_missions(fleet_file, capsys):
    code, glob, _ = _cli(capsys, str(fleet_file), "--stop", "global", "--seed", "0", "--json")
    assert code == 0 and glob["method"] == "global" and glob["status"] == "optimal" and glob["n_uav"] == 2
    assert len(glob["stops"]) == 2 and glob["lower_bound"] <= glob["L"]
    assert glob["L"] == fs.solve(scenario_io.load(fleet_file), seed=0).L
    for method in ("kmeans", "stay", "tdo"):
        code, obj, _ = _cli(capsys, str(fleet_file), "--method", method, "--seed", "0", "--json")
        assert code == 0 and obj["stop_kind"] == ("tdo" if method == "tdo" else method)
        if method != "tdo":
            assert obj["L"] >= glob["lower_bound"]


@pytest.mark.parametrize("args", [["--method", "ours"], ["--method", "ca"], ["--stop", "search", "--planner", "exact"],
                                  ["--stop", "kmeans", "--planner", "exact"], ["--method", "global", "--stop", "stay"]])
def test_cli_refuses_what_a_fleet_cannot_fly(fleet_file, capsys, args):
    code, _, err = _cli(capsys, str(fleet_file), *args)
    assert code == 2 and err.count("\n") == 1


def test_cli_fleet_global_time_limit(tmp_path, capsys):
    path = tmp_path / "paper.json"
    scenario_io.save(make_scenario("paper", 11, n_uav=2), path)
    code, obj, _ = _cli(capsys, str(path), "--stop", "global", "--time-limit", "2", "--json")
    assert code == 0 and obj["status"] == "time_limit" and obj["lower_bound"] <= obj["L"]
    assert obj["solve_time_s"] <= 3.0
