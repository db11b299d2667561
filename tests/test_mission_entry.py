"""The one mission entry point ``formulations.mission.run.run`` (docs/interface.md "mission"):
every stop kind through it, what it refuses up front, its time limit, the planner's phi,
the range pieces, replay as a declared capability, and the import layering of the mission."""

import ast
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from formulations import registry
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.core.jobs import max_jobs
from formulations.core.scenario import target_md
from formulations.mission import fleet_missions
from formulations.mission import global_stop as gs
from formulations.mission import run as mission
from formulations.mission import tdo
from formulations.mission.slots import SlotLinks, count_pieces, slot_positions
from formulations.paths import exact
from compare.testing import make_scenario

ROOT = Path(__file__).resolve().parents[1]
EIGHT = {"S": 800.0, "G": 8, "N_o_min": 10, "N_o_max": 10}
FAST_CA = {"termination": {"max_iterations": 8}}


def _cli(capsys, *args):
    code = main(["mission", *args, "--json"])
    out, err = capsys.readouterr()
    return code, (json.loads(out) if code == 0 else None), err


def _untimed(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ("solve_time_s", "search_time_s")}


# --- one entry point for every stop kind -----------------------------------------------


def test_cli_global_is_the_entry_points_global(tmp_path, capsys):
    scen = make_scenario("small", 8, **EIGHT)
    path = tmp_path / "s.json"
    sc.save(scen, path)
    code, out, _ = _cli(capsys, str(path), "--method", "global", "--assign", "ran", "--seed", "3")
    spec = mission.MissionSpec(planner=None, assign="ran", stop="global")
    assert code == 0 and _untimed(out) == _untimed(mission.run(sc.load(path), spec, rng=3).to_json())
    assert out["stop_kind"] == "global"


@pytest.mark.parametrize("stop", mission.STOPS)
def test_every_stop_kind_runs_through_run(stop):
    scen = make_scenario("small", 8, **EIGHT)
    spec = mission.MissionSpec(planner=None if stop in mission.PLACEMENTS else mission.STRAIGHT, assign="ran", stop=stop)
    res = mission.run(scen, spec, rng=1)
    direct = (gs.solve(scen, assign="ran", rng=1) if stop == "global"
              else fleet_missions.solve(scen, stop, assign="ran", rng=1) if stop in fleet_missions.KINDS
              else tdo.solve(scen, assign="ran", stop=stop, rng=1))
    assert res.L == direct.L and res.to_json()["stop_kind"] == stop


def test_the_default_mission_is_the_papers_tdo():
    assert mission.DEFAULT == mission.METHODS["tdo"] and mission.DEFAULT.assign == tdo.DEFAULT_ASSIGN


# --- refused up front ------------------------------------------------------------------


@pytest.mark.parametrize("stop", mission.STOPS)
def test_an_empty_batch_is_refused_for_every_stop_kind(stop):
    scen = make_scenario("small", 1, **EIGHT, lam=0.0)
    assert scen.n_tasks == 0
    spec = mission.MissionSpec(planner=None if stop in mission.PLACEMENTS else mission.STRAIGHT, assign="ran", stop=stop)
    with pytest.raises(InputError, match="tasks: the batch is empty"):
        mission.run(scen, spec, rng=0)


@pytest.mark.parametrize("extra", [["--method", "tdo"], ["--method", "global"], ["--method", "ca"]])
def test_cli_exits_2_on_an_empty_batch(tmp_path, capsys, extra):
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 1, **EIGHT, lam=0.0), path)
    code, _, err = _cli(capsys, str(path), *extra, "--seed", "0")
    assert code == 2 and "batch is empty" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("extra", [["--assign", "relax"], ["--method", "global", "--assign", "relax"],
                                   ["--planner", "euclid"]])
def test_bound_only_methods_are_refused_naming_the_usable_ones(tmp_path, capsys, extra):
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 8, **EIGHT), path)
    code, _, err = _cli(capsys, str(path), *extra, "--seed", "0")
    kind = "planner" if "--planner" in extra else "assignment"
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert all(name in err for name in mission.usable(kind))


def test_usable_methods_exclude_the_bounds():
    assert "relax" not in mission.usable("assignment") and "euclid" not in mission.usable("planner")
    assert {"ca", "best"} <= set(mission.usable("assignment")) and {"straight", "exact"} <= set(mission.usable("planner"))


@pytest.mark.parametrize("jobs", [0, max_jobs() + 1, 1_000_000_000])
def test_jobs_outside_the_documented_range_are_refused(jobs):
    with pytest.raises(InputError, match="jobs"):
        mission.run(make_scenario("small", 8, **EIGHT), mission.METHODS["tdo"], jobs=jobs, rng=0)


def test_cli_refuses_a_billion_jobs(tmp_path, capsys):
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 8, **EIGHT), path)
    code, _, err = _cli(capsys, str(path), "--jobs", "1000000000", "--seed", "0")
    assert code == 2 and "jobs" in err


@pytest.mark.parametrize("overrides,what", [({"G": 1024}, "flight field"), ({"K": 2000, "R_comm": 8000}, "bound at the start")])
def test_a_global_search_whose_setup_cannot_fit_its_limit_is_refused_up_front(overrides, what):
    """The flight field over every cell and the start's bound over every task cannot be cut:
    under a limit they cannot meet, the global search refuses before starting them."""
    scen = make_scenario("paper", 1, **overrides)
    with pytest.raises(InputError, match=what):
        mission.run(scen, mission.METHODS["global"], time_limit=1e-3)
    gs.refuse_unless_the_setup_fits(scen, gs.Deadline(None), gs.GlobalSettings().n_levels)  # no limit: nothing refused


def test_region_links_are_each_mds_own_links_at_the_nearest_point():
    """The O(K) region links (issue 26: K = 100,000 held K x K links) against one
    ``model.links`` call per MD, under a link model that needs line of sight."""
    from dataclasses import replace

    from formulations.core.model import links

    scen = make_scenario("small", 4, link_model="nlos")
    free = replace(scen, params=scen.params.with_(link_model="distance"))
    lo, hi = np.array([300.0, 200.0]), np.array([700.0, 900.0])
    got = gs.region_links(scen, free, lo, hi)
    near = np.clip(scen.mds, lo, hi)
    rows = [links(free, near[j]) for j in range(scen.K)]
    assert got.distance.tolist() == [r.distance[j] for j, r in enumerate(rows)]
    assert got.gain.tolist() == [r.gain[j] for j, r in enumerate(rows)]
    assert got.can_offload.tolist() == [bool(r.can_offload[j]) for j, r in enumerate(rows)]


# --- status ----------------------------------------------------------------------------


def test_global_status_is_the_assignment_status_at_the_stop():
    scen = make_scenario("small", 8, **EIGHT)
    heuristic = mission.run(scen, mission.MissionSpec(planner=None, assign="ran", stop="global"), rng=0)
    assert heuristic.status == heuristic.result.status == "feasible"
    certified = mission.run(scen, mission.METHODS["global"], rng=0)
    assert certified.status == certified.result.status


# --- time limit ------------------------------------------------------------------------


def test_a_time_limit_returns_the_best_slot_solved_with_status_time_limit():
    scen = make_scenario("small", 3, L=0.5)
    spec = mission.MissionSpec(planner=mission.STRAIGHT, assign="ca", stop="search")
    scan = tdo.TdoSettings(search="scan")
    settings = registry.get("assignment", "ca").make_settings(FAST_CA)
    full = mission.run(scen, spec, settings=scan, assign_settings=settings, rng=2)
    cut = mission.run(scen, spec, settings=scan, assign_settings=settings, rng=2, time_limit=1e-6)
    assert full.status == "feasible" and cut.status == "time_limit"
    assert cut.stop_result.n_solves < full.stop_result.n_solves and cut.L >= full.L
    assert cut.L == min(cut.stop_result.solved.values())


def test_a_time_limit_cuts_the_global_search_through_the_entry_point():
    scen = make_scenario("small", 5, **EIGHT)
    cut = mission.run(scen, mission.MissionSpec(planner=None, assign="ran", stop="global"), rng=0, time_limit=1e-6)
    full = mission.run(scen, mission.MissionSpec(planner=None, assign="ran", stop="global"), rng=0)
    assert cut.status == "time_limit" and cut.lower_bound <= full.L <= cut.L


@pytest.mark.slow
@pytest.mark.parametrize("name,overrides,method", [
    ("tdo, K = 1000 clustered", dict(K=1000, md_layout="clustered", cluster_sigma=1e-300), "tdo"),
    ("global, eps = 0", dict(eps=0.0), "global"),
])
def test_slow_missions_end_within_their_time_limit(name, overrides, method):
    """Missions that ran for 80-90 s (issue 26) end within the limit plus 2 s, with an answer."""
    scen = make_scenario("paper", 1, **overrides)
    mission.run(make_scenario("small", 1), mission.METHODS[method], rng=0)  # compiled kernels, loaded modules
    started = time.perf_counter()
    res = mission.run(scen, mission.METHODS[method], rng=0, time_limit=5.0)
    wall = time.perf_counter() - started
    assert res.status == "time_limit" and math.isfinite(res.L)
    assert wall <= 5.0 + 2.0, f"{name}: {wall:.1f} s"


# --- the planner's phi (issue 27, bug 1) -----------------------------------------------


def test_a_mission_plans_with_the_scenarios_phi():
    scen = make_scenario("small", 2, phi=6.0)
    grid = scen.grid
    start = tuple(grid.cell_of(scen.uav_start).tolist())
    goal = tuple(grid.cell_of(scen.mds[target_md(scen)]).tolist())
    with_phi = exact.plan(grid, start, goal, settings=exact.ExactSettings(phi=6.0)).R
    assert with_phi != exact.plan(grid, start, goal).R  # the scenario's phi matters here
    assert mission.flight_path(scen, "exact", rng=0).R == with_phi


# --- range pieces (issue 25) -----------------------------------------------------------


def test_every_search_mode_reports_the_paths_range_pieces():
    scen = make_scenario("small", 0, R_comm=300.0, L=2.0)
    slots = slot_positions(np.stack([scen.uav_start, scen.mds[target_md(scen)]]), scen.params.v_max, scen.params.L)
    pieces = len(SlotLinks.of(scen, slots).pieces())
    assert pieces > 1
    assert count_pieces(scen, slots, chunk=7) == pieces
    scan = tdo.solve(scen, assign="ran", settings=tdo.TdoSettings(search="scan"), rng=1)
    bound = tdo.solve(scen, assign="ran", rng=1)
    end = tdo.solve(scen, assign="ran", stop="end", rng=1)
    assert scan.n_pieces == bound.n_pieces == pieces and end.n_pieces is None


# --- replay as a declared capability ---------------------------------------------------


def test_replay_is_used_iff_the_spec_declares_it():
    scen = make_scenario("small", 6, L=0.4, M=0.0005)
    assert tdo.slot_solver("ca", scen, seed=0).replay is not None
    assert tdo.slot_solver("ran", scen, seed=0).replay is None
    registry.register(registry.MethodSpec(name="pso_undeclared", kind="assignment", module="heuristics.assignment.pso",
                                          settings="PsoSettings"))
    try:
        assert tdo.slot_solver("pso_undeclared", scen, seed=0).replay is None
        settings = registry.get("assignment", "pso").make_settings({"termination": {"max_iterations": 8}})
        plain = tdo.solve(scen, assign="pso_undeclared", assign_settings=settings, rng=6)
        replayed = tdo.solve(scen, assign="pso", assign_settings=settings, rng=6)
    finally:
        registry.unregister("assignment", "pso_undeclared")
    assert plain.n_replayed == 0 < replayed.n_replayed
    assert (plain.t_stop, plain.L) == (replayed.t_stop, replayed.L)


# --- layering --------------------------------------------------------------------------


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports, lazy imports included."""
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_formulations_never_import_heuristics_or_compare():
    bad = {str(p.relative_to(ROOT)): sorted(n for n in _imports(p) if n.split(".")[0] in ("heuristics", "compare"))
           for p in (ROOT / "formulations").rglob("*.py")}
    assert {k: v for k, v in bad.items() if v} == {}


def test_replay_does_not_import_the_methods_that_declare_it():
    assert not any(n.startswith(("heuristics.assignment.pso", "heuristics.assignment.ca"))
                   for n in _imports(ROOT / "heuristics" / "assignment" / "replay.py"))
