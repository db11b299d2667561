"""The global stop (formulations.mission.global_stop, docs/model.md section 9): the flight-length
field against an independent Dijkstra, optimistic region links, and the branch and bound
against a brute-force scan of every reachable free cell."""

import math
from dataclasses import replace

import numpy as np
import pytest

from formulations.core.errors import InputError
from formulations.core.grid import grid_from_cells
from formulations.core.model import Scenario, links
from formulations.core.scenario import preset_params
from formulations.core.termination import Termination
from formulations.mission import global_stop as gs
from formulations.core.flight import slot_energy
from heuristics.assignment import ca
from compare.testing import make_scenario
from tests.support import FAST_CA, PassesAfter, check_iteration_budgets, reference_lengths, run_cli_json

#: An 8 x 8 version of the ``small`` preset (cells of 100 m): ~55 candidates.
EIGHT = {"S": 800.0, "G": 8, "N_o_min": 10, "N_o_max": 10}
#: A 5 x 5 version for scans with the certified ``best`` (about 1 s per cell).
FIVE = {"S": 500.0, "G": 5, "N_o_min": 3, "N_o_max": 3}
#: The solver-free bound only: RAN's objective is far above S*, so the dual bound would
#: rarely prune more, and it costs ~0.1 s a region.
CHEAP = gs.GlobalSettings(bounds=("cheap",))


def scan(scen, assign, settings=None, rng=0):
    """Brute force written here: ``(L, index)`` minimum over q0 (index -1) and every cell
    with a finite reference length, ``T`` from the reference field."""
    from formulations import registry
    from formulations.mission.tdo import certified_objective

    module = registry.load("assignment", assign)
    a, p = scen.grid.cell, scen.params
    E = p.eps * slot_energy(scen.params)
    lengths = reference_lengths(scen)

    def S(q):
        return certified_objective(scen, module.solve(scen, at=q, settings=settings, rng=rng), q)

    keys = [(S(scen.uav_start), -1)]
    for x, y in zip(*np.nonzero(np.isfinite(lengths))):
        T = math.ceil(lengths[x, y] / (p.v_max * p.L) - 1e-9)
        keys.append((S((np.array([x, y]) + 0.5) * a) + E * T, int(x) * scen.grid.height + int(y)))
    return min(keys), {k: v for v, k in keys}


def check_against_scan(scen, assign, settings=None, search=None):
    res = gs.solve(scen, assign=assign, assign_settings=settings, settings=search, seed=0)
    (L, index), values = scan(scen, assign, settings)
    assert res.L == pytest.approx(L, rel=1e-12, abs=1e-12)
    expected_cell = None if index < 0 else (index // scen.grid.height, index % scen.grid.height)
    if res.stop_cell != expected_cell:  # only an exact tie in L may pick another candidate
        got = -1 if res.stop_cell is None else res.stop_cell[0] * scen.grid.height + res.stop_cell[1]
        assert values[got] == pytest.approx(L, rel=1e-12)
    assert res.lower_bound <= res.L * (1 + 1e-9)
    for k, v in res.solved.items():  # every solve of the search is the scan's value there
        assert v == pytest.approx(values[k], rel=1e-12)
    return res, values


# --- the flight-length field -----------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_flight_field_matches_an_independent_dijkstra(seed):
    scen = make_scenario("small", seed)
    field = gs.flight_field(scen)
    ref = reference_lengths(scen)
    np.testing.assert_array_equal(np.isfinite(field.length), np.isfinite(ref))
    np.testing.assert_allclose(field.length[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-12)
    step = scen.params.v_max * scen.params.L
    T = np.ceil(ref[np.isfinite(ref)] / step - 1e-9)
    np.testing.assert_array_equal(field.slots[np.isfinite(ref)], T)


def test_flight_field_excludes_walled_off_cells_and_cut_corners():
    # start in (0, 0): its side neighbours are blocked and the diagonal to (1, 1) would cut
    grid = grid_from_cells(4, 4, [(1, 0), (0, 1), (2, 3), (3, 2), (2, 1), (1, 2)], 100.0)
    scen = _scenario(grid, q0=(20.0, 30.0), mds=[(350.0, 350.0)], works=[1e6])
    field = gs.flight_field(scen)
    assert field.start_cell == (0, 0)
    assert np.isfinite(field.length[0, 0]) and field.length[0, 0] == pytest.approx(math.dist((20, 30), (50, 50)))
    assert not field.candidates[1, 1] and not field.candidates[2, 2] and not field.candidates[3, 3]
    assert field.candidates.sum() == 1


# --- region bounds ---------------------------------------------------------------------


@pytest.mark.parametrize("link_model", ["distance", "blocked", "nlos"])
def test_region_links_are_optimistic_at_every_cell_of_the_region(link_model):
    scen = make_scenario("small", 4, link_model=link_model, R_comm=600.0)
    free_space = replace(scen, params=scen.params.with_(link_model="distance"))
    a = scen.grid.cell
    rng = np.random.default_rng(0)
    for _ in range(20):
        x0, y0 = rng.integers(0, 18, size=2)
        x1, y1 = x0 + rng.integers(1, 6), y0 + rng.integers(1, 6)
        lo, hi = (np.array([x0, y0]) + 0.5) * a, (np.array([x1, y1]) - 0.5) * a
        opt = gs.region_links(scen, free_space, lo, hi)
        for x in range(x0, min(x1, 20)):
            for y in range(y0, min(y1, 20)):
                true = links(scen, (np.array([x, y]) + 0.5) * a)
                assert np.all(opt.gain >= true.gain)
                assert np.all(opt.can_offload | ~true.can_offload)


# --- the search against brute force ----------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_search_equals_brute_force_with_a_seeded_heuristic(seed):
    # the proof holds for any method that is a function of q; RAN is fast enough to scan
    scen = make_scenario("small", seed, **EIGHT)
    res, values = check_against_scan(scen, "ran", search=None if seed == 0 else CHEAP)
    assert res.n_solves <= len(values)


def test_search_equals_brute_force_at_cheap_flight():
    # M / 1000: flight nearly free, the stop is wherever CA's S is lowest
    scen = make_scenario("small", 5, **EIGHT, M=preset_params("small").M / 1000)
    check_against_scan(scen, "ca", FAST_CA, search=CHEAP)


def test_search_is_deterministic_for_a_seed():
    scen = make_scenario("small", 6, **EIGHT)
    a, b = gs.solve(scen, assign="ran", seed=3, settings=CHEAP), gs.solve(scen, assign="ran", seed=3, settings=CHEAP)
    ja, jb = a.to_json(), b.to_json()
    ja.pop("solve_time_s"), jb.pop("solve_time_s")
    assert ja == jb


def test_result_path_reaches_the_stop_with_length_l():
    scen = make_scenario("small", 7, **EIGHT, M=preset_params("small").M / 1000)
    res = gs.solve(scen, assign="ran", seed=0, settings=CHEAP)
    assert res.stop_cell is not None
    np.testing.assert_allclose(res.path[0], scen.uav_start)
    np.testing.assert_allclose(res.path[-1], res.stop)
    assert res.path_length_m == pytest.approx(reference_lengths(scen)[res.stop_cell], rel=1e-12)
    assert res.t_stop == math.ceil(res.path_length_m / (scen.params.v_max * scen.params.L) - 1e-9)
    assert res.flight_energy == pytest.approx(scen.params.eps * res.t_stop * slot_energy(scen.params))
    assert res.L == pytest.approx(res.S + res.flight_energy)
    assert not np.any(scen.grid.segments_hit(res.path[1:-1], res.path[2:], closed=True))


# --- the certified optimum (best) ------------------------------------------------------


def _scenario(grid, *, q0, mds, works, eps=0.5, **overrides):
    """A hand-made batch: MD j has one task of ``works[j]`` input bits (0: no task)."""
    params = preset_params("small", {"S": grid.cell * grid.width, "G": grid.width, "K": len(mds),
                                     "N_o_min": 0, "N_o_max": 0, **overrides}).with_(eps=eps)
    task_md = np.array([j for j, w in enumerate(works) if w > 0], dtype=np.int64)
    s = np.array([works[j] for j in task_md], dtype=float)
    return Scenario(params=params, grid=grid, mds=np.array(mds, float), uav_start=np.array(q0, float), task_md=task_md,
                    s=s, o=0.1 * s, c=params.cycles_per_bit * s)


def _off_path_world():
    """q0 and the target MD (the busiest: one 3 Mbit task) on the bottom row, 400 m apart; two
    MDs with 2 Mbit each at the top; R_comm = 250 m: nothing can offload from q0, and the
    best stop is near the top pair, far off the straight path (along the bottom row)."""
    grid = grid_from_cells(5, 5, [(2, 1), (2, 2)], 100.0)
    return _scenario(grid, q0=(50.0, 50.0), mds=[(450.0, 50.0), (50.0, 450.0), (150.0, 450.0)],
                     works=[3e6, 2e6, 2e6], R_comm=250.0, M=preset_params("small").M / 10)


def _distance_to_segment(q, a, b):
    t = np.clip(np.dot(q - a, b - a) / np.dot(b - a, b - a), 0, 1)
    return float(np.hypot(*(q - (a + t * (b - a)))))


def test_off_path_stop_with_a_seeded_heuristic():
    scen = _off_path_world()
    res, _ = check_against_scan(scen, "ca", FAST_CA)
    assert _distance_to_segment(res.stop, scen.uav_start, scen.mds[0]) > 1.5 * scen.grid.cell


@pytest.mark.slow
def test_off_path_stop_is_the_certified_optimum():
    scen = _off_path_world()
    res, _ = check_against_scan(scen, "best")
    assert _distance_to_segment(res.stop, scen.uav_start, scen.mds[0]) > 1.5 * scen.grid.cell
    assert res.lower_bound == pytest.approx(res.L, rel=2e-3)
    assert res.n_solves < res.n_candidates


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_search_equals_brute_force_with_best(seed):
    scen = make_scenario("small", seed, **FIVE, M=preset_params("small").M / 10)
    res, _ = check_against_scan(scen, "best")
    assert res.lower_bound == pytest.approx(res.L, rel=2e-3)


# --- the command line ------------------------------------------------------------------



def test_cli_global_mission_json(tmp_path, capsys):
    from formulations.core import scenario as sc

    scen = make_scenario("small", 8, **EIGHT)
    path = tmp_path / "s.json"
    sc.save(scen, path)
    code, out, _ = run_cli_json("mission", str(path), "--method", "global", "--assign", "ran", "--seed", "2", "--json")
    assert code == 0
    for key in ("L", "t_stop", "stop", "S_at_stop", "flight_energy", "path_R", "method", "solve_time_s", "lower_bound", "path"):
        assert key in out
    expected = gs.solve(sc.load(path), assign="ran", seed=2)
    assert out["method"] == "ran+global" and out["L"] == expected.L and out["stop"] == expected.stop.tolist()
    assert out["lower_bound"] <= out["L"]


@pytest.mark.parametrize("extra", [["--planner", "exact"], ["--stop", "end"], ["--search", "scan"], ["--assign", "nope"]])
def test_cli_global_rejects_options_it_does_not_use(tmp_path, capsys, extra):
    from formulations.core import scenario as sc

    path = tmp_path / "s.json"
    sc.save(make_scenario("small", 8, **EIGHT), path)
    code, _, err = run_cli_json("mission", str(path), "--method", "global", *extra, "--json")
    assert code == 2 and len(err.strip().splitlines()) == 1


def test_time_limit_cuts_the_search_with_a_valid_bound():
    """A limit that passes before the search's loop (0 is refused: a call that may not run
    has no answer, docs/interface.md section 10) leaves the answer at q0 and a valid bound."""
    scen = make_scenario("small", 5, **EIGHT)
    with pytest.raises(InputError, match="time_limit: must be in"):
        gs.GlobalSettings(bounds=("cheap",), termination=Termination(time_limit=0.0))
    full = gs.solve(scen, assign="ran", seed=0, settings=CHEAP)
    cut = gs.solve(scen, assign="ran", seed=0, settings=gs.GlobalSettings(bounds=("cheap",),
                                                                          termination=Termination(time_limit=1e-9)))
    assert cut.status == "time_limit" and full.status == full.result.status  # ran's own status at the stop
    assert cut.n_solves == 1 and cut.stop_cell is None  # only q0, solved before the loop
    assert cut.lower_bound <= full.L <= cut.L


def test_an_iteration_budget_cuts_the_search_by_its_work_with_a_valid_bound():
    """``termination.max_iterations`` stops the loop after that many items explored, at every
    budget below the full run's (``check_iteration_budgets``)."""
    scen = make_scenario("small", 1, S=600.0, G=6, N_o_min=10, N_o_max=10)
    L_glob, _, values = gs.brute_force(scen, assign="ran", seed=0)
    full = gs.solve(scen, assign="ran", seed=0, settings=CHEAP)
    assert full.n_iterations > 10 and "budget" not in full.message

    def cut(k):
        return gs.solve(scen, assign="ran", seed=0, settings=replace(CHEAP, termination=Termination(max_iterations=k)))

    check_iteration_budgets(cut, full, range(1, full.n_iterations), L_glob, values)


def test_summary_counts_missions_below_the_global_optimum():
    from compare.figures.fig_global import summarize

    rows = [{"layout": "uniform", "L_glob": 10.0, "tdo": d, "tdo_rel": d / 10.0} for d in (0.5, -0.2, 0.0, -1.0)]
    out = summarize(rows, methods=("tdo",))["uniform"]["tdo"]
    assert out["n_below"] == 2 and out["max_below_rel"] == pytest.approx(-0.1) and out["diff"]["n"] == 4


@pytest.mark.parametrize("bounds", [("cheap",), pytest.param(("cheap", "dual"), marks=pytest.mark.slow)])
def test_every_cut_of_the_search_keeps_a_valid_lower_bound(bounds):
    """A deadline passed at a look after another (between bounds, inside a region's
    quadrants, inside a solve; the first eight, then every fifth): a region left half
    explored still counts in ``lower_bound``, which stays below the brute-force optimum,
    and the answer is one of the solved stops."""
    scen = make_scenario("small", 1, S=600.0, G=6, N_o_min=10, N_o_max=10)
    L_glob, _, values = gs.brute_force(scen, assign="ran", seed=0)
    settings = gs.GlobalSettings(bounds=bounds)
    full = gs.solve(scen, assign="ran", seed=0, settings=settings)
    looks = 1
    while True:
        deadline = PassesAfter(looks)
        cut = gs.solve(scen, assign="ran", seed=0, settings=settings, deadline=deadline)
        assert cut.lower_bound <= L_glob <= cut.L, looks
        assert cut.L == min(cut.solved.values()) and all(values[k] == v for k, v in cut.solved.items())
        if deadline.seen < looks:  # the search ended before its looks-th look: every cut was seen
            assert cut.status == full.status and cut.L == full.L
            break
        assert cut.status == "time_limit"
        looks += 1 if looks < 8 else 5
    assert looks > 20
