"""Euclidean lower bound: exact visibility semantics, known geometry, and the bound chain."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.ops import unary_union

from formulations.paths import euclid as pu
from formulations.paths import exact as pe
from formulations.core.grid import Grid, load_movingai
from tests.test_paths_exact import MOVINGAI, connected_pair, paper_grid


def _obstacle_union(grid: Grid):
    """Shapely union of the blocked cells and the outside of the map: the bound's obstacle."""
    w, h = grid.width, grid.height
    boxes = [shapely.box(x, y, x + 1, y + 1) for x, y in np.argwhere(grid.blocked)]
    outside = shapely.box(-1, -1, w + 1, h + 1).difference(shapely.box(0, 0, w, h))
    union = unary_union([*boxes, outside])
    shapely.prepare(union)
    return union


def test_sight_matches_shapely_interior_and_pinch_test():
    rng = np.random.default_rng(5)
    grid = paper_grid(rng, size=30)
    union = _obstacle_union(grid)
    a = rng.uniform(0, 30, (1500, 2))
    b = np.where(rng.random((1500, 1)) < 0.5, a + rng.uniform(-4, 4, (1500, 2)), rng.uniform(0, 30, (1500, 2)))
    b = np.clip(b, 0, 30)
    lattice = np.round(a[:500] * 2) / 2  # many segments along grid lines and through corners
    a[:500], b[:500] = lattice, np.round(b[:500] * 2) / 2
    b[500:600, 0] = a[500:600, 0] = np.round(a[500:600, 0])  # exactly on vertical lines
    b[600:700, 1] = a[600:700, 1] = np.round(a[600:700, 1])  # exactly on horizontal lines
    a[700:900], b[700:900] = np.round(a[700:900]), np.round(b[700:900])  # lattice to lattice
    got = pu.Sight(grid).blocked(a, b)
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    pinch_points = shapely.multipoints(np.argwhere(pu.pinches(grid)).astype(float))
    expected = np.array([union.relate_pattern(line, "T********") or line.intersects(pinch_points) for line in lines])
    np.testing.assert_array_equal(got, expected)


def test_corners_are_the_convex_vertices_of_the_obstacle_union():
    grid = paper_grid(np.random.default_rng(2), size=12)
    union = _obstacle_union(grid)
    convex = set()
    for poly in getattr(union, "geoms", [union]):
        for ring, is_hole in [(poly.exterior, False), *((r, True) for r in poly.interiors)]:
            pts = np.array(ring.coords)[:-1]
            u, v = pts - np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0) - pts
            cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
            # a convex obstacle corner turns the ring's way on an exterior, against it on a hole
            turns_with_ring = (cross > 0) == ring.is_ccw
            for p, c, w in zip(pts, cross, turns_with_ring):
                if c != 0 and w != is_hole and 0 <= p[0] <= grid.width and 0 <= p[1] <= grid.height:
                    convex.add((int(p[0]), int(p[1])))
    pinch = {tuple(int(v) for v in c) for c in np.argwhere(pu.pinches(grid))}
    kinds = pu.corner_kinds(grid)
    assert pinch and {tuple(int(v) for v in c) for c in np.argwhere(kinds != 0)} == convex - pinch


def test_a_pinch_is_not_a_passage():
    # Blocked (1, 1) and (2, 2) touch at (2, 2): the centres of (2, 1) and (1, 2) see each
    # other only through that point, so the bound goes round a blocked cell.
    blocked = np.zeros((4, 4), dtype=bool)
    blocked[1, 1] = blocked[2, 2] = True
    res = pu.plan(Grid(blocked, 1.0), (2, 1), (1, 2))
    assert res.length > np.sqrt(2) + 0.5


def test_straight_line_in_an_empty_map():
    grid = Grid(np.zeros((20, 10), dtype=bool), 1.0)
    res = pu.plan(grid, (1, 2), (17, 8))
    assert res.status == "bound" and res.R is None
    assert res.length == pytest.approx(np.hypot(16, 6))
    assert res.lower_bound == res.length


def test_wall_detour_has_the_analytic_length():
    # A vertical wall at column 5, rows 0..6, in a 11 x 10 map: go around its top corner (5, 7)/(6, 7).
    blocked = np.zeros((11, 10), dtype=bool)
    blocked[5, :7] = True
    grid = Grid(blocked, 2.0)
    res = pu.plan(grid, (1, 1), (9, 1))
    s, g = np.array([1.5, 1.5]), np.array([9.5, 1.5])
    expected = np.hypot(*(np.array([5, 7]) - s)) + 1 + np.hypot(*(g - np.array([6, 7])))
    assert res.length == pytest.approx(expected)
    np.testing.assert_allclose(res.path, np.array([s, [5, 7], [6, 7], g]) * 2.0)


def test_bound_chain_on_paper_grids():
    rng = np.random.default_rng(21)
    for _ in range(4):
        grid = paper_grid(rng)
        start, goal = connected_pair(rng, grid)
        bound = pu.plan(grid, start, goal)
        exact = pe.plan(grid, start, goal)
        assert np.hypot(*np.subtract(start, goal)) - 1e-9 <= bound.length <= exact.length + 1e-9
        assert not np.any(pu.Sight(grid).blocked(bound.path[:-1], bound.path[1:]))


def test_bound_chain_on_a_real_map():
    grid = load_movingai(MOVINGAI / "Berlin_0_256.map")
    start, goal = (10, 10), (200, 180)
    bound = pu.plan(grid, start, goal)
    exact = pe.plan(grid, start, goal, settings=pe.ExactSettings(octile=True))
    assert bound.length <= exact.length
    assert bound.length >= np.hypot(190, 170)
    assert not np.any(pu.Sight(grid).blocked(bound.path[:-1], bound.path[1:]))
