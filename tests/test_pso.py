"""PSO (Algorithm 1): update rules, decoding, termination, one model call per iteration."""

import dataclasses

import numpy as np
import pytest

from formulations.core.model import DC, MD, UAV, links
from heuristics.assignment import encoding, pso
from formulations.core.termination import Termination
from compare.testing import make_scenario


def test_defaults_are_the_papers():
    s = pso.PsoSettings()
    assert (s.inertia, s.c1, s.c2, s.n_particles) == (0.65, 2.0, 2.0, 40)
    assert (s.termination.xi, s.termination.max_iterations) == (0.01, 100)


def test_velocity_is_the_inertia_weight_rule():
    rng = np.random.default_rng(0)
    v, x, pb, gb = (rng.uniform(-1, 1, (5, 7)) for _ in range(4))
    g = np.random.default_rng(1)
    r1, r2 = g.random((5, 7)), g.random((5, 7))
    want = 0.65 * v + 2.0 * r1 * (pb - x) + 2.0 * r2 * (gb - x)
    got = pso.velocity(v, x, pb, gb, np.random.default_rng(1), inertia=0.65, c1=2.0, c2=2.0, v_max=np.inf)
    assert np.array_equal(got, want)  # the same floats as the rule in numpy
    clamped = pso.velocity(v, x, pb, gb, np.random.default_rng(1), inertia=0.65, c1=2.0, c2=2.0, v_max=0.1)
    assert np.array_equal(clamped, np.clip(want, -0.1, 0.1))
    one_leader = pso.velocity(v, x, pb, gb[2], np.random.default_rng(1), inertia=0.65, c1=2.0, c2=2.0, v_max=np.inf)
    assert np.array_equal(one_leader, 0.65 * v + 2.0 * r1 * (pb - x) + 2.0 * r2 * (gb[2] - x))


def test_move_stays_in_the_cube_and_stops_at_walls():
    x = np.array([[0.5, 0.95, 0.05]])
    v = np.array([[0.2, 0.2, -0.2]])
    y, w = pso.move(x, v)
    assert np.allclose(y, [[0.7, 1.0, 0.0]])
    assert np.allclose(w, [[0.2, 0.0, 0.0]])


def test_personal_best_replaces_only_on_strict_improvement():
    x = np.array([[1.0], [2.0], [3.0]])
    pb = np.zeros((3, 1))
    pb_fit = np.array([5.0, 5.0, 5.0])
    new_pb, new_fit, better = pso.personal_best(x, np.array([4.0, 5.0, 6.0]), pb, pb_fit)
    assert better.tolist() == [True, False, False]
    assert new_pb[:, 0].tolist() == [1.0, 0.0, 0.0] and new_fit.tolist() == [4.0, 5.0, 5.0]


def test_sites_from_positions():
    pos = np.array([[0.0, 0.33, 1 / 3, 0.66, 2 / 3 + 1e-12, 1.0]])
    assert pso.sites_from_positions(pos, False).tolist() == [[MD, MD, UAV, UAV, DC, DC]]
    frac = pso.sites_from_positions(np.array([[1.0, 1.0, 2.0, 0.0, 0.0, 0.0]]), True)
    assert np.allclose(frac, [[[0.25, 0.25, 0.5], [1.0, 0.0, 0.0]]])


def test_one_model_call_per_iteration(monkeypatch):
    calls = []
    real = encoding.scored_objective
    monkeypatch.setattr(encoding, "scored_objective", lambda *a, **k: calls.append(a[1].channels.shape) or real(*a, **k))
    scen = make_scenario("paper", 2)
    res = pso.solve(scen, settings=pso.PsoSettings(termination=Termination(max_iterations=9, patience=100)), rng=0)
    assert res.iterations == 9 and len(calls) == 9
    assert all(shape == (40, scen.n_tasks) for shape in calls)
    assert res.n_evaluations == 9 * 40


def test_converged_stop_follows_the_xi_rule():
    scen = make_scenario("paper", 4)
    res = pso.solve(scen, rng=2)
    h, patience = np.array(res.history), pso.PsoSettings().termination.patience
    assert res.info["stop_reason"] == "converged" and len(h) < pso.PsoSettings().termination.max_iterations
    assert np.all(-np.diff(h)[-patience:] < 0.01)
    # it did not stop earlier: before the last iteration some window had an improvement >= xi
    for n in range(patience + 1, len(h)):
        assert np.any(-np.diff(h[: n])[-patience:] >= 0.01)


def test_more_iterations_never_worse_same_seed():
    """Same seed, longer run: the draws of the first iterations are identical, so the
    history of the short run is a prefix of the long one's."""
    scen = make_scenario("paper", 8)
    short = pso.solve(scen, settings=pso.PsoSettings(termination=Termination(max_iterations=10, patience=100)), rng=5)
    long = pso.solve(scen, settings=pso.PsoSettings(termination=Termination(max_iterations=40, patience=100)), rng=5)
    assert long.history[:10] == short.history
    assert long.objective <= short.objective


@pytest.mark.parametrize("seed", [9, 21, 33])
def test_searching_beats_its_own_initial_swarm(seed):
    """The swarm's answer is strictly better than the best of its first iteration on every
    scenario (a swarm that never moved would return that first best)."""
    res = pso.solve(make_scenario("paper", seed), rng=seed)
    assert res.objective < res.history[0]


@pytest.mark.parametrize("preset", ["paper", "small"])
def test_forbidden_sites_are_never_chosen(preset):
    scen = make_scenario(preset, 11)
    res = pso.solve(scen, rng=1)
    can = links(scen).can_offload[scen.task_md]
    assert np.all(res.decision.site[~can] == MD)


def test_relative_xi_scales_the_stall_threshold_with_the_objective():
    # improvements of 0.5 per iteration on an objective near 1000: absolute xi = 0.01 goes on,
    # a relative xi of 1e-3 (threshold about 1.0) counts them as stalled; near 10 the same
    # relative xi (threshold 0.01) goes on as well.
    big = [1000.0 - 0.5 * k for k in range(7)]
    small = [10.0 - 0.5 * k for k in range(7)]
    paper = pso.PsoSettings().termination
    assert paper.xi_relative is None  # the paper's absolute xi stays the default
    relative = dataclasses.replace(paper, xi_relative=1e-3)
    assert not paper.converged(big)
    assert relative.converged(big)
    assert not relative.converged(small)
    assert not Termination(xi_relative=1e-3).converged(big)  # without a patience there is no convergence test
    with pytest.raises(ValueError):
        Termination(xi_relative=-1.0)


def test_relative_xi_reaches_the_solver():
    scen = make_scenario("small", 3)
    loose = pso.solve(scen, settings=pso.PsoSettings(termination=Termination(max_iterations=100, xi_relative=1.0, patience=1)), rng=2)
    # every improvement of a positive S is below 1.0 * S: the run stops after the first update
    assert loose.info["stop_reason"] == "converged" and loose.iterations == 2
