"""Example 2: a user's own pytest file checking the greedy heuristic with uavfog's helpers.

    python -m pytest examples/greedy/test_greedy.py

``compare.testing`` judges a method by the model and the certified lower bound, never by
what the method reports; ``compare.testing.fixtures`` gives seeded scenarios for the
``small`` and ``paper`` presets under each link model.
"""

import uavfog_greedy as greedy

from compare.testing import (
    assert_feasible,
    assert_objective_reevaluated,
    assert_same_seed_same_answer,
    assert_within_bound,
    make_scenario,
)
from compare.testing.fixtures import *  # pytest fixtures: link_model, small_scenario, paper_scenario


def test_feasible_and_exactly_evaluated_on_small_batches(small_scenario):
    result = greedy.solve(small_scenario, rng=small_scenario.seed)
    assert_feasible(small_scenario, result)
    assert_objective_reevaluated(small_scenario, result)


def test_feasible_on_paper_batches(paper_scenario):
    assert_feasible(paper_scenario, greedy.solve(paper_scenario, rng=0))


def test_feasible_away_from_the_start():
    scen = make_scenario("paper", seed=4, link_model="blocked")
    at = scen.mds[0]
    assert_feasible(scen, greedy.solve(scen, at=at, rng=4), at=at)


def test_same_seed_same_answer():
    assert_same_seed_same_answer(greedy, make_scenario("paper", seed=2), seed=2)


def test_within_15_percent_of_the_certified_bound():
    """On these seeds greedy's worst gap is 12 % (measured; a regression makes this fail)."""
    report = assert_within_bound(greedy, seeds=range(6), pct=15, preset="small")
    print(report.table())


def test_within_15_percent_on_paper_batches_under_every_link_model(link_model):
    assert_within_bound(greedy, seeds=range(3), pct=15, preset="paper", link_model=link_model, bound="relax")
