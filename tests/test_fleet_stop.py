"""The certified global placement of a fleet (formulations.mission.fleet_stop, docs/model.md
section 13): the branch and bound over products of cell regions against a brute-force scan
of every U-tuple of candidates, written here (its own Dijkstra per UAV, its own solves)."""

import itertools
import math
import time
from dataclasses import replace

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations import registry
from formulations.core.model import evaluate
from formulations.core.scenario import preset_params
from formulations.core.termination import with_time_limit
from formulations.mission import fleet_stop as fs
from formulations.mission import global_stop as gs
from formulations.core.flight import slot_energy
from tests.support import FAST_CA, check_iteration_budgets, reference_lengths

#: Coarse cities: 3 x 3 and 4 x 4 cells of 100 m, two obstacles, flight ten times cheaper
#: than the ``small`` preset's (so the best placement leaves the starts).
COARSE3 = {"S": 300.0, "G": 3, "N_o_min": 2, "N_o_max": 2, "M": preset_params("small").M / 10}
COARSE4 = {"S": 400.0, "G": 4, "N_o_min": 2, "N_o_max": 2, "M": preset_params("small").M / 10}
#: Flight almost free: the placement is wherever CA's S is lowest, and CA's answers are close
#: enough to the bounds for the search to prune (so a bound above S* would show).
FREE_FLIGHT = {"M": preset_params("small").M / 1000}
CHEAP = gs.GlobalSettings(bounds=("cheap",))


def candidates(scen, u):
    """UAV u's candidates by the reference field: ``[(index, q, T)]``, the start first."""
    p, a, H = scen.params, scen.grid.cell, scen.grid.height
    q0 = np.asarray(scen.uav_starts[u], dtype=float)
    lengths = reference_lengths(scen, q0)
    out = [(-1, q0, 0)]
    for x, y in zip(*np.nonzero(np.isfinite(lengths))):
        T = math.ceil(lengths[x, y] / (p.v_max * p.L) - 1e-9)
        out.append((int(x) * H + int(y), (np.array([x, y]) + 0.5) * a, T))
    return out


def scan(scen, assign, settings=None, *, canonical=False):
    """Every U-tuple of candidates (only the sorted ones with ``canonical``, for UAVs that
    share one start): ``(least (L, indices), {indices: L})``; S is the method's answer at the
    tuple (seed 0) re-evaluated by the model, +inf if infeasible."""
    module = registry.load("assignment", assign)
    E = scen.params.eps * slot_energy(scen.params)
    values = {}
    for combo in itertools.product(*(candidates(scen, u) for u in range(scen.n_uav))):
        index = tuple(c[0] for c in combo)
        if canonical and list(index) != sorted(index):
            continue
        q = np.stack([c[1] for c in combo])
        res = module.solve(scen, at=q, settings=settings, rng=0)
        ev = evaluate(scen, res.decision, at=q)
        S = float(ev.objective) if bool(ev.feasible) else math.inf
        values[index] = S + E * sum(c[2] for c in combo)
    best = min((v, k) for k, v in values.items())
    return best, values


def check_against_scan(scen, assign, settings=None, search=None, *, canonical=False, scanned=None):
    """The search equals the scan (``scanned``: one already made, else ``scan``)."""
    res = fs.solve(scen, assign=assign, assign_settings=settings, settings=search, seed=0)
    (L, index), values = scanned or scan(scen, assign, settings, canonical=canonical)
    assert res.L == pytest.approx(L, rel=1e-12, abs=1e-12)
    H = scen.grid.height
    got = tuple(-1 if c is None else c[0] * H + c[1] for c in res.stop_cells)
    assert values[got] == pytest.approx(L, rel=1e-12)  # the chosen tuple is a least one
    assert res.n_tuples == math.prod(len(candidates(scen, u)) for u in range(scen.n_uav))
    assert res.lower_bound <= res.L * (1 + 1e-9)
    for k, v in res.solved.items():  # every solve of the search is the scan's value there
        assert v == pytest.approx(values[k], rel=1e-12)
    return res, values


def test_u2_equals_brute_force_over_every_pair_of_cells():
    scen = make_scenario("small", 1, **{**COARSE4, **FREE_FLIGHT}, n_uav=2)
    scanned = scan(scen, "ca", FAST_CA)
    for search in (CHEAP, None):  # the cheap bound alone, then with the dual
        res, values = check_against_scan(scen, "ca", FAST_CA, search, scanned=scanned)
        assert len(values) == res.n_tuples > 100
        assert res.n_solves < res.n_tuples / 2  # the bounds prune


def test_u3_equals_brute_force_over_every_triple_of_cells():
    scen = make_scenario("small", 0, **{**COARSE3, **FREE_FLIGHT}, n_uav=3)
    res, values = check_against_scan(scen, "ca", FAST_CA)
    assert len(values) == res.n_tuples > 200
    assert res.n_solves < res.n_tuples / 2


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("U", [2, 3])
def test_more_seeds_equal_brute_force(seed, U):
    scen = make_scenario("small", seed, **{**(COARSE4 if U == 2 else COARSE3), **FREE_FLIGHT}, n_uav=U)
    check_against_scan(scen, "ca", FAST_CA)


@pytest.mark.slow
def test_a_heuristic_that_never_prunes_equals_brute_force():
    scen = make_scenario("small", 1, **COARSE3, n_uav=3)
    check_against_scan(scen, "ran", search=CHEAP)


def test_the_search_leaves_the_starts_when_flying_pays():
    scen = make_scenario("small", 3, **COARSE4, n_uav=2, K=3)
    res, values = check_against_scan(scen, "ran", search=CHEAP)
    assert any(c is not None for c in res.stop_cells)
    assert res.L < values[(-1, -1)]


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_u2_with_best_equals_brute_force_and_is_certified(seed):
    scen = make_scenario("small", seed, **COARSE3, n_uav=2, K=3)
    res, values = check_against_scan(scen, "best")
    assert res.status == "optimal"
    assert res.lower_bound <= min(values.values()) * (1 + 1e-9)
    assert res.n_solves < res.n_tuples


def shared_start(scen):
    """The scenario with every UAV at the first one's start (one class of symmetric UAVs)."""
    return replace(scen, uav_starts=np.repeat(scen.uav_starts[:1], scen.n_uav, axis=0))


@pytest.mark.parametrize("U", [2, 3])
def test_symmetric_uavs_search_only_sorted_tuples(U):
    scen = shared_start(make_scenario("small", 2, **{**COARSE3, **FREE_FLIGHT}, n_uav=U))
    res, values = check_against_scan(scen, "ca", FAST_CA, canonical=True)
    m = len(candidates(scen, 0))
    assert len(values) == math.comb(m + U - 1, U)
    assert all(list(k) == sorted(k) for k in res.solved)
    assert res.n_solves <= math.comb(m + U - 1, U) < m ** U


@pytest.mark.slow
def test_symmetric_uavs_keep_a_valid_bound_over_every_tuple():
    # the bound holds for the tuples the symmetry leaves out: below every tuple's L with best
    scen = shared_start(make_scenario("small", 1, **COARSE3, n_uav=2, K=2))
    res = fs.solve(scen, seed=0)
    _, values = scan(scen, "best")
    assert res.lower_bound <= min(values.values()) * (1 + 1e-9)
    assert res.L <= min(values.values()) * (1 + 1e-3)


@pytest.mark.parametrize("seed", [0, 4])
def test_one_uav_is_the_global_stop(seed):
    scen = make_scenario("small", seed, **COARSE4, K=3)
    one = gs.solve(scen, assign="ran", settings=CHEAP, seed=0)
    fleet = fs.solve(scen, assign="ran", settings=CHEAP, seed=0)
    assert fleet.L == one.L
    assert fleet.stop_cells == [None if one.stop_cell is None else list(one.stop_cell)]
    np.testing.assert_array_equal(fleet.at[0], one.stop)


def test_same_seed_same_placement():
    scen = make_scenario("small", 5, **COARSE4, n_uav=2)
    a, b = (fs.solve(scen, assign="ran", settings=CHEAP, seed=7) for _ in range(2))
    assert (a.L, a.stop_cells, a.n_solves, a.lower_bound) == (b.L, b.stop_cells, b.n_solves, b.lower_bound)


def test_stops_and_paths_are_the_flight_fields():
    scen = make_scenario("small", 3, **COARSE4, n_uav=2, K=3)
    res = fs.solve(scen, assign="ran", settings=CHEAP, seed=0)
    for u, (stop, path) in enumerate(zip(res.stops, res.paths)):
        np.testing.assert_array_equal(path[0], scen.uav_starts[u])
        np.testing.assert_allclose(path[-1], stop["position"])
        if stop["cell"] is not None:
            length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
            assert length == pytest.approx(reference_lengths(scen, scen.uav_starts[u])[tuple(stop["cell"])])
    E = scen.params.eps * slot_energy(scen.params)
    assert res.L == pytest.approx(res.S + E * sum(s["slots"] for s in res.stops), rel=1e-12)


def test_an_iteration_budget_cuts_the_search_by_its_work_with_a_valid_bound():
    """``termination.max_iterations`` (products explored) at budgets below the full run's
    (``check_iteration_budgets``)."""
    scen = make_scenario("small", 3, **COARSE4, n_uav=2, K=3)
    (L_glob, _), values = scan(scen, "ran")
    full = fs.solve(scen, assign="ran", settings=CHEAP, seed=0)
    assert full.n_iterations > 20

    def cut(k):
        return fs.solve(scen, assign="ran", settings=replace(CHEAP, termination=replace(CHEAP.termination, max_iterations=k)),
                        seed=0)

    check_iteration_budgets(cut, full, sorted({1, 2, 5, full.n_iterations // 4, full.n_iterations // 2, full.n_iterations - 1}),
                            L_glob, values)


def test_time_limit_cuts_the_search_with_a_valid_bound():
    scen = make_scenario("paper", 11, n_uav=2)
    t = time.perf_counter()
    res = fs.solve(scen, settings=with_time_limit(gs.GlobalSettings(), 2.0), seed=0)
    assert time.perf_counter() - t <= 2.0 + 1.0
    assert res.status == "time_limit" and res.message
    assert res.lower_bound <= res.L
