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

from formulations import registry
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.core.jobs import max_jobs
from formulations.core.scenario import target_md
from formulations.core.termination import Termination
from formulations.mission import fleet_missions
from formulations.mission import global_stop as gs
from formulations.mission import run as mission
from formulations.mission import tdo
from formulations.mission.request import PLACEMENTS, STOPS, STRAIGHT, MissionSpec, combinations, default, resolve_mission, usable
from formulations.mission.slots import SlotLinks, count_pieces, slot_positions
from formulations.paths import exact
from compare.testing import make_scenario
from tests.support import fly, run_cli_json, run_process

ROOT = Path(__file__).resolve().parents[1]
EIGHT = {"S": 800.0, "G": 8, "N_o_min": 10, "N_o_max": 10}
FAST_CA = {"termination": {"max_iterations": 8}}



def _untimed(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in ("solve_time_s", "search_time_s")}


# --- one entry point for every stop kind -----------------------------------------------


def test_cli_global_is_the_entry_points_global(tmp_path, capsys):
    scen = make_scenario("small", 8, **EIGHT)
    path = tmp_path / "s.json"
    sc.save(scen, path)
    code, out, _ = run_cli_json("mission", str(path), "--method", "global", "--assign", "ran", "--seed", "3")
    spec = MissionSpec(planner=None, assign="ran", stop="global")
    assert code == 0 and _untimed(out) == _untimed(fly(sc.load(path), spec, seed=3).to_json())
    assert out["stop_kind"] == "global"


@pytest.mark.parametrize("stop", STOPS)
def test_every_stop_kind_runs_through_run(stop):
    scen = make_scenario("small", 8, **EIGHT)
    spec = MissionSpec(planner=None if stop in PLACEMENTS else STRAIGHT, assign="ran", stop=stop)
    res = fly(scen, spec, seed=1)
    direct = (gs.solve(scen, assign="ran", seed=1) if stop == "global"
              else fleet_missions.solve(scen, stop, assign="ran", seed=1) if stop in fleet_missions.KINDS
              else tdo.solve(scen, assign="ran", stop=stop, seed=1))
    assert res.L == direct.L and res.to_json()["stop_kind"] == stop


def test_the_default_mission_is_the_papers_tdo_registered_by_the_heuristics():
    """formulations' own combinations name only its methods; the paper's come with the
    heuristics' entry point, which makes TDO (straight path, CA, the stop search) the default."""
    from formulations.mission import request
    from heuristics import methods

    assert default() == combinations()["tdo"] == MissionSpec(planner=STRAIGHT, assign="ca", stop="search")
    own = {name: spec for name, spec in request._COMBINATIONS.items() if name in ("ours", "global")}
    assert all(registry.get("assignment", s.assign).module.startswith("formulations.") for s in own.values())
    assert {s.name for s in methods.SPECS} >= {"ran", "ga", "pso", "ca", "aco", "ompl"}
    assert not any(spec.module.startswith("heuristics.") for spec in registry.specs("assignment")
                   if spec not in methods.SPECS)


#: A mission run where the heuristics cannot be imported: formulations alone.
_WITHOUT_HEURISTICS = r"""
import sys
sys.modules["heuristics"] = None
from formulations import registry
from formulations.mission import run
from formulations.mission.request import combinations, default, resolve_mission
print(default(), sorted(combinations()), [n for k in registry.KINDS for n in registry.names(k)], sep="\n")
res = run.run(resolve_mission(sys.argv[1], seed=0))
print(res.status, res.to_json()["method"])
"""


def test_formulations_runs_its_own_default_mission_without_the_heuristics(tmp_path):
    """Without the heuristics the default is ``ours`` (formulations' methods only) and it runs."""
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 4, **EIGHT), path)
    proc = run_process("-c", _WITHOUT_HEURISTICS, path, ok=True)
    spec, names, methods, flown = proc.stdout.strip().splitlines()
    assert spec == repr(MissionSpec(planner="exact", assign="best", stop="search"))
    assert names == repr(["global", "kmeans", "ours", "stay"])
    assert not set(eval(methods)) & {"ran", "ga", "pso", "ca", "aco", "ompl"}
    assert flown.split()[1] == "ours"


#: Which assignment methods the command line, the library API and the environments know
#: when no installed distribution declares an entry point.
_WITHOUT_ENTRY_POINTS = r"""
import importlib.metadata, sys
importlib.metadata.entry_points = lambda **_: ()
module = __import__(sys.argv[1], fromlist=["_"])
from formulations import registry
from formulations.mission.request import default
print(sorted(registry.names("assignment")), default().assign)
"""


@pytest.mark.parametrize("front", ["compare", "uavfog.api", "uavfog.envs.rules"])
def test_the_fronts_know_the_papers_methods_without_entry_points(front):
    proc = run_process("-c", _WITHOUT_ENTRY_POINTS, front, ok=True)
    assert proc.stdout.split("]")[0] + "]" == repr(sorted(registry.names("assignment")))
    assert proc.stdout.split()[-1] == "ca"


# --- refused up front ------------------------------------------------------------------


@pytest.mark.parametrize("stop", STOPS)
def test_an_empty_batch_is_refused_for_every_stop_kind(stop):
    scen = make_scenario("small", 1, **EIGHT, lam=0.0)
    assert scen.n_tasks == 0
    spec = MissionSpec(planner=None if stop in PLACEMENTS else STRAIGHT, assign="ran", stop=stop)
    with pytest.raises(InputError, match="tasks: the batch is empty"):
        fly(scen, spec, seed=0)


@pytest.mark.parametrize("extra", [["--method", "tdo"], ["--method", "global"], ["--method", "ca"]])
def test_cli_exits_2_on_an_empty_batch(tmp_path, capsys, extra):
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 1, **EIGHT, lam=0.0), path)
    code, _, err = run_cli_json("mission", str(path), *extra, "--seed", "0")
    assert code == 2 and "batch is empty" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("extra", [["--assign", "relax"], ["--method", "global", "--assign", "relax"],
                                   ["--planner", "euclid"]])
def test_bound_only_methods_are_refused_naming_the_usable_ones(tmp_path, capsys, extra):
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 8, **EIGHT), path)
    code, _, err = run_cli_json("mission", str(path), *extra, "--seed", "0")
    kind = "planner" if "--planner" in extra else "assignment"
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert all(name in err for name in usable(kind))


def test_usable_methods_exclude_the_bounds():
    assert "relax" not in usable("assignment") and "euclid" not in usable("planner")
    assert {"ca", "best"} <= set(usable("assignment")) and {"straight", "exact"} <= set(usable("planner"))


@pytest.mark.parametrize("jobs", [0, max_jobs() + 1, 1_000_000_000])
def test_jobs_outside_the_documented_range_are_refused(jobs):
    with pytest.raises(InputError, match="jobs"):
        fly(make_scenario("small", 8, **EIGHT), combinations()["tdo"], jobs=jobs, seed=0)


def test_cli_refuses_a_billion_jobs(tmp_path, capsys):
    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 8, **EIGHT), path)
    code, _, err = run_cli_json("mission", str(path), "--jobs", "1000000000", "--seed", "0")
    assert code == 2 and "jobs" in err


@pytest.mark.parametrize("overrides,what", [({"G": 1024}, "flight field"), ({"K": 2000, "R_comm": 8000}, "bound at the start")])
def test_a_global_search_whose_setup_cannot_fit_its_limit_is_refused_up_front(overrides, what):
    """The flight field over every cell and the start's bound over every task cannot be cut:
    under a limit they cannot meet, the global search refuses before starting them."""
    scen = make_scenario("paper", 1, **overrides)
    with pytest.raises(InputError, match=what):
        fly(scen, combinations()["global"], time_limit=1e-3)
    gs.refuse_unless_the_setup_fits(scen, gs.Deadline(None), gs.GlobalSettings().n_levels)  # no limit: nothing refused


def test_region_links_are_each_mds_own_links_at_the_nearest_point():
    """The O(K) region links (K = 100,000 would hold K x K links) against one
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
    heuristic = fly(scen, MissionSpec(planner=None, assign="ran", stop="global"), seed=0)
    assert heuristic.status == heuristic.result.status == "feasible"
    certified = fly(scen, combinations()["global"], seed=0)
    assert certified.status == certified.result.status


# --- time limit ------------------------------------------------------------------------


def test_a_time_limit_returns_the_best_slot_solved_with_status_time_limit():
    scen = make_scenario("small", 3, L=0.5)
    spec = MissionSpec(planner=STRAIGHT, assign="ca", stop="search")
    scan = tdo.TdoSettings(search="scan")
    settings = registry.get("assignment", "ca").make_settings(FAST_CA)
    full = fly(scen, spec, stop_options=scan, assign_options=settings, seed=2)
    cut = fly(scen, spec, stop_options=scan, assign_options=settings, seed=2, time_limit=1e-6)
    assert full.status == "feasible" and cut.status == "time_limit"
    assert cut.stop_result.n_solves < full.stop_result.n_solves and cut.L >= full.L
    assert cut.L == min(cut.stop_result.solved.values())


def test_a_time_limit_cuts_the_global_search_through_the_entry_point():
    scen = make_scenario("small", 5, **EIGHT)
    cut = fly(scen, MissionSpec(planner=None, assign="ran", stop="global"), seed=0, time_limit=1e-6)
    full = fly(scen, MissionSpec(planner=None, assign="ran", stop="global"), seed=0)
    assert cut.status == "time_limit" and cut.lower_bound <= full.L <= cut.L


def test_a_missions_time_limit_reaches_its_grid_planner():
    """The planner gets what is left of the mission's limit as its own (the smaller of the
    two when its settings hold one, ``formulations.request.within``); nothing left is
    ``OutOfTime``, not a planner run without a limit."""
    from formulations.core.deadline import Deadline, OutOfTime
    from formulations.paths.exact import ExactPathSettings
    from formulations.request import within
    from heuristics.paths.aco import AcoSettings

    given = within(AcoSettings(phi=3.0), Deadline(2.5), "time_limit", "aco")
    assert 2.0 < given.termination.time_limit <= 2.5 and given.phi == 3.0
    own = AcoSettings(termination=Termination(max_iterations=200, time_limit=1.0))
    assert within(own, Deadline(2.5), "time_limit", "aco").termination.time_limit == 1.0
    assert 0.0 < within(ExactPathSettings(), Deadline(0.5), "time_limit", "exact").termination.time_limit <= 0.5
    scen = make_scenario("small", 2, phi=3.0)
    for planner in ("aco", "exact"):
        request = resolve_mission(scen, MissionSpec(planner=planner, assign="ca", stop="end"), seed=0, time_limit=1e-6)
        time.sleep(1e-3)
        with pytest.raises(OutOfTime, match="were spent before the method could start"):
            mission.flight_path(request)


def test_a_planner_cut_before_any_path_ends_the_mission():
    """Under a mission's limit the planner keeps its own smaller one: ACO cut before its
    first ant arrives has no path to fly (exit 3)."""
    from formulations.core.errors import InfeasibleError
    from heuristics.paths.aco import AcoSettings

    scen = make_scenario("paper", 1)
    spec = MissionSpec(planner="aco", assign="ca", stop="search")
    with pytest.raises(InfeasibleError, match="no path to the target MD within the planner's budget"):
        fly(scen, spec, assign_options=FAST_CA, seed=0, time_limit=60.0,
            planner_options=AcoSettings(termination=Termination(max_iterations=200, time_limit=1e-9)))


@pytest.mark.slow
@pytest.mark.parametrize("name,overrides,method", [
    ("tdo, K = 1000 clustered", dict(K=1000, md_layout="clustered", cluster_sigma=1e-300), "tdo"),
    ("global, eps = 0", dict(eps=0.0), "global"),
])
def test_slow_missions_end_within_their_time_limit(name, overrides, method):
    """Missions that take 80-90 s unlimited end within a 5 s limit plus 2 s, with an answer."""
    scen = make_scenario("paper", 1, **overrides)
    fly(make_scenario("small", 1), combinations()[method], seed=0)  # compiled kernels, loaded modules
    started = time.perf_counter()
    res = fly(scen, combinations()[method], seed=0, time_limit=5.0)
    wall = time.perf_counter() - started
    assert res.status == "time_limit" and math.isfinite(res.L)
    assert wall <= 5.0 + 2.0, f"{name}: {wall:.1f} s"


# --- the planner's phi -----------------------------------------------------------------


def test_a_mission_plans_with_the_scenarios_phi():
    scen = make_scenario("small", 2, phi=6.0)
    grid = scen.grid
    start = tuple(grid.cell_of(scen.uav_start).tolist())
    goal = tuple(grid.cell_of(scen.mds[target_md(scen)]).tolist())
    with_phi = exact.plan(grid, start, goal, settings=exact.ExactPathSettings(phi=6.0)).R
    assert with_phi != exact.plan(grid, start, goal).R  # the scenario's phi matters here
    assert mission.flight_path(resolve_mission(scen, MissionSpec(planner="exact", assign="ca", stop="end"), seed=0)).R == with_phi


# --- range pieces ----------------------------------------------------------------------


def test_every_search_mode_reports_the_paths_range_pieces():
    scen = make_scenario("small", 0, R_comm=300.0, L=2.0)
    slots = slot_positions(np.stack([scen.uav_start, scen.mds[target_md(scen)]]), scen.params.v_max, scen.params.L)
    pieces = len(SlotLinks.of(scen, slots).pieces())
    assert pieces > 1
    assert count_pieces(scen, slots, chunk=7) == pieces
    scan = tdo.solve(scen, assign="ran", settings=tdo.TdoSettings(search="scan"), seed=1)
    bound = tdo.solve(scen, assign="ran", seed=1)
    end = tdo.solve(scen, assign="ran", stop="end", seed=1)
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
        plain = tdo.solve(scen, assign="pso_undeclared", assign_settings=settings, seed=6)
        replayed = tdo.solve(scen, assign="pso", assign_settings=settings, seed=6)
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
