"""GA: operators, elitism, one model call per generation."""

import numpy as np
import pytest

from formulations.core.model import MD, links
from heuristics.assignment import encoding, ga
from formulations.core.feasibility import allowed_sites
from formulations.core.termination import Termination
from compare.testing import make_scenario


def test_tournament_returns_the_best_contestant():
    fit = np.array([5.0, 1.0, 3.0, 4.0])
    assert np.all(ga.tournament(fit, 50, 200, np.random.default_rng(0)) == 1)
    winners = ga.tournament(fit, 2000, 2, np.random.default_rng(0))
    # size 2: the worst individual only wins against itself (probability 1/16)
    assert abs(np.mean(winners == 0) - 1 / 16) < 0.02


def test_uniform_crossover_swaps_genes_between_the_children():
    a, b = np.zeros((4, 30), dtype=int), np.full((4, 30), 2)
    c1, c2 = ga.uniform_crossover(a, b, np.random.default_rng(1))
    assert np.all(c1 + c2 == 2)
    assert 0.3 < np.mean(c1 == 0) < 0.7


def test_blend_crossover_stays_in_the_widened_interval():
    rng = np.random.default_rng(2)
    a, b = rng.random((50, 10)), rng.random((50, 10))
    for child in ga.blend_crossover(a, b, 0.5, rng):
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        d = hi - lo
        assert np.all(child >= np.maximum(lo - 0.5 * d, 0) - 1e-15) and np.all(child <= np.minimum(hi + 0.5 * d, 1) + 1e-15)
    same = ga.blend_crossover(a, a, 0.5, rng)[0]
    assert np.allclose(same, a)


def test_mutation_respects_links_and_rate():
    scen = make_scenario("paper", 3)
    allowed = allowed_sites(scen, links(scen)).astype(float)
    sites = np.zeros((100, scen.n_tasks), dtype=np.int64)
    mutated = ga.mutate_sites(sites, allowed, 1.0, np.random.default_rng(0))
    assert np.all(mutated[:, allowed[:, 1] == 0] == MD)
    assert set(np.unique(mutated[:, allowed[:, 1] == 1])) == {0, 1, 2}
    assert np.array_equal(ga.mutate_sites(sites, allowed, 0.0, np.random.default_rng(0)), sites)
    u = np.full((10, 5), 0.5)
    assert np.array_equal(ga.mutate_reals(u, 0.0, 0.1, np.random.default_rng(0)), u)
    m = ga.mutate_reals(u, 1.0, 10.0, np.random.default_rng(0))
    assert np.all((m >= 0) & (m <= 1)) and not np.allclose(m, u)


def test_one_model_call_per_generation_and_evaluation_count(monkeypatch):
    calls = []
    real = encoding.scored_objective
    monkeypatch.setattr(encoding, "scored_objective", lambda *a, **k: calls.append(len(a[1].channels)) or real(*a, **k))
    scen = make_scenario("paper", 2)
    s = ga.GaSettings(termination=Termination(max_iterations=7, patience=100))
    res = ga.solve(scen, settings=s, rng=0)
    assert res.iterations == 7 and calls == [40] + [38] * 6
    assert res.n_evaluations == 40 + 6 * 38


@pytest.mark.parametrize("seed", [5, 22, 34])
def test_elitism_keeps_the_best_and_search_improves(seed):
    """The best so far never gets worse (elites survive) and the answer is strictly better
    than the first generation's best on every scenario."""
    res = ga.solve(make_scenario("paper", seed), rng=seed)
    assert np.all(np.diff(res.history) <= 0)
    assert res.objective < res.history[0]


def test_settings_are_checked():
    with pytest.raises(ValueError):
        ga.GaSettings(n_elites=40)
