"""TDO (formulations.mission.tdo): slot geometry, valid interval bounds, and the exact fast search
against the paper's every-slot scan (Algorithm 3)."""

import math

import numpy as np
import pytest

from formulations.assignment import exact
from formulations.core import flight
from formulations.core.deadline import Deadline, Expired, OutOfTime
from formulations.core.model import links
from formulations.core.result import SolveResult
from heuristics.assignment import ca, ran
from formulations.mission import run as mission, tdo
from formulations.mission.request import MissionSpec, resolve_mission
from compare.testing import make_scenario
from tests.support import FAST_CA, PassesAfter

CHEAP = tdo.TdoSettings(bounds=("cheap",))


def _slots(scen, planner):
    flight = mission.flight_path(resolve_mission(scen, MissionSpec(planner=planner, assign="ca", stop="end"), seed=0))
    return tdo.slot_positions(flight.path, scen.params.v_max, scen.params.L)


# --- slots -----------------------------------------------------------------------------


def test_slot_positions_walk_the_polyline_at_v_max():
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.0], [3.0, 4.5]])  # a zero-length leg too
    q = tdo.slot_positions(path, v_max=2.0, L=0.5)  # 1 m per slot, length 7.5 m
    assert len(q) - 1 == math.ceil(7.5)
    np.testing.assert_allclose(q[0], path[0])
    np.testing.assert_allclose(q[-1], path[-1])
    np.testing.assert_allclose(q[3], [3.0, 0.0])
    np.testing.assert_allclose(q[5], [3.0, 2.0])
    # arc length between slots is one step except the last (partial) one
    arc = np.abs(q[1:, 0] - q[:-1, 0]) + np.abs(q[1:, 1] - q[:-1, 1])  # axis-parallel legs
    np.testing.assert_allclose(arc[:-1], 1.0)
    assert 0 < arc[-1] <= 1.0


def test_single_point_path_has_one_slot():
    q = tdo.slot_positions(np.array([[5.0, 5.0]]), v_max=10.0, L=0.1)
    assert q.shape == (1, 2)


# --- bounds ----------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_interval_bounds_are_below_every_slot_optimum(seed):
    scen = make_scenario("small", seed, L=40.0)
    slots = _slots(scen, "straight")
    sl = tdo.SlotLinks.of(scen, slots)
    settings = tdo.TdoSettings(bounds=("cheap", "dual", "relax"))
    bounder = tdo.Bounder(scen, sl, kinds=settings.bounds)
    T = len(slots) - 1
    for t1, t2 in [(0, T), (T // 3, T), (T // 2, T // 2)]:
        values = {k: bounder(k, t1, t2) for k in settings.bounds}
        for t in range(t1, t2 + 1):
            res = exact.solve(scen, at=slots[t])
            assert res.lower_bound is not None
            for kind, b in values.items():
                assert b <= res.lower_bound + 1e-9 * abs(res.lower_bound), (kind, t1, t2, t)
            # and below any feasible decision's objective (RAN with many seeds)
            for r in range(3):
                assert values["cheap"] <= ran.solve(scen, at=slots[t], rng=r).objective


def test_optimistic_links_dominate_each_slot():
    scen = make_scenario("small", 4, link_model="nlos")
    slots = _slots(scen, "straight")
    sl = tdo.SlotLinks.of(scen, slots)
    opt = sl.optimistic(10, 60)
    for t in range(10, 61):
        lk = links(scen, slots[t])
        assert np.all(opt.gain >= lk.gain)
        assert np.all(opt.can_offload | ~lk.can_offload)


def test_pieces_cut_the_path_where_an_md_enters_or_leaves_range():
    scen = make_scenario("paper", 3, L=20.0)
    slots = _slots(scen, "straight")
    sl = tdo.SlotLinks.of(scen, slots)
    pieces = sl.pieces()
    assert pieces[0][0] == 0 and pieces[-1][1] == len(slots) - 1
    assert all(b[0] == a[1] + 1 for a, b in zip(pieces, pieces[1:]))  # a partition, in order
    in_range = np.hypot(*(scen.mds[None] - slots[:, None]).transpose(2, 0, 1)) <= scen.params.R_comm * (1 + 1e-9)
    for t1, t2 in pieces:  # constant inside, different across a cut (brute force on the distances)
        assert np.all(in_range[t1:t2 + 1] == in_range[t1])
    assert all(np.any(in_range[b[0]] != in_range[a[1]]) for a, b in zip(pieces, pieces[1:]))
    assert len(pieces) > 1


# --- fast search == scan ----------------------------------------------------------------


def _both(scen, slots, solve_at, settings=None):
    fast = tdo.search(scen, slots, solve_at, settings=settings)
    brute = tdo.scan(scen, slots, solve_at)
    return fast, brute


def _check_same(fast, brute):
    assert fast.t_stop == brute.t_stop
    assert fast.L == pytest.approx(brute.L, rel=1e-9)
    assert fast.L == brute.L  # the same float: the same deterministic solve
    L_all = brute.solved
    assert fast.L <= L_all[0] and fast.L <= L_all[brute.T_end]
    assert (fast.L_start, fast.L_end) == (L_all[0], L_all[brute.T_end]) == (brute.L_start, brute.L_end)
    assert fast.n_solves <= brute.n_solves


@pytest.mark.parametrize("planner", ["straight", "exact"])
@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow), pytest.param(2, marks=pytest.mark.slow)])
def test_fast_search_equals_scan_ran(seed, planner):
    scen = make_scenario("small", seed, L=1.0)
    slots = _slots(scen, planner)
    solve_at = tdo.slot_solver("ran", scen, seed=seed)
    for bounds in (("cheap",), ("cheap", "dual")):
        fast, brute = _both(scen, slots, solve_at, tdo.TdoSettings(bounds=bounds))
        _check_same(fast, brute)


@pytest.mark.parametrize("planner", ["straight", "exact"])
@pytest.mark.parametrize("seed", [0, 5, 7])
def test_fast_search_equals_scan_ca(seed, planner):
    scen = make_scenario("small", seed, L=2.0, M=0.0005)
    slots = _slots(scen, planner)
    solve_at = tdo.slot_solver("ca", scen, settings=FAST_CA, seed=11)
    fast, brute = _both(scen, slots, solve_at)
    _check_same(fast, brute)


def _search_and_scan_ran(seed, M):
    scen = make_scenario("paper", seed, L=25.0, M=M)  # 250 m slots (eps t E_u per metre as at 1 m)
    slots = _slots(scen, "straight")
    return _both(scen, slots, tdo.slot_solver("ran", scen, seed=seed))


@pytest.mark.parametrize("M", [0.0, 2e-5, 3e-4, 3e-3])
@pytest.mark.parametrize("seed", [1, 4])
def test_fast_search_equals_scan_across_M(seed, M):
    """Small M makes the stop interior (S* is a staircase along the path); the search must
    still return the scan's t* and L. RAN is cheap, so every slot can be scanned."""
    _check_same(*_search_and_scan_ran(seed, M))


def test_interior_stops_occur_at_small_M():
    stops = [_search_and_scan_ran(seed, 2e-5)[1] for seed in (1, 4)]
    assert any(0 < b.t_stop < b.T_end for b in stops), [(b.t_stop, b.T_end) for b in stops]


def _fake(slots, values):
    """An 'assignment method' returning fixed objectives per slot index (all above S*)."""
    def solve_at(q):
        t = int(np.flatnonzero(np.all(slots == q, axis=1))[0])
        return SolveResult(method="fake", status="feasible", objective=float(values[t]))

    return solve_at


@pytest.mark.parametrize("plateau", [(0, 0), (17, 17), (30, 45), (80, 80)])
def test_ties_go_to_the_first_index(plateau):
    """With M = 0 the flight is free; objectives tie on a plateau: argmin must be its first slot."""
    scen = make_scenario("small", 2, L=1.5, M=0.0)
    slots = tdo.slot_positions(np.stack([scen.uav_start, scen.mds[0]]), scen.params.v_max, scen.params.L)
    n = len(slots)
    top = 1e6  # far above any S* of a small batch
    values = np.full(n, top + 1.0)
    a, b = plateau
    a, b = min(a, n - 1), min(b, n - 1)
    values[a:b + 1] = top
    solve_at = _fake(slots, values)
    fast, brute = _both(scen, slots, solve_at, CHEAP)
    assert brute.t_stop == a
    _check_same(fast, brute)


def test_constant_objective_and_free_flight_stops_at_zero():
    scen = make_scenario("small", 1, L=3.0, M=0.0)
    slots = _slots(scen, "straight")
    solve_at = _fake(slots, np.full(len(slots), 1e6))
    fast, brute = _both(scen, slots, solve_at, CHEAP)
    assert fast.t_stop == brute.t_stop == 0


def test_without_tdo_the_uav_stops_at_the_end():
    scen = make_scenario("small", 3, L=5.0)
    res = tdo.solve(scen, assign="ca", assign_settings=FAST_CA, stop="end", seed=1)
    assert res.t_stop == res.T_end and res.n_solves == 2  # the end, and the start for L_start
    assert res.L == res.L_end and res.stop_fraction == 1.0
    np.testing.assert_allclose(res.stop, scen.mds[np.argmax(np.bincount(scen.task_md, scen.c, scen.K))])


def test_solve_is_reproducible_and_consistent():
    scen = make_scenario("small", 6, L=2.0)
    a = tdo.solve(scen, assign="ca", assign_settings=FAST_CA, seed=5)
    b = tdo.solve(scen, assign="ca", assign_settings=FAST_CA, seed=5)
    assert (a.t_stop, a.L) == (b.t_stop, b.L)
    assert a.L == a.S + a.flight_energy
    assert a.flight_energy == flight.flight_energy(scen.params, a.t_stop)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(4))
def test_fast_search_equals_scan_paper(seed):
    scen = make_scenario("paper", seed, L=2.0)
    slots = _slots(scen, "straight")
    solve_at = tdo.slot_solver("ca", scen, settings=FAST_CA, seed=seed)
    fast, brute = _both(scen, slots, solve_at)
    _check_same(fast, brute)


# --- time limit -------------------------------------------------------------------------


def test_every_interval_bound_looks_at_the_deadline():
    """The pieces' first bounds looked at no deadline (1,015 cheap bounds ran past a 10 s
    limit at K = 5,000): a deadline passed at the third look cuts them."""
    scen = make_scenario("paper", 3, L=20.0)
    slots = _slots(scen, "straight")
    sl = tdo.SlotLinks.of(scen, slots)
    assert len(sl.pieces()) > 3
    cut = tdo.search(scen, slots, tdo.slot_solver("ran", scen, seed=0), settings=CHEAP, slot_links=sl,
                     deadline=PassesAfter(3))
    assert cut.status == "time_limit" and not cut.finished and cut.n_bounds["cheap"] == 2
    assert set(cut.solved) == {0} and cut.L == cut.solved[0]


def test_a_slot_solve_whose_set_up_cannot_fit_the_time_left_is_out_of_time():
    """``best`` refuses a set-up the time left cannot hold: for the search that is the
    deadline (``Expired``: it answers what it has); with nothing solved yet, the mission has
    no answer, one ``OutOfTime`` saying so (it was the method's refusal of a 0.001 s limit)."""
    scen = make_scenario("paper", 1, K=1000)
    assert scen.n_tasks > 256  # a batch whose set-up is timed on a sample
    solver = tdo.slot_solver("best", scen, seed=0, deadline=Deadline(1e-3))
    with pytest.raises(Expired):
        solver(scen.uav_start)
    with pytest.raises(OutOfTime, match="^--time-limit: the mission has no answer: its time ran out before one best solve"):
        solver.last(scen.uav_start)
