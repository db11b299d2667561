"""Euclidean lower bound: exact visibility semantics, known geometry, the bound chain, the
per-grid visibility graph against the per-query reference (``method="dense"``), and the
compiled query (cone scans from the cell centres, landmark A*) against scipy's Dijkstra on
the graph with start and goal linked by the exact sight test (``tests.support``)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from numba import njit
from shapely.ops import unary_union

from formulations.core import cache
from formulations.core.model import read_only
from formulations.paths import euclid as pu
from formulations.paths import exact as pe
from formulations.core.grid import Grid, load_movingai, load_movingai_scen
from formulations.core.termination import Termination
from formulations.data import MAPS, movingai_map, movingai_scen
from tests.support import MOVINGAI, connected_pair, corners_seen, euclid_reference, paper_grid


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    """Every test here builds its graphs (or reads a cache it wrote itself) in a fresh folder."""
    monkeypatch.setenv(cache.ENV_VAR, str(tmp_path))
    return tmp_path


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
    np.testing.assert_array_equal(pu.segments_blocked(grid, a, b), got)  # the compiled twin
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
    exact = pe.plan(grid, start, goal, settings=pe.ExactPathSettings(octile=True))
    assert bound.length <= exact.length
    assert bound.length >= np.hypot(190, 170)
    assert not np.any(pu.Sight(grid).blocked(bound.path[:-1], bound.path[1:]))


DENSE = pu.EuclidSettings(method="dense")


def _pinched_grid(rng, size):
    """A random grid with many pinches (diagonal pairs) and long straight walls."""
    grid = paper_grid(rng, size=size)
    blocked = grid.blocked.copy()
    for _ in range(size // 4):
        x, y = rng.integers(1, size - 2, size=2)
        blocked[x, y] = blocked[x + 1, y + 1] = True
        blocked[x + 1, y] = blocked[x, y + 1] = False
    x = rng.integers(2, size - 2)
    blocked[x, : size // 2] = True
    return Grid(blocked, 1.0)


def _brute_force_pairs(grid: Grid) -> set:
    """All corner pairs tangent at both ends and unblocked by ``Sight`` (vectorized, no scan)."""
    kinds = pu.corner_kinds(grid)
    xy = np.argwhere(kinds != 0)
    k = kinds[tuple(xy.T)].astype(int)
    i, j = np.triu_indices(len(xy), k=1)
    turn = np.prod(xy[j] - xy[i], axis=1)
    tangent = (k[i] * turn <= 0) & (k[j] * turn <= 0)
    i, j = i[tangent], j[tangent]
    seen = ~pu.Sight(grid).blocked(xy[i].astype(float), xy[j].astype(float))
    return {(tuple(xy[a]), tuple(xy[b])) for a, b in zip(i[seen], j[seen])}


def _graph_pairs(grid: Grid) -> set:
    vg = pu.visibility_graph(grid)
    rows = np.repeat(np.arange(len(vg.corners)), np.diff(vg.indptr))
    c = vg.corners.astype(int)
    return {tuple(sorted((tuple(c[a]), tuple(c[b])))) for a, b in zip(rows, vg.indices) if a < b}


@pytest.mark.parametrize("seed", range(6))
def test_visibility_graph_is_every_visible_tangent_corner_pair(seed):
    rng = np.random.default_rng(100 + seed)
    grid = _pinched_grid(rng, int(rng.integers(12, 40)))
    assert pu.pinches(grid).any()
    expected = {tuple(sorted(p)) for p in _brute_force_pairs(grid)}
    assert _graph_pairs(grid) == expected


def test_visibility_graph_is_cached_per_grid():
    grid = paper_grid(np.random.default_rng(4), size=20)
    assert pu.visibility_graph(grid) is pu.visibility_graph(grid)
    assert pu.visibility_graph(Grid(grid.blocked.copy(), 1.0)) is not pu.visibility_graph(grid)


def _pinched_queries(seed: int, n_grids: int, per_grid: int):
    """``(grid, start, goal)``: connected pairs on random pinch grids of 15 to 44 cells."""
    rng = np.random.default_rng(seed)
    for _ in range(n_grids):
        grid = _pinched_grid(rng, int(rng.integers(15, 45)))
        for _ in range(per_grid):
            yield (grid, *connected_pair(rng, grid, 2, grid.width))


def test_graph_equals_the_dense_reference_on_random_grids():
    for grid, start, goal in _pinched_queries(31, 12, 3):
        new, old = pu.plan(grid, start, goal), pu.plan(grid, start, goal, settings=DENSE)
        assert abs(new.length - old.length) <= 1e-9
        assert not np.any(pu.Sight(grid).blocked(new.path[:-1], new.path[1:]))


def test_equal_endpoints_give_zero():
    grid = paper_grid(np.random.default_rng(6), size=20)
    cell = tuple(int(v) for v in np.argwhere(~grid.blocked)[0])
    assert pu.plan(grid, cell, cell).length == 0.0


def test_unknown_method_is_an_input_error():
    from formulations.core.errors import InputError

    with pytest.raises(InputError):
        pu.EuclidSettings(method="polyanya")


def _scen_rows(name: str, k: int):
    rows = sorted(load_movingai_scen(movingai_scen(name)), key=lambda r: r.optimal_length)
    return [rows[i] for i in np.linspace(0, len(rows) - 1, k).astype(int)]


def test_never_above_optimal_length_on_berlin_256_rows():
    grid = load_movingai(movingai_map("Berlin_0_256"))
    for row in _scen_rows("Berlin_0_256", 60):
        res = pu.plan(grid, row.start, row.goal)
        assert np.hypot(*np.subtract(row.start, row.goal)) - 1e-9 <= res.length <= row.optimal_length + 1e-8  # scen lengths are rounded to 8 decimals


def test_never_above_exact_or_ompl_paths():
    from heuristics.paths import ompl as po

    rng = np.random.default_rng(8)
    for _ in range(3):
        grid = paper_grid(rng, size=40)
        start, goal = connected_pair(rng, grid, 10, 30)
        bound = pu.plan(grid, start, goal).length
        assert bound <= pe.plan(grid, start, goal).length + 1e-9
        assert bound <= pe.plan(grid, start, goal, settings=pe.ExactPathSettings(octile=True)).length + 1e-9
        ompl = po.plan(grid, start, goal, settings=po.OmplSettings(termination=Termination(time_limit=30.0, max_iterations=8000)), rng=1)
        assert ompl.length is not None and bound <= ompl.length + 1e-9


@pytest.mark.slow
def test_visibility_graph_of_a_city_map_is_every_visible_tangent_pair():
    grid = load_movingai(movingai_map("Paris_0_256"))
    assert _graph_pairs(grid) == {tuple(sorted(p)) for p in _brute_force_pairs(grid)}


@pytest.mark.slow
@pytest.mark.parametrize("name", MAPS)
def test_never_above_optimal_length_on_every_map(name):
    grid = load_movingai(movingai_map(name))
    for row in _scen_rows(name, 150):
        assert pu.plan(grid, row.start, row.goal).length <= row.optimal_length + 1e-8  # scen lengths are rounded to 8 decimals


@pytest.mark.slow
@pytest.mark.parametrize("name", ["Boston_0_256", "London_0_256"])
def test_graph_equals_the_dense_reference_on_city_rows(name):
    grid = load_movingai(movingai_map(name))
    for row in _scen_rows(name, 8):
        assert abs(pu.plan(grid, row.start, row.goal).length - pu.plan(grid, row.start, row.goal, settings=DENSE).length) <= 1e-9


def _disk_grid(monkeypatch, seed: int = 7, size: int = 40) -> Grid:
    """A random grid whose graph goes to the disk cache (threshold lowered for the test)."""
    monkeypatch.setattr(pu, "DISK_MIN_CELLS", 0)
    return paper_grid(np.random.default_rng(seed), size=size)


def _same_graph(a: pu.VisibilityGraph, b: pu.VisibilityGraph) -> None:
    for name in ("corners", "kinds", "indptr", "indices"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert getattr(a, name).dtype == getattr(b, name).dtype


def test_disk_cached_graph_gives_the_fresh_graph_and_bound(monkeypatch, private_cache):
    grid = _disk_grid(monkeypatch)
    fresh = pu.visibility_graph(grid)
    entry = private_cache / pu.DISK_FOLDER / f"{pu.graph_key(grid)}.npz"
    assert entry.is_file()  # under $UAVFOG_CACHE_DIR, named by the map's content hash
    same_map = Grid(grid.blocked.copy(), grid.cell)
    monkeypatch.setattr(pu, "_bitangent_pairs", lambda *a: pytest.fail("rebuilt although the cache holds the graph"))
    _same_graph(pu.visibility_graph(same_map), fresh)
    rng = np.random.default_rng(3)
    for _ in range(5):
        start, goal = connected_pair(rng, grid, 5, 30)
        assert pu.plan(same_map, start, goal).length == pu.plan(grid, start, goal).length


def test_another_map_gets_another_entry(monkeypatch):
    a, b = _disk_grid(monkeypatch, seed=7), _disk_grid(monkeypatch, seed=8)
    assert pu.graph_key(a) != pu.graph_key(b)
    assert pu.graph_key(a) != pu.graph_key(Grid(a.blocked.T.copy()))  # same bytes count, other map


@pytest.mark.parametrize("damage", ["garbage", "truncated", "wrong arrays"])
def test_a_corrupt_cache_entry_is_ignored_and_rebuilt(monkeypatch, private_cache, damage):
    grid = _disk_grid(monkeypatch)
    fresh = pu.visibility_graph(grid)
    entry = private_cache / pu.DISK_FOLDER / f"{pu.graph_key(grid)}.npz"
    data = entry.read_bytes()
    if damage == "garbage":
        entry.write_bytes(b"not a cache entry")
    elif damage == "truncated":
        entry.write_bytes(data[: len(data) // 2])
    else:
        np.savez(entry, indptr=np.zeros(3, np.int64), indices=np.array([5], np.int64))
    _assert_rebuilt_whole(grid, fresh)


def _assert_rebuilt_whole(grid: Grid, fresh: pu.VisibilityGraph) -> None:
    """A new Grid object of the same map gets the fresh graph, and its entry is whole again."""
    rebuilt = pu.visibility_graph(Grid(grid.blocked.copy(), grid.cell))
    _same_graph(rebuilt, fresh)
    stored = cache.get(pu.DISK_FOLDER, pu.graph_key(grid), ("indptr", "indices"))
    assert stored is not None  # the entry was written again, whole
    np.testing.assert_array_equal(stored["indptr"], fresh.indptr)
    np.testing.assert_array_equal(stored["indices"], fresh.indices)


def _edited_entry(entry, edit) -> None:
    """Rewrite the entry with ``edit(indptr, indices) -> (indptr, indices)`` applied and every
    other array (its digest included) kept as it was: a well-formed entry that lies."""
    with np.load(entry) as stored:
        arrays = {name: stored[name] for name in stored.files}
    arrays["indptr"], arrays["indices"] = edit(arrays["indptr"], arrays["indices"])
    np.savez(entry, **arrays)


def _without_first_corner_edges(indptr, indices):
    """Drop every edge of corner 0, both directions: still a symmetric, well-formed CSR."""
    keep = np.ones(len(indices), dtype=bool)
    keep[indptr[0]:indptr[1]] = False
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    keep &= indices != 0
    counts = np.bincount(rows[keep], minlength=len(indptr) - 1)
    return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64), indices[keep]


@pytest.mark.parametrize("edit", [
    pytest.param(lambda indptr, indices: (np.zeros_like(indptr), indices[:0]), id="emptied"),
    pytest.param(_without_first_corner_edges, id="some edges dropped"),
])
def test_a_well_formed_entry_that_lost_edges_is_rebuilt_not_trusted(monkeypatch, private_cache, edit):
    """Edges emptied made the planner fail ("goal not reached in the visibility graph"), and
    dropped edges would lengthen the shortest path: a bound that is not one. The entry's
    digest no longer matches its arrays, so the graph is rebuilt and the bound is the fresh one."""
    grid = _disk_grid(monkeypatch)
    fresh = pu.visibility_graph(grid)
    _edited_entry(private_cache / pu.DISK_FOLDER / f"{pu.graph_key(grid)}.npz", edit)
    rng = np.random.default_rng(3)
    pairs = [connected_pair(rng, grid, 5, 30) for _ in range(5)]
    bounds = [pu.plan(grid, s, g).lower_bound for s, g in pairs]  # the fresh graph, held in memory
    loaded = Grid(grid.blocked.copy(), grid.cell)  # a new object: its graph comes from the disk
    assert [pu.plan(loaded, s, g).lower_bound for s, g in pairs] == bounds
    _assert_rebuilt_whole(grid, fresh)


def test_small_grids_stay_off_disk(private_cache):
    pu.visibility_graph(paper_grid(np.random.default_rng(1), size=20))
    assert not (private_cache / pu.DISK_FOLDER).exists() or not any((private_cache / pu.DISK_FOLDER).iterdir())


@njit
def _scan_corners(px, py, width, height, corners, kinds, scan):
    """The compiled point scan, which has no Python entry of its own."""
    return pu._visible_corners(px, py, width, height, corners, kinds, scan)


def _scanned(grid: Grid, cell) -> np.ndarray:
    t = pu.query_tables(grid)
    return _scan_corners(cell[0] + 0.5, cell[1] + 0.5, t.width, t.height, t.corners, t.kinds, t.scan)


def _free_cells(rng, grid: Grid, k: int) -> np.ndarray:
    free = np.argwhere(~grid.blocked)
    return free[rng.choice(len(free), min(k, len(free)), replace=False)]


@pytest.mark.parametrize("seed", range(4))
def test_a_cell_centre_sees_the_corners_the_sight_test_sees(seed):
    rng = np.random.default_rng(200 + seed)
    grid = _pinched_grid(rng, int(rng.integers(12, 40)))
    for cell in _free_cells(rng, grid, 120):
        np.testing.assert_array_equal(_scanned(grid, cell), corners_seen(grid, cell + 0.5))


def test_a_cell_centre_of_a_city_map_sees_the_corners_the_sight_test_sees():
    grid = load_movingai(movingai_map("Berlin_0_256"))
    for cell in _free_cells(np.random.default_rng(9), grid, 60):
        np.testing.assert_array_equal(_scanned(grid, cell), corners_seen(grid, cell + 0.5))


def test_query_equals_dijkstra_on_random_grids():
    for grid, start, goal in _pinched_queries(41, 10, 4):
        res = pu.plan(grid, start, goal)
        assert abs(res.length - euclid_reference(grid, start, goal)) <= 1e-9
        assert not np.any(pu.Sight(grid).blocked(res.path[:-1], res.path[1:]))


def test_query_equals_dijkstra_on_city_rows():
    grid = load_movingai(movingai_map("Berlin_0_256"))
    for row in _scen_rows("Berlin_0_256", 40):
        assert abs(pu.plan(grid, row.start, row.goal).length - euclid_reference(grid, row.start, row.goal)) <= 1e-9


#: ``optimalLength`` is printed to 8 decimals and was summed with a rounded sqrt(2): up to
#: 3e-10 of the length below the octile optimum on the shipped files.
OPTIMAL_ATOL, OPTIMAL_RTOL = 1e-8, 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("name", MAPS)
def test_query_equals_dijkstra_on_every_scenario_row(name):
    grid = load_movingai(movingai_map(name))
    for row in load_movingai_scen(movingai_scen(name)):
        length = pu.plan(grid, row.start, row.goal).length
        assert abs(length - euclid_reference(grid, row.start, row.goal)) <= 1e-9, row
        assert length <= row.optimal_length * (1 + OPTIMAL_RTOL) + OPTIMAL_ATOL, row


def _with_landmarks(tables: pu.QueryTables, landmarks: np.ndarray) -> tuple:
    args = list(tables.kernel_arguments())
    args[-1] = read_only(np.ascontiguousarray(landmarks, dtype=float))
    return tuple(args)


def _query_length(grid: Grid, args: tuple, start, goal) -> float:
    s, g = np.array(start) + 0.5, np.array(goal) + 0.5
    order = pu._query(s, g, *args)
    return float(np.sum(np.hypot(*np.diff(np.vstack([s, args[2][order[1:-1]], g]), axis=0).T)))


def _lipschitz_tables(rng, tables: pu.QueryTables) -> list[np.ndarray]:
    """Tables that change by at most the length along every edge, but are no distances of
    the graph: Euclidean distances to random points, random linear functions of slope up
    to 1, and the graph distances shifted per landmark (inf outside the landmark's component)."""
    xy = np.asarray(tables.corners)
    points = rng.uniform(0, 40, (5, 2))
    euclidean = np.hypot(*(xy[:, None, :] - points[None]).transpose(2, 0, 1))
    directions = rng.normal(size=(4, 2))
    directions *= rng.uniform(0.2, 1.0, (4, 1)) / np.hypot(*directions.T)[:, None]
    linear = xy @ directions.T + rng.uniform(-50, 50, 4)
    shifted = np.asarray(tables.landmarks) + rng.uniform(-30, 30, tables.landmarks.shape[1])
    return [euclidean, linear, shifted]


@njit
def _heuristics(landmarks, xy, g, to_goal):
    """The compiled A* heuristic of every corner for the goal g."""
    lo, hi = pu._landmark_bounds(landmarks, xy, g, to_goal)
    return np.array([pu._heuristic(landmarks, lo, hi, xy, g, v) for v in range(len(xy))])


def test_the_heuristic_is_consistent_along_every_edge_and_to_the_goal():
    """h(u) <= |u v| + h(v) along the graph's edges and h(b) <= |b g| from the corners the
    goal sees (so the search's first settling of the goal is optimal), on a city map whose
    graph distances are no distances in the plane: a corner reached tangentially only by a
    detour can be close to the goal and to another corner the goal sees."""
    grid = load_movingai(movingai_map("Berlin_0_256"))
    t = pu.query_tables(grid)
    rows = np.repeat(np.arange(len(t.corners)), np.diff(t.indptr))
    lengths = np.hypot(*np.asarray(t.steps, float).T)
    for cell in _free_cells(np.random.default_rng(13), grid, 20):
        g = cell + 0.5
        to_goal = corners_seen(grid, g)
        h = _heuristics(t.landmarks, t.corners, g, to_goal)
        assert np.all(h[rows] <= lengths + h[np.asarray(t.indices)] + 1e-9)
        assert np.all(h[to_goal] <= np.hypot(*(t.corners[to_goal] - g).T) + 1e-9)


def test_any_table_consistent_along_the_edges_gives_the_same_length():
    rng = np.random.default_rng(5)
    for _ in range(4):
        grid = _pinched_grid(rng, 40)
        tables = pu.query_tables(grid)
        for table in _lipschitz_tables(rng, tables):
            assert pu._consistent(tables.indptr, tables.indices, tables.steps, read_only(table))
            args = _with_landmarks(tables, table)
            for _ in range(4):
                start, goal = connected_pair(rng, grid, 10, 40)
                if pu.segments_blocked(grid, np.add(start, 0.5), np.add(goal, 0.5))[0]:
                    assert abs(_query_length(grid, args, start, goal) - euclid_reference(grid, start, goal)) <= 1e-9


def test_a_table_too_steep_along_an_edge_is_not_consistent_and_misleads_the_search():
    rng = np.random.default_rng(6)
    grid = _pinched_grid(rng, 40)
    tables = pu.query_tables(grid)
    steep = 5 * np.asarray(tables.landmarks)
    assert not pu._consistent(tables.indptr, tables.indices, tables.steps, read_only(steep))
    args = _with_landmarks(tables, steep)
    pairs = [connected_pair(rng, grid, 10, 40) for _ in range(40)]
    excess = [_query_length(grid, args, s, g) - euclid_reference(grid, s, g) for s, g in pairs
              if pu.segments_blocked(grid, np.add(s, 0.5), np.add(g, 0.5))[0]]
    assert max(excess) > 1e-6  # so the check above is what keeps the bound a bound


def test_a_stored_landmark_table_that_is_not_consistent_is_rebuilt(monkeypatch, private_cache):
    grid = _disk_grid(monkeypatch)
    fresh = pu.query_tables(grid)
    key = pu.landmark_key(grid)
    stored = cache.get(pu.DISK_FOLDER, key, ("distances",))["distances"]
    cache.put(pu.DISK_FOLDER, key, {"distances": 5 * stored})
    rebuilt = pu.query_tables(Grid(grid.blocked.copy(), grid.cell))
    np.testing.assert_array_equal(rebuilt.landmarks, fresh.landmarks)
    np.testing.assert_array_equal(cache.get(pu.DISK_FOLDER, key, ("distances",))["distances"], stored)


def test_a_stored_landmark_table_is_used_without_a_dijkstra_run(monkeypatch, private_cache):
    grid = _disk_grid(monkeypatch)
    fresh = pu.query_tables(grid)
    monkeypatch.setattr(pu, "landmark_distances", lambda *a: pytest.fail("recomputed although the cache holds them"))
    again = pu.query_tables(Grid(grid.blocked.copy(), grid.cell))
    np.testing.assert_array_equal(again.landmarks, fresh.landmarks)


def test_landmarks_are_graph_distances_from_corners_of_the_largest_component():
    grid = _pinched_grid(np.random.default_rng(12), 40)
    tables = pu.query_tables(grid)
    from scipy.sparse import csgraph, csr_matrix

    n = len(tables.corners)
    graph = csr_matrix((np.hypot(*np.asarray(tables.steps, float).T), tables.indices, tables.indptr), shape=(n, n))
    every = csgraph.dijkstra(graph)
    table = np.asarray(tables.landmarks) / (1 - pu.LANDMARK_SLACK)
    _, labels = csgraph.connected_components(graph, directed=False)
    for column in table.T:
        source = int(np.argmin(column))
        assert column[source] == 0 and np.bincount(labels).argmax() == labels[source]
        np.testing.assert_allclose(column, every[source], rtol=1e-12)
