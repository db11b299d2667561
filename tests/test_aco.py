"""ACO (Algorithm 2): valid grid paths, never below the exact optimum, reproducible seeds."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.paths import exact as pe
from formulations.core.errors import InfeasibleError, InputError
from formulations.core.grid import Grid, load_movingai
from formulations.core.termination import Termination
from heuristics.paths import aco
from tests.support import MOVINGAI, assert_grid_path, assert_scored, connected_pair, paper_grid

FAST = aco.AcoSettings(termination=Termination(max_iterations=25))


def test_defaults_are_the_papers_parameters():
    s = aco.AcoSettings()
    assert (s.rho, s.ph0, s.heuristic_weight, s.termination.max_iterations) == (0.25, 3.8, 2.5, 200)


def test_exact_r_is_a_lower_bound_on_aco_paths_of_paper_grids():
    rng = np.random.default_rng(31)
    for k in range(3):
        grid = paper_grid(rng)
        start, goal = connected_pair(rng, grid)
        res = aco.plan(grid, start, goal, settings=FAST, rng=k)
        assert res.status == "feasible" and res.iterations == 25 and len(res.history) == 25
        assert_grid_path(grid, res.path, start, goal)
        assert_scored(res, grid)
        assert pe.plan(grid, start, goal).R <= res.R + 1e-9
        assert np.all(np.diff(res.history) <= 0) and res.history[-1] == pytest.approx(res.R)
        cells = np.round(res.path - 0.5).astype(int)
        assert len(np.unique(cells, axis=0)) == len(cells)  # simple path


def test_turn_cost_exponent_reaches_the_objective():
    rng = np.random.default_rng(2)
    grid = paper_grid(rng, size=40)
    start, goal = connected_pair(rng, grid, 15, 30)
    res = aco.plan(grid, start, goal, settings=aco.AcoSettings(termination=Termination(max_iterations=10), phi=0.0), rng=0)
    assert res.R == pytest.approx(res.length + res.turns)


def test_on_a_real_map():
    grid = load_movingai(MOVINGAI / "Boston_0_256.map")
    start, goal = connected_pair(np.random.default_rng(0), grid, 40, 80)
    res = aco.plan(grid, start, goal, settings=aco.AcoSettings(termination=Termination(max_iterations=10)), rng=1)
    assert_grid_path(grid, res.path, start, goal)
    assert pe.plan(grid, start, goal).R <= res.R + 1e-9


def test_same_seed_same_path_and_history():
    rng = np.random.default_rng(9)
    grid = paper_grid(rng, size=50)
    start, goal = connected_pair(rng, grid, 20, 40)
    first = aco.plan(grid, start, goal, settings=FAST, rng=5)
    again = aco.plan(grid, start, goal, settings=FAST, rng=np.random.default_rng(5))
    np.testing.assert_array_equal(first.path, again.path)
    assert first.history == again.history and first.seed == 5
    other = aco.plan(grid, start, goal, settings=aco.AcoSettings(termination=Termination(max_iterations=1)), rng=6)
    single = aco.plan(grid, start, goal, settings=aco.AcoSettings(termination=Termination(max_iterations=1)), rng=5)
    assert not np.array_equal(other.path, single.path)


def test_dead_ends_are_left_by_backtracking():
    # A comb: the goal hides behind long dead-end teeth; every ant must back out of some.
    blocked = np.zeros((9, 9), dtype=bool)
    blocked[1::2, :8] = True
    grid = Grid(blocked, 1.0)
    res = aco.plan(grid, (0, 0), (8, 0), settings=aco.AcoSettings(termination=Termination(max_iterations=5)), rng=0)
    assert_grid_path(grid, res.path, (0, 0), (8, 0))
    assert res.R == pytest.approx(pe.plan(grid, (0, 0), (8, 0)).R)  # the only simple path


def test_invalid_endpoints():
    grid = Grid(np.array([[False, True], [True, False]]), 1.0)
    with pytest.raises(InfeasibleError):
        aco.plan(grid, (0, 0), (1, 1), settings=FAST)
    with pytest.raises(InputError, match="goal"):
        aco.plan(grid, (0, 0), (0, 1), settings=FAST)


@pytest.mark.slow
def test_paper_iterations_close_the_gap_to_the_exact_optimum():
    rng = np.random.default_rng(77)
    gaps = []
    for k in range(8):
        grid = paper_grid(rng)
        start, goal = connected_pair(rng, grid)
        gaps.append(aco.plan(grid, start, goal, rng=k).R / pe.plan(grid, start, goal).R - 1)
    assert np.median(gaps) <= 0.02
