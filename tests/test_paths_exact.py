"""Exact grid planner: Moving AI optimal lengths, brute force on tiny grids, turn behaviour."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from formulations.paths import exact as pe
from formulations.core.errors import InfeasibleError, InputError
from formulations.core.grid import Grid, load_movingai, load_movingai_scen
from formulations.core.model import trajectory_value
from formulations.paths.graph import STEPS
from tests.support import MOVINGAI, assert_grid_path, assert_scored, connected_pair, paper_grid

# --------------------------------------------------------------------------------------
# Moving AI optimal lengths (octile mode)
# --------------------------------------------------------------------------------------


def _rows(name: str):
    return load_movingai(MOVINGAI / f"{name}.map"), load_movingai_scen(MOVINGAI / f"{name}.map.scen")


@pytest.mark.parametrize("name", ["Berlin_0_256", "Boston_0_256", "Paris_0_256", "London_0_256"])
def test_octile_distances_match_movingai_optimal_length(name):
    grid, rows = _rows(name)
    rows = rows[:300]
    starts = np.array([r.start for r in rows])
    goals = np.array([r.goal for r in rows])
    expected = np.array([r.optimal_length for r in rows])
    buckets = np.array([r.bucket for r in rows])
    got = np.empty(len(rows))
    for b in np.unique(buckets):  # one multi-source search per bucket, cut off at its lengths
        k = np.flatnonzero(buckets == b)
        dist = pe.octile_distances(grid, starts[k], limit=expected[k].max() + 1e-3)
        got[k] = dist[np.arange(len(k)), goals[k, 0], goals[k, 1]]
    assert len(rows) == 300
    np.testing.assert_allclose(got, expected, atol=1e-6, rtol=0)


def test_octile_plan_matches_movingai_on_berlin_512():
    grid, rows = _rows("Berlin_0_512")
    rows = rows[:: len(rows) // 50][:50]  # every bucket, short to long
    assert len(rows) == 50
    for r in rows:
        res = pe.plan(grid, r.start, r.goal, settings=pe.ExactPathSettings(octile=True))
        assert res.length == pytest.approx(r.optimal_length, abs=1e-6)
        assert_grid_path(grid, res.path, r.start, r.goal)
        assert_scored(res, grid)


# --------------------------------------------------------------------------------------
# R mode against brute force
# --------------------------------------------------------------------------------------


def brute_force_min_r(grid: Grid, start, goal, phi: float) -> float:
    """min R over all simple 8-connected cell paths without corner cutting (DFS enumeration)."""
    best = np.inf

    def free(c):
        return 0 <= c[0] < grid.width and 0 <= c[1] < grid.height and not grid.blocked[c]

    def extend(path, seen):
        nonlocal best
        if path[-1] == goal:
            best = min(best, trajectory_value(grid.centre(np.array(path)), phi=phi).R)
            return
        x, y = path[-1]
        for dx, dy in STEPS:
            nxt = (x + dx, y + dy)
            if nxt not in seen and free(nxt) and free((x + dx, y)) and free((x, y + dy)):
                seen.add(nxt)
                extend(path + [nxt], seen)
                seen.discard(nxt)

    extend([start], {start})
    return best


@pytest.mark.parametrize("seed", [0, 1, 2, 3, pytest.param(4, marks=pytest.mark.slow), pytest.param(5, marks=pytest.mark.slow)])
@pytest.mark.parametrize("phi", [2.0, 0.5])
def test_heading_aware_r_equals_brute_force_on_tiny_grids(seed, phi):
    rng = np.random.default_rng(seed)
    width, height = (4, 3) if seed % 2 else (4, 4)
    blocked = np.zeros((width, height), dtype=bool)
    blocked.flat[rng.choice(width * height, 3 + seed % 3, replace=False)] = True
    grid = Grid(blocked, 1.0)
    free = [tuple(int(v) for v in c) for c in np.argwhere(~blocked)]
    tried = 0
    for start, goal in itertools.permutations(free, 2):
        expected = brute_force_min_r(grid, start, goal, phi)
        if not np.isfinite(expected):
            with pytest.raises(InfeasibleError):
                pe.plan(grid, start, goal, settings=pe.ExactPathSettings(phi=phi))
            continue
        res = pe.plan(grid, start, goal, settings=pe.ExactPathSettings(phi=phi))
        assert res.R == pytest.approx(expected, abs=1e-9), (start, goal)
        assert_grid_path(grid, res.path, start, goal)
        assert_scored(res, grid, phi)
        tried += 1
    assert tried >= 10


def test_r_is_at_least_octile_length_and_turns_never_pay_off_with_phi_zero():
    rng = np.random.default_rng(11)
    for _ in range(5):
        grid = paper_grid(rng)
        start, goal = connected_pair(rng, grid)
        octile = pe.plan(grid, start, goal, settings=pe.ExactPathSettings(octile=True, phi=0.0))
        heading = pe.plan(grid, start, goal, settings=pe.ExactPathSettings(phi=0.0))
        # phi = 0: every turn costs exactly 1, so R = length + turns.
        assert heading.R == pytest.approx(heading.length + heading.turns)
        assert heading.R >= octile.length - 1e-9
        assert heading.R <= octile.R + 1e-9
        assert heading.turns <= octile.turns
        assert_grid_path(grid, heading.path, start, goal)
        phi2 = pe.plan(grid, start, goal)
        assert octile.length - 1e-9 <= phi2.R <= trajectory_value(octile.path).R + 1e-9


def test_heading_aware_r_on_512_map():
    """Correct on a real 512^2 map (its speed is measured in benchmarks/bench_paths.py)."""
    grid, rows = _rows("Berlin_0_512")
    longest = max(rows, key=lambda r: r.optimal_length)
    pe.cell_graph(grid)  # the cached cell graph; the heading graph is built inside the query
    res = pe.plan(grid, longest.start, longest.goal)
    assert res.length >= longest.optimal_length - 1e-6
    assert_grid_path(grid, res.path, longest.start, longest.goal)


# --------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------


def test_endpoint_errors_name_the_endpoint():
    blocked = np.zeros((5, 5), dtype=bool)
    blocked[2, :] = True  # a wall splits the map
    blocked[0, 0] = True
    grid = Grid(blocked, 1.0)
    with pytest.raises(InputError, match="start cell .* blocked"):
        pe.plan(grid, (0, 0), (4, 4))
    with pytest.raises(InputError, match="goal cell .* outside"):
        pe.plan(grid, (1, 1), (5, 1))
    with pytest.raises(InputError, match="start"):
        pe.plan(grid, (-1, 1), (1, 2))
    with pytest.raises(InfeasibleError, match="not reachable"):
        pe.plan(grid, (1, 1), (4, 4))


def test_diagonal_gap_is_not_a_passage():
    # Two blocked cells touching at a corner: the diagonal between the free cells cuts it.
    grid = Grid(np.array([[False, True], [True, False]]), 1.0)
    with pytest.raises(InfeasibleError):
        pe.plan(grid, (0, 0), (1, 1))
