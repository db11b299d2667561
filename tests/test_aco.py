"""ACO (Algorithm 2): valid grid paths, never below the exact optimum, reproducible seeds."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.paths import exact as pe
from formulations.core.errors import InfeasibleError, InputError
from formulations.core.grid import Grid, load_movingai
from formulations.core.termination import Termination
from heuristics.paths import aco
from tests.support import MOVINGAI, PassesAfter, assert_grid_path, assert_scored, connected_pair, paper_grid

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


# --- time limit and float range ---------------------------------------------------------


def test_a_limit_that_passes_before_any_ant_arrives_gives_no_path():
    """The walk looks at the deadline before every step: a limit already passed when the
    first walk starts leaves no ant at the goal, so no path (not one full iteration)."""
    rng = np.random.default_rng(4)
    grid = paper_grid(rng)
    start, goal = connected_pair(rng, grid)
    res = aco.plan(grid, start, goal, settings=aco.AcoSettings(termination=Termination(max_iterations=200, time_limit=1e-9)),
                   rng=0)
    assert res.status == "time_limit" and res.R is None and len(res.path) == 0 and res.iterations == 0


def test_a_walk_cut_by_its_deadline_keeps_the_ants_that_arrived():
    """Every returned walk ends at the goal; a deadline that never passes inside the walk
    gives the uncut walk, draw for draw."""
    rng = np.random.default_rng(5)
    grid = paper_grid(rng, size=40)
    start, goal = connected_pair(rng, grid, 15, 30)
    settings = aco.AcoSettings(n_ants=12)
    colony = aco._colony(grid, start, goal, settings.phi)
    tau = np.full(colony.moves.shape, settings.ph0)
    free = aco._walk(colony, tau, settings, np.random.default_rng(1))
    assert len(free) == settings.n_ants
    longest = max(len(cells) for cells, _ in free)
    assert aco._walk(colony, tau, settings, np.random.default_rng(1), PassesAfter(1)) == []
    late = aco._walk(colony, tau, settings, np.random.default_rng(1), PassesAfter(10 * longest))
    assert len(late) == settings.n_ants and all(np.array_equal(a[0], b[0]) for a, b in zip(late, free))
    for looks in (longest // 3, longest // 2, longest):
        cut = aco._walk(colony, tau, settings, np.random.default_rng(1), PassesAfter(looks))
        assert len(cut) < settings.n_ants and all(cells[-1] == colony.goal for cells, _ in cut)


@pytest.mark.parametrize("scale", [1e300, 1e-300])
def test_move_weights_beyond_the_float_range_keep_their_proportions(scale):
    """Pheromone near the float limits overflows or underflows the products
    tau^alpha eta^beta; the draw's proportions must be those of unscaled pheromone, on the
    allowed moves only (inf sums would pick moves that are not allowed)."""
    rng = np.random.default_rng(0)
    tau = rng.uniform(0.5, 2.0, (6, 8))
    excess = rng.uniform(0.0, 3.0, (6, 8))
    allowed = rng.random((6, 8)) < 0.6
    allowed[:, 0] = True
    for alpha in (1.0, 3.0):
        with np.errstate(over="ignore", under="ignore", invalid="ignore"):  # as _walk calls it
            plain = aco._cumulative_weights(tau, excess, allowed, alpha, 2.5)
            huge = aco._cumulative_weights(tau * scale, excess, allowed, alpha, 2.5)
        assert np.all(np.isfinite(huge)) and np.all(huge[:, -1] > 0)
        np.testing.assert_allclose(huge / huge[:, -1:], plain / plain[:, -1:], rtol=1e-9, atol=1e-12)
        assert np.all(np.diff(np.concatenate([np.zeros((6, 1)), huge], axis=1), axis=1)[~allowed] == 0)


@pytest.mark.parametrize("ph0", [1e-3, 1e6])
def test_the_corners_of_the_settings_ranges_plan_simple_paths(ph0):
    """The extreme pheromone the ranges allow (PH0 at either end, the lowest floor ratio,
    the largest exponents, no evaporation) on an open grid, where several moves toward the
    goal carry the same pheromone: the colony finishes every iteration with a simple path."""
    grid = Grid(np.zeros((10, 10), dtype=bool), 1.0)
    settings = aco.AcoSettings(ph0=ph0, min_ratio=1e-6, alpha=10.0, heuristic_weight=20.0, rho=0.0,
                               termination=Termination(max_iterations=3))
    res = aco.plan(grid, (0, 0), (9, 9), settings=settings, rng=0)
    assert res.status == "feasible" and res.iterations == 3
    assert_grid_path(grid, res.path, (0, 0), (9, 9))
    assert pe.plan(grid, (0, 0), (9, 9)).R <= res.R + 1e-9
