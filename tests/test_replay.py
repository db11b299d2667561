"""Replaying a seeded swarm run along a range piece (heuristics.assignment.replay) and the
stop search that uses it (formulations.mission.search), against real solves at every slot."""

import dataclasses

import numpy as np
import pytest

from formulations.core.feasibility import random_decisions
from formulations.core.model import (Decision, any_task_of_md, evaluate, links, objective, site_masks,
                                     with_gains)
from formulations.core.scenario import target_md
from formulations.mission import search as stop_search, tdo
from formulations.mission.slots import SlotLinks
from heuristics.assignment import ca, pso, replay
from formulations.core.termination import Termination
from compare.testing import make_scenario
from tests.support import FAST_CA, REPLAY_CA, REPLAY_PSO

FIELDS = [f.name for f in dataclasses.fields(Decision)]


def _same_decision(a: Decision, b: Decision) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS)


def _straight(scen):
    path = np.stack([scen.uav_start, scen.mds[target_md(scen)]])
    slots = tdo.slot_positions(path, scen.params.v_max, scen.params.L)
    return slots, SlotLinks.of(scen, slots)


def _longest_piece(slot_links):
    return max(slot_links.pieces(), key=lambda p: p[1] - p[0])


# --- the model's batched evaluation ------------------------------------------------------


def test_with_gains_scores_a_population_at_many_slots_as_one_slot_at_a_time():
    scen = make_scenario("paper", 3, L=0.5)
    slots, sl = _straight(scen)
    t1, t2 = _longest_piece(sl)
    ts = np.linspace(t1, t2, 9).astype(int)
    link = links(scen, slots[t1])
    d = random_decisions(scen, link, np.random.default_rng(0), 30)
    batched = objective(scen, d, with_gains(link, sl.gain[ts][:, None, :]))
    assert batched.shape == (len(ts), 30)
    for k, t in enumerate(ts):
        one = evaluate(scen, d, link=links(scen, slots[t]))
        np.testing.assert_allclose(batched[k], one.objective, rtol=1e-13, atol=0)


@pytest.mark.parametrize("partial", [False, True])
def test_objective_is_evaluates_objective(partial):
    scen = make_scenario("small", 4)
    link = links(scen)
    rng = np.random.default_rng(1)
    d = random_decisions(scen, link, rng, 25)
    if partial:
        x = rng.random((25, scen.n_tasks, 3))
        x[..., 1:] *= link.can_offload[scen.task_md][None, :, None]
        d = dataclasses.replace(d, site=x / x.sum(-1, keepdims=True))
    assert np.array_equal(objective(scen, d, link), evaluate(scen, d, link=link).objective)


def test_site_masks_and_md_incidence_match_their_definitions():
    rng = np.random.default_rng(2)
    site = rng.integers(-1, 4, (50, 12))  # invalid sites -1 and 3 included
    d = Decision(site=site, channels=np.zeros((50, 12)), p_md=np.zeros((50, 5)), f_md=np.zeros((50, 5)),
                 p_uav=np.zeros((50, 12)), f_uav=np.zeros((50, 12)))
    x = d.fractions
    for got, want in zip(site_masks(d), ((x[..., 1] + x[..., 2]) > 0, x[..., 1] > 0, x[..., 0] > 0)):
        assert np.array_equal(got, want)
    task_md = rng.integers(0, 5, 12)
    mask = rng.random((3, 50, 12)) < 0.2
    brute = np.array([[[mask[a, b, task_md == j].any() for j in range(5)] for b in range(50)] for a in range(3)])
    assert np.array_equal(any_task_of_md(mask, task_md, 5), brute)


# --- traces ------------------------------------------------------------------------------


@pytest.mark.parametrize("module,settings", [(ca, REPLAY_CA), (pso, pso.PsoSettings()), (ca, ca.CaSettings())])
@pytest.mark.parametrize("seed", [0, 3])
def test_the_replayed_bookkeeping_finds_the_runs_answer(module, settings, seed):
    scen = make_scenario("paper", seed)
    res, trace = replay.traced(module.solve, scen, scen.uav_start, settings=settings, seed=seed, comparisons=pso.comparisons)
    assert len(trace.fitness) == res.iterations * settings.n_particles
    assert _same_decision(trace.decision, res.decision)
    assert trace.fitness[trace.best] == min(res.history)


def test_runs_that_depend_on_more_than_the_position_are_not_traced():
    scen = make_scenario("small", 1)
    for settings in (ca.CaSettings(termination=Termination(max_iterations=100, patience=5, xi_relative=1e-4)),
                     ca.CaSettings(termination=Termination(max_iterations=100, patience=5, time_limit=60.0))):
        res, trace = replay.traced(ca.solve, scen, None, settings=settings, seed=1,
                                   comparisons=pso.comparisons)
        assert trace is None and res.decision is not None


@pytest.mark.parametrize("seed", [1, 4])
def test_certified_slots_repeat_the_run_exactly(seed):
    """Oracle: CA solved for real at certified and uncertified slots of the piece."""
    scen = make_scenario("paper", seed, L=0.1)
    slots, sl = _straight(scen)
    t1, t2 = _longest_piece(sl)
    t1, t2 = max(t1, (t1 + t2) // 2 - 150), min(t2, (t1 + t2) // 2 + 150)
    r = (t1 + t2) // 2
    res, trace = replay.traced(ca.solve, scen, slots[r], settings=ca.CaSettings(), seed=seed, comparisons=pso.comparisons)
    ok = replay.certify(trace, scen, links(scen, slots[r]), sl.gain[t1:t2 + 1], center=r - t1)
    assert ok[r - t1] and ok.sum() > 10  # not vacuous
    certified = t1 + np.flatnonzero(ok)
    rng = np.random.default_rng(seed)
    for t in sorted(set(rng.choice(certified, 6).tolist()) | {int(certified[0]), int(certified[-1])}):
        real = ca.solve(scen, at=slots[t], rng=seed)
        assert _same_decision(real.decision, trace.decision), t
        S = replay.replayed_objectives(trace, scen, links(scen, slots[t]), sl.gain[[t]])[0]
        assert S == pytest.approx(real.objective, rel=1e-13)


def test_a_flipped_outcome_is_caught():
    scen = make_scenario("paper", 2, L=0.1)
    slots, sl = _straight(scen)
    t1, t2 = _longest_piece(sl)
    t2 = min(t2, t1 + 200)
    r = (t1 + t2) // 2
    res, trace = replay.traced(ca.solve, scen, slots[r], settings=REPLAY_CA, seed=2, comparisons=pso.comparisons)
    c = trace.comparisons
    gap = np.abs(trace.fitness[c.a] - trace.fitness[c.b] - c.threshold)
    k = int(np.argmax(np.where(c.a != c.b, gap, -1.0)))  # the clearest recorded comparison
    wrong = dataclasses.replace(c, outcome=c.outcome.copy())
    wrong.outcome[k] = not wrong.outcome[k]
    lying = dataclasses.replace(trace, comparisons=wrong)
    ok = replay.certify(lying, scen, links(scen, slots[r]), sl.gain[t1:t2 + 1], center=r - t1)
    assert not ok.any()


# --- the stop search ---------------------------------------------------------------------


def _search_and_scan(scen, module, settings, seed, tdo_settings):
    slots, sl = _straight(scen)
    solve_at = tdo.slot_solver(module.__name__.rsplit(".", 1)[-1], scen, settings=settings, seed=seed)
    fast = stop_search.search(scen, slots, solve_at, settings=tdo_settings, slot_links=sl)
    return fast, tdo.scan(scen, slots, solve_at)


@pytest.mark.parametrize("module,settings,seed", [
    (ca, REPLAY_CA, 6), (pso, REPLAY_PSO, 6),
    pytest.param(ca, REPLAY_CA, 0, marks=pytest.mark.slow)])
def test_search_with_replay_equals_the_scan_at_fine_slots(module, settings, seed):
    scen = make_scenario("small", seed, L=0.4, M=0.0005)
    fast, brute = _search_and_scan(scen, module, settings, seed, tdo.TdoSettings())
    assert (fast.t_stop, fast.L, fast.S) == (brute.t_stop, brute.L, brute.S)
    assert (fast.L_start, fast.L_end) == (brute.L_start, brute.L_end)
    assert fast.n_replayed > 0 and fast.n_solves < brute.n_solves
    assert _same_decision(fast.result.decision, brute.result.decision)


@pytest.mark.parametrize("link_model,md_layout,flight_model", [
    ("nlos", "clustered", "paper"), ("distance", "clustered", "paper"),
    pytest.param("blocked", "uniform", "paper", marks=pytest.mark.slow),
    pytest.param("nlos", "uniform", "rotary", marks=pytest.mark.slow)])
def test_search_equals_the_scan_in_every_regime(link_model, md_layout, flight_model):
    """Under ``nlos`` a run may be certified across line-of-sight changes (same
    ``can_offload``): the search still gives the scan's stop, float for float."""
    M = 0.0005 if flight_model == "paper" else None
    overrides = dict(L=0.4, link_model=link_model, md_layout=md_layout, flight_model=flight_model)
    scen = make_scenario("small", 6, **overrides, **({"M": M} if M else {}))
    fast, brute = _search_and_scan(scen, ca, FAST_CA, 6, tdo.TdoSettings())
    assert (fast.t_stop, fast.L, fast.S, fast.L_start, fast.L_end) == (brute.t_stop, brute.L, brute.S, brute.L_start, brute.L_end)
    assert fast.n_solves < brute.n_solves


def test_parallel_search_is_exact_and_deterministic():
    scen = make_scenario("small", 6, L=0.4, M=0.0005)
    slots, sl = _straight(scen)
    solve_at = tdo.slot_solver("ca", scen, settings=REPLAY_CA, seed=6)
    runs = [stop_search.search(scen, slots, solve_at, settings=tdo.TdoSettings(jobs=j), slot_links=sl)
            for j in (2, 2, 1)]
    untimed = [{k: v for k, v in r.to_json().items() if k != "search_time_s"} for r in runs]
    assert untimed[0] == untimed[1]
    assert (runs[0].t_stop, runs[0].L) == (runs[2].t_stop, runs[2].L)
    brute = tdo.scan(scen, slots, solve_at)
    assert (runs[0].t_stop, runs[0].L) == (brute.t_stop, brute.L)


@pytest.mark.slow
def test_search_without_a_replayable_run_still_equals_the_scan():
    scen = make_scenario("small", 2, L=1.0, M=0.0005)
    settings = ca.CaSettings(termination=Termination(max_iterations=12, patience=5, xi_relative=1e-4))
    fast, brute = _search_and_scan(scen, ca, settings, 3, tdo.TdoSettings())
    assert (fast.t_stop, fast.L) == (brute.t_stop, brute.L) and fast.n_replayed == 0


def test_jobs_must_be_positive():
    with pytest.raises(ValueError, match="jobs"):
        tdo.TdoSettings(jobs=0)


# --- the decode memo ---------------------------------------------------------------------


def _run_fields(res):
    return (res.objective, res.iterations, res.history, res.n_evaluations, res.info["stop_reason"])


@pytest.mark.parametrize("module,settings", [(ca, REPLAY_CA), (pso, REPLAY_PSO)])
def test_runs_sharing_a_decode_memo_are_the_runs_without_it(module, settings):
    """Runs at the slots of a piece, in any order, through one memo (and through a memo too
    small to keep more than a few populations) return exactly what plain runs return; the
    memo is hit, what it holds cannot be written, and a result's arrays are its own."""
    from heuristics.assignment.encoding import DecodeMemo

    scen = make_scenario("small", 6, L=0.4)
    slots, sl = _straight(scen)
    t1, t2 = _longest_piece(sl)
    ts = [t1, t2, (t1 + t2) // 2, t1 + 1, (t1 + t2) // 2]
    plain = [module.solve(scen, at=slots[t], settings=settings, rng=6) for t in ts]
    big = DecodeMemo()
    for memo in (big, DecodeMemo(max_bytes=3 * 10**4)):
        shared = [module.solve(scen, at=slots[t], settings=settings, rng=6, memo=memo) for t in ts]
        for a, b in zip(plain, shared):
            assert _same_decision(a.decision, b.decision) and _run_fields(a) == _run_fields(b)
        assert memo.n_bytes <= memo.max_bytes or len(memo) == 1
    assert big.hits > 0 and len(big) > 1
    entry = next(iter(big._entries.values()))[0]
    with pytest.raises(ValueError):
        entry.channels[0, 0] = 1.0
    owned = module.solve(scen, at=slots[ts[0]], settings=settings, rng=6, memo=big).decision
    owned.channels[0] = 1.0  # a result owns its arrays: writing them leaves the memo intact
    assert _same_decision(module.solve(scen, at=slots[ts[0]], settings=settings, rng=6, memo=big).decision,
                          plain[0].decision)


def test_a_memo_hit_moves_the_generator_as_decoding_does():
    from functools import partial

    from heuristics.assignment.encoding import DecodeMemo, Problem, random_channels

    scen = make_scenario("paper", 1)
    link = links(scen)
    x = np.random.default_rng(3).random((40, scen.n_tasks + 2 * scen.K + 2 * scen.n_tasks))
    x[:, :scen.n_tasks] = 0.5  # every task on the UAV: the repair draws to move the excess to the DC
    sites = pso.sites_from_positions(x[:, :scen.n_tasks], False)
    memo = DecodeMemo()
    outs = []
    for use in (None, memo, memo):
        gen = np.random.default_rng(11)
        problem = Problem(scen, link, random_channels(scen, gen), gen, partial(ca.gamma_channels), use)
        outs.append((problem.decisions(sites, x[:, scen.n_tasks:]), gen.random(3)))
    assert memo.hits == 1 and memo.misses == 1
    for d, after in outs[1:]:
        assert _same_decision(d, outs[0][0]) and np.array_equal(after, outs[0][1])
