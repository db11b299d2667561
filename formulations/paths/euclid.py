"""Euclidean lower bound: the shortest path among the blocked cells (docs/model.md sections 6, 8).

A flyable path (a grid path or a grid-free polyline) touches no closed blocked cell and
stays in the map (docs/model.md section 6). Its length is at least the *infimum* of the
lengths of such paths, and R = length + turn costs >= length (paper eq. 3), so that
infimum bounds R of every path, grid or grid-free. Status "bound"; ``R`` is None since the
bounding polyline grazes obstacle corners (it is a limit of flyable paths, not one).

The infimum is attained by a polyline that may touch the obstacle (the union of the
blocked cells with the outside of the map) but not enter its interior, nor pass through
a *pinch* (a lattice point between two diagonally blocked cells: near it the two free
quadrants do not connect, so flyable paths cannot get through). Its bends are convex
obstacle corners: lattice points with exactly one blocked cell among their four (the
convex vertices of the shapely ``unary_union`` of the cell boxes, read straight off the
lattice; a pinch is never a bend, as the free quadrants there are convex). An edge of a
shortest path is tangent to the obstacle at each corner it ends in (its line does not
enter the corner's blocked quadrant).

``method="graph"`` (default): the *reduced visibility graph* of the map, the mutually
visible corner pairs whose segment is tangent at both ends, is built once per grid
(``visibility_graph``, cached weakly on the ``Grid`` object and, for maps of 256 x 256
cells or more, on disk in the user cache folder keyed by the SHA-256 of the obstacle
grid; an exact cone scan from every corner in a numba kernel, then the tangency test at
the far end). Per grid too, ``query_tables`` adds what a query needs: the cone scan's
tables, each edge's step, and the graph distances from ``LANDMARKS`` landmarks (on disk
next to the graph, checked on load). A query whose start sees its goal is the segment;
otherwise the same cone scan, from the start's and the goal's cell centres, links them
to the corners they see (tangent at the corner), and A* runs on the graph with a
landmark heuristic that is consistent by construction (docs/paths.md), passing a corner
only along edges that keep the path taut there, all in one numba kernel (``_query``).
Every shortest path in the visibility graph over start, goal and the corners uses only
such edges, so the search finds its optimum.

``method="dense"``: the per-query reference it replaced (kept for the benchmark and the
tests; slow on 1024^2 maps): with ``U`` the length of a flyable path (the octile-optimal
grid path, greedily shortcut), only corners ``v`` with ``|s v| + |v g| <= U`` and edges
``u v`` with ``|s u| + |u v| + |v g| <= U`` can be on a shortest path; the tangent edges
among them are tested with the vectorized ``Sight`` and searched with scipy's Dijkstra.

Both use the same exact visibility semantics (``Sight``; ``segments_blocked`` is its
scalar, compiled twin).

Time limit (``termination.time_limit``, seconds for the whole call; ``graph`` only): the graph's corner
scan runs ``SCAN_CHUNK`` corners per compiled call and the deadline is checked between two
calls, between two landmarks' Dijkstra runs and before the query. A graph or landmark
table cut by it is not kept; the answer is then the
straight-line distance between the cell centres, a weaker but valid lower bound on the
length (status ``time_limit``, no path). The kernels compile once per install (about 20 s,
``COMPILE_S``), which no deadline can cut: below that limit, with the kernels not in
numba's cache yet (``cache.kernels_cached``), the call is refused up front (InputError).
"""

from __future__ import annotations

import time
import weakref
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from formulations.core import cache
from formulations.core.cache import refuse_unless_compiled
from formulations.core.deadline import NEVER, Deadline
from formulations.core.errors import SolverError
from formulations.core.grid import Grid
from formulations.core.jit import njit
from formulations.core.model import polyline_length, read_only
from formulations.core.ranges import Range
from formulations.core.scenario import RANGES
from formulations.core.settings import Rule, Settings, setting
from formulations.core.termination import TIMED, Termination
from formulations.paths.graph import (PathResult, cell_centres, closed_cells, no_path, path_result, shortcut,
                                      validate_endpoints)
from formulations.paths.exact import octile_path

#: Segments tested per vectorized visibility call, and their cap on segments x strips.
CHUNK = 20000
CHUNK_CELLS = 2_000_000
#: Points per segment of the quick sampled pre-tests of ``Sight`` (a coarse, then a fine pass).
SAMPLES = (16, 64)
#: Slack (in slope) by which the cone scan's blocked intervals are shrunk (``_cone_scan``).
SCAN_SLACK = 1e-12
#: Half-width (in slope) of the cut a pinch makes in the cone scan's open slopes.
PINCH_SLACK = 1e-9
#: Seconds to compile the kernels on a cold cache (measured about 21 s on 2 cores, 2026): a
#: time limit below this with kernels not cached is refused (module doc "Time limit").
COMPILE_S = 30.0
#: Corners per call of the compiled corner scan (``_scan_view``); a deadline is checked between two.
SCAN_CHUNK = 2048
#: Slack (cells) against rounding in the sight test. Nodes have half-integer coordinates,
#: so a segment either meets a lattice point exactly or misses it by >= 1 / (2 * span).
_TOUCH = 1e-9


METHODS = ("graph", "dense")


@dataclass(frozen=True, kw_only=True)
class EuclidSettings(Settings):
    """``method``: ``"graph"`` (per-grid reduced visibility graph + A*) or ``"dense"``
    (the per-query reference, module docstring; it takes no time limit). ``phi`` is kept
    for the common planner signature (unused by the bound); ``termination.time_limit``:
    seconds for the whole call."""

    phi: float = setting(2.0, RANGES["phi"])
    method: str = setting("graph", Range(choices=METHODS))
    termination: Termination = setting(Termination(), uses=TIMED, rules=(
        Rule("null with method dense", key="termination.time_limit",
             holds=lambda s: s.termination.time_limit is None or s.method == "graph"),))


def plan(grid: Grid, start, goal, *, settings: EuclidSettings | None = None, rng=None) -> PathResult:
    """Euclidean shortest-path length (status "bound", ``lower_bound = length``); ``rng`` unused.
    Start and goal in one cell: that cell's centre, R = 0, status "optimal" (docs/interface.md)."""
    settings = settings or EuclidSettings()
    started = time.perf_counter()
    start, goal = validate_endpoints(grid, start, goal)
    if start == goal:
        return path_result(grid, grid.centre(np.array([start])), planner="euclid", status="optimal", phi=settings.phi,
                           started=started, lower_bound=0.0)
    s, g = np.array(start) + 0.5, np.array(goal) + 0.5
    refuse_unless_compiled("euclid", settings.termination.time_limit, COMPILE_S, _query, _blocked_many, _consistent)
    deadline = Deadline(settings.termination.time_limit)
    points = _graph_path(grid, s, g, deadline) if settings.method == "graph" else _dense_path(grid, s, g)
    if points is None:
        straight = float(np.hypot(*(g - s))) * grid.cell
        return no_path("euclid", status="time_limit", started=started, lower_bound=straight,
                       message="the time limit cut the visibility graph: the straight-line distance is the bound")
    points = points * grid.cell
    length = polyline_length(points, unit=grid.cell)
    return PathResult(
        planner="euclid", status="bound", R=None, length=length, turns=None, path=points,
        lower_bound=length, solve_time_s=time.perf_counter() - started,
    )


@dataclass(frozen=True, eq=False)
class VisibilityGraph:
    """A grid's convex corners (cell units) in Z-order (``z_order``: corners close on the
    map are close in memory), their kinds, the reduced visibility graph over them (CSR,
    both directions) and the compiled sight test's prefix tables."""

    corners: np.ndarray
    kinds: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    tables: tuple
    build_time_s: float

    @property
    def n_edges(self) -> int:
        """Undirected edges."""
        return len(self.indices) // 2


_GRAPHS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

#: Grids with at least this many cells keep their graph's edges on disk, in
#: ``user_cache_dir(DISK_FOLDER)`` (smaller ones build in milliseconds).
DISK_MIN_CELLS = 256 * 256
DISK_FOLDER = "euclid"
#: Bumped whenever the graph a grid gets changes (the key of every stored entry includes it).
GRAPH_FORMAT = "reduced-visibility-graph-v2"


def visibility_graph(grid: Grid, deadline: Deadline = NEVER) -> VisibilityGraph | None:
    """The grid's reduced visibility graph (module docstring), built once and cached per grid
    object; for grids of at least ``DISK_MIN_CELLS`` cells its edges are also kept on disk,
    keyed by the SHA-256 of the obstacle grid (``graph_key``), so a later process on the
    same map loads them instead of building them (``build_time_s`` is then the load time).
    None when ``deadline`` passed during the build (nothing kept);
    InputError up front when the scan kernel would have to compile first (module doc)."""
    if grid not in _GRAPHS:
        started = time.perf_counter()
        kinds = corner_kinds(grid)
        xy = np.argwhere(kinds != 0)
        xy = xy[z_order(xy)]
        corners, corner_kind = xy.astype(float), kinds[tuple(xy.T)].astype(np.int64)
        tables = _tables(grid)
        key = graph_key(grid) if grid.blocked.size >= DISK_MIN_CELLS else None
        edges = None if key is None else _stored_edges(key, len(corners))
        if edges is None:
            refuse_unless_compiled("euclid", deadline.remaining(), COMPILE_S, _scan_view)
            pairs = _bitangent_pairs(grid, corners, corner_kind, deadline)
            if pairs is None:
                return None
            edges = _symmetric_csr(*pairs, len(corners))
            if key is not None:
                cache.put(DISK_FOLDER, key, {"indptr": edges[0], "indices": edges[1]})
        _GRAPHS[grid] = VisibilityGraph(corners=corners, kinds=corner_kind, indptr=edges[0], indices=edges[1],
                                        tables=tables, build_time_s=time.perf_counter() - started)
    return _GRAPHS[grid]


def graph_key(grid: Grid) -> str:
    """The disk cache's name for the grid's graph: SHA-256 of ``GRAPH_FORMAT``, the shape and
    the obstacle bytes (the graph is a function of ``blocked`` alone, in cell units)."""
    blocked = np.ascontiguousarray(grid.blocked, dtype=bool)
    return cache.content_key(GRAPH_FORMAT, f"{blocked.shape}", blocked.tobytes())


def _stored_edges(key: str, n_corners: int) -> tuple[np.ndarray, np.ndarray] | None:
    """The CSR edges stored under ``key`` if they are well formed for ``n_corners`` corners
    (else None: the caller rebuilds and overwrites the entry)."""
    stored = cache.get(DISK_FOLDER, key, ("indptr", "indices"))
    if stored is None:
        return None
    indptr, indices = stored["indptr"], stored["indices"]
    well_formed = (
        indptr.dtype == np.int64 and indices.dtype == np.int64 and indptr.shape == (n_corners + 1,)
        and indices.ndim == 1 and indptr[0] == 0 and indptr[-1] == len(indices)
        and bool(np.all(np.diff(indptr) >= 0))
        and (len(indices) == 0 or (indices.min() >= 0 and indices.max() < n_corners))
    )
    return (indptr, indices) if well_formed else None


def _symmetric_csr(u: np.ndarray, v: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.concatenate([u, v]), np.concatenate([v, u])
    order = np.argsort(rows, kind="stable")
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=n))]).astype(np.int64)
    return indptr, cols[order].astype(np.int64)


#: Landmarks of the A* heuristic (``landmark_distances``): more cut the nodes a query
#: settles, each costs one Dijkstra run per grid and one term per heuristic evaluation.
LANDMARKS = 16
#: Rounding (cells) that ``_consistent`` allows on an edge: Dijkstra's sums of the edges'
#: lengths differ from the lengths by a few units in the last place.
LANDMARK_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class QueryTables:
    """What a query needs, built once per grid from its visibility graph (``query_tables``),
    read-only (``model.read_only``, as the kernels take them): the map's size; the corners,
    their kinds and blocked quadrants (``quadrants[v]`` = (sx, sy), the side of the corner's
    one blocked cell); the cone scan's tables (``scan_tables``); the graph (CSR) with each
    edge's step ``corners[v] - corners[u]`` (int32, read in order by the search); and the
    landmarks' distances (``stored_landmarks``)."""

    width: int
    height: int
    corners: np.ndarray
    kinds: np.ndarray
    quadrants: np.ndarray
    scan: tuple
    indptr: np.ndarray
    indices: np.ndarray
    steps: np.ndarray
    landmarks: np.ndarray
    build_time_s: float

    def kernel_arguments(self) -> tuple:
        """The arguments of ``_query`` after the start and the goal."""
        return (self.width, self.height, self.corners, self.kinds, self.quadrants, self.scan,
                self.indptr, self.indices, self.steps, self.landmarks)


_QUERY_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def query_tables(grid: Grid, deadline: Deadline = NEVER) -> QueryTables | None:
    """The grid's ``QueryTables`` (its visibility graph first), cached per grid object; None
    when ``deadline`` passed before they were complete (nothing kept)."""
    if grid not in _QUERY_TABLES:
        vg = visibility_graph(grid, deadline)
        if vg is None:
            return None
        started = time.perf_counter()
        corners, indptr, indices = (read_only(np.ascontiguousarray(v)) for v in (vg.corners, vg.indptr, vg.indices))
        lattice = corners.astype(np.int32)
        steps = read_only(lattice[indices] - np.repeat(lattice, np.diff(indptr), axis=0))
        landmarks = stored_landmarks(grid, indptr, indices, steps, deadline)
        if landmarks is None:
            return None
        _QUERY_TABLES[grid] = QueryTables(
            width=grid.width, height=grid.height, corners=corners, kinds=read_only(vg.kinds),
            quadrants=read_only(blocked_quadrants(grid, corners)), scan=scan_tables(grid, corners),
            indptr=indptr, indices=indices, steps=steps, landmarks=landmarks, build_time_s=time.perf_counter() - started)
    return _QUERY_TABLES[grid]


def z_order(xy: np.ndarray) -> np.ndarray:
    """The indices of the lattice points ``xy`` (non-negative integers) sorted along the
    Z-order (Morton) curve: by the bits of x and y interleaved (ties keep their order)."""
    xy = np.asarray(xy).astype(np.uint64)
    code = np.zeros(len(xy), dtype=np.uint64)
    for bit in range(32):
        for axis in (0, 1):
            code |= ((xy[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(2 * bit + axis)
    return np.argsort(code, kind="stable")


def blocked_quadrants(grid: Grid, corners: np.ndarray) -> np.ndarray:
    """(sx, sy) per convex corner (lattice points, cell units): its one blocked cell lies on
    the side sx of it in x and sy in y (``sx * sy`` is its kind, ``corner_kinds``)."""
    ne, nw, se, _ = _quadrants(grid)
    x, y = corners.astype(np.int64).T
    sx = np.where(ne[x, y] | se[x, y], 1.0, -1.0)
    sy = np.where(ne[x, y] | nw[x, y], 1.0, -1.0)
    return np.stack([sx, sy], axis=1)


#: Part of the key of every stored landmark table (``landmark_key``): bumped whenever the
#: landmarks a graph gets change.
LANDMARK_FORMAT = f"farthest-landmarks-v1-{LANDMARKS}"


def stored_landmarks(grid: Grid, indptr: np.ndarray, indices: np.ndarray, steps: np.ndarray,
                     deadline: Deadline = NEVER) -> np.ndarray | None:
    """``landmark_distances`` of the grid's graph times ``1 - LANDMARK_SLACK``, read-only;
    the table is checked first (``_usable_landmarks``), and the factor makes a table that
    is ``_consistent`` within the slack exactly 1-Lipschitz along the graph's edges, which
    are at least one cell long. For grids of at least ``DISK_MIN_CELLS`` cells the table is
    kept on disk next to the graph (``landmark_key``) and taken from there when it passes
    the check (else rebuilt and stored again). None when ``deadline`` passed while it was
    computed; SolverError if a table just computed fails the check."""
    key = landmark_key(grid) if grid.blocked.size >= DISK_MIN_CELLS else None
    stored = None if key is None else cache.get(DISK_FOLDER, key, ("distances",))
    if stored is not None and _usable_landmarks(stored["distances"], indptr, indices, steps):
        return read_only(stored["distances"] * (1 - LANDMARK_SLACK))
    table = landmark_distances(indptr, indices, np.hypot(steps[:, 0], steps[:, 1]), deadline)
    if table is None:
        return None
    if not _usable_landmarks(table, indptr, indices, steps):
        raise SolverError("euclid: the landmark distances are not consistent along the visibility graph")
    if key is not None:
        cache.put(DISK_FOLDER, key, {"distances": table})
    return read_only(table * (1 - LANDMARK_SLACK))


def landmark_key(grid: Grid) -> str:
    """The disk cache's name for the grid's landmark table: SHA-256 of ``LANDMARK_FORMAT``
    and the graph's key (``graph_key``)."""
    return cache.content_key(LANDMARK_FORMAT, graph_key(grid))


def _usable_landmarks(table: np.ndarray, indptr: np.ndarray, indices: np.ndarray, steps: np.ndarray) -> bool:
    """Whether a stored table can serve as ``landmark_distances``: float64 of shape (corners,
    at most ``LANDMARKS``) and ``_consistent`` on every edge of the graph."""
    return (table.dtype == np.float64 and table.ndim == 2 and table.shape[0] == len(indptr) - 1
            and table.shape[1] <= LANDMARKS and _consistent(indptr, indices, steps, table))


def landmark_distances(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray,
                       deadline: Deadline = NEVER) -> np.ndarray | None:
    """``D[v, l]``: the graph distance (scipy's Dijkstra) from landmark l to corner v, inf
    outside l's component; ``LANDMARKS`` landmarks (fewer if the component is smaller)
    chosen farthest first in the largest connected component, starting from the corner
    farthest from its first corner. None when ``deadline`` passed between two runs."""
    n = len(indptr) - 1
    if n == 0:
        return np.zeros((0, 0))
    graph = sparse.csr_matrix((weights, indices, indptr), shape=(n, n))
    _, labels = csgraph.connected_components(graph, directed=False)
    largest = labels == np.argmax(np.bincount(labels))
    gap = np.where(largest, csgraph.dijkstra(graph, indices=int(np.argmax(largest))), -np.inf)
    columns = []
    for _ in range(min(LANDMARKS, int(largest.sum()))):
        if deadline.expired():
            return None
        columns.append(csgraph.dijkstra(graph, indices=int(np.argmax(gap))))
        gap = np.minimum(gap, columns[-1])
    return np.ascontiguousarray(np.stack(columns, axis=1))


def _graph_path(grid: Grid, s: np.ndarray, g: np.ndarray, deadline: Deadline = NEVER) -> np.ndarray | None:
    """Shortest polyline s -> g (cell units): the segment if it is free, else the search
    over the cached visibility graph (``_query``); None when ``deadline`` passed before the
    query (``visibility_graph``, ``query_tables``). The polyline is checked again with the
    exact sight test."""
    if not segments_blocked(grid, s, g)[0]:
        return np.array([s, g])
    tables = query_tables(grid, deadline)
    if tables is None or deadline.expired():
        return None
    order = _query(s, g, *tables.kernel_arguments())
    if len(order) == 0:
        raise SolverError("euclid: goal not reached in the visibility graph although a grid path exists")
    points = np.vstack([s, tables.corners[order[1:-1]], g])
    if np.any(segments_blocked(grid, points[:-1], points[1:])):
        raise SolverError("euclid: the visibility graph holds a blocked edge")
    return points


def segments_blocked(grid: Grid, a, b) -> np.ndarray:
    """``Sight(grid).blocked(a, b)`` by the compiled scalar test (tables cached per grid)."""
    a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
    return _blocked_many(a, b, *_tables(grid))


_TABLES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _tables(grid: Grid) -> tuple:
    """``sight_tables(grid)``, cached per grid."""
    if grid not in _TABLES:
        _TABLES[grid] = sight_tables(grid)
    return _TABLES[grid]


def sight_tables(grid: Grid) -> tuple:
    """Prefix tables of ``Sight``'s two sweeps (cells, both-sides-blocked lines, pinches, pinch
    lines), for the compiled test: axis 0 sweeps columns, axis 1 rows (the transposes)."""
    padded = np.pad(grid.blocked, 1, constant_values=True)
    pinch = pinches(grid)
    out = []
    for p, q in ((padded, pinch), (padded.T, pinch.T)):
        p, q = np.ascontiguousarray(p), np.ascontiguousarray(q)
        out += [_prefix(p), _prefix(p[:-1] & p[1:]), q, _prefix(q)]
    return tuple(out)


@njit(cache=True, no_cpython_wrapper=True)
def _sweep_blocked(u0, v0, u1, v1, cells, lines, pinch, pinch_lines):  # pragma: no cover - compiled
    """Scalar ``_Sweep.blocked`` for one segment, strip by strip from its low end, with early exit."""
    if u0 > u1:
        u0, v0, u1, v1 = u1, v1, u0, v0
    n = cells.shape[1] - 3
    flat = u1 == u0
    if flat and u0 == np.floor(u0):
        m = min(max(int(u0), 0), lines.shape[0] - 1)
        lo, hi = min(v0, v1), max(v0, v1)
        jlo = int(np.floor(lo + _TOUCH))
        jhi = max(int(np.ceil(hi - _TOUCH)) - 1, jlo - 1)
        if lines[m, max(jhi + 2, 0)] - lines[m, max(jlo + 1, 0)] > 0:
            return True
        last = pinch_lines.shape[1] - 1
        top = min(max(int(np.floor(hi + _TOUCH)) + 1, 0), last)
        bottom = min(max(int(np.ceil(lo - _TOUCH)), 0), last)
        if pinch_lines[m, max(top, bottom)] - pinch_lines[m, bottom] > 0:
            return True
    f0 = np.floor(u0)
    slope = 0.0 if flat else (v1 - v0) / (u1 - u0)
    for k in range(int(np.floor(u1) - f0) + 1):
        i = f0 + k
        ua, ub = max(i, u0), min(i + 1, u1)
        if flat:
            va, vb = v0, v1
            inside = i < u0 < i + 1
        else:
            va, vb = v0 + (ua - u0) * slope, v0 + (ub - u0) * slope
            inside = ub - ua > _TOUCH
        if inside:
            lo, hi = min(va, vb), max(va, vb)
            jlo = min(max(np.floor(lo + _TOUCH), -1), n)
            jhi = max(min(max(np.ceil(hi - _TOUCH) - 1, -1), n), jlo - 1)
            strip = int(min(max(i, -1), cells.shape[0] - 2)) + 1
            if cells[strip, int(jhi) + 2] - cells[strip, int(jlo) + 1] > 0:
                return True
        if not flat and i >= u0 and i <= u1:
            r = np.floor(va + 0.5)  # the nearest integer (np.round compiles for seconds)
            if abs(va - r) < _TOUCH and pinch[int(i), int(r)]:
                return True
    return False


@njit(cache=True, no_cpython_wrapper=True)
def _blocked(ax, ay, bx, by, c0, l0, p0, q0, c1, l1, p1, q1):  # pragma: no cover - compiled
    """``Sight``'s verdict on segment a-b: sweep the axis it spans fewer grid lines on."""
    if abs(bx - ax) <= abs(by - ay):
        return _sweep_blocked(ax, ay, bx, by, c0, l0, p0, q0)
    return _sweep_blocked(ay, ax, by, bx, c1, l1, p1, q1)


@njit(cache=True)
def _blocked_many(a, b, c0, l0, p0, q0, c1, l1, p1, q1):  # pragma: no cover - compiled
    out = np.zeros(len(a), dtype=np.bool_)
    for k in range(len(a)):
        out[k] = _blocked(a[k, 0], a[k, 1], b[k, 0], b[k, 1], c0, l0, p0, q0, c1, l1, p1, q1)
    return out


def _bitangent_pairs(grid: Grid, corners: np.ndarray, kinds: np.ndarray,
                     deadline: Deadline = NEVER) -> tuple[np.ndarray, np.ndarray] | None:
    """Pairs (u < v) of corners whose segment is tangent at both ends and not blocked.

    The candidates v of a corner u come from an exact *cone scan* in each of the four
    directions (``_cone_scan``); each candidate then passes the tangency test at v.
    ``SCAN_CHUNK`` corners of one direction per compiled call, in the order of one sweep
    over all (the same pairs in the same order); None once ``deadline`` has passed
    between two calls.
    """
    us, vs = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    scan = scan_tables(grid, corners)
    for view in range(4):
        for lo in range(0, len(corners), SCAN_CHUNK):
            if deadline.expired():
                return None
            u, v = _scan_view(corners, kinds, view, grid.width, grid.height, scan, lo, min(lo + SCAN_CHUNK, len(corners)))
            us.append(u)
            vs.append(v)
    return np.concatenate(us), np.concatenate(vs)


def scan_tables(grid: Grid, corners: np.ndarray) -> tuple:
    """The four views of the cone scan (``_oriented``) packed for the compiled code, read-only:
    ``(rows, lines, run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs)``,
    each table the four views' concatenated with its indices shifted to match; view v's
    row pointers are ``run_ptr[rows[v]:rows[v + 1]]``, its lattice-line pointers
    ``ptr[lines[v]:lines[v + 1]]`` and ``pinch_ptr[lines[v]:lines[v + 1]]`` (``_view``)."""
    views = [_oriented(grid, corners, view) for view in range(4)]
    tables = [np.concatenate(parts) for parts in zip(*views)]
    for pointer, target in ((0, 1), (3, 4), (6, 7)):  # run_ptr into the runs, ptr into the corners, pinch_ptr into the pinches
        before = np.cumsum([0] + [len(v[target]) for v in views[:-1]])
        tables[pointer] = tables[pointer] + np.repeat(before, [len(v[pointer]) for v in views])
    rows = np.cumsum([0] + [len(v[0]) for v in views])
    lines = np.cumsum([0] + [len(v[3]) for v in views])
    return tuple(read_only(np.ascontiguousarray(a)) for a in (rows.astype(np.int64), lines.astype(np.int64), *tables))


def _oriented(grid: Grid, corners: np.ndarray, view: int) -> tuple:
    """The map seen from one scan direction (``view`` 0: +y, 1: -y, 2: +x, 3: -x; local
    coordinates ``_local``) as the +y scan sees it: the blocked runs of every local cell
    row (``_runs``: ``run_ptr, run_starts, run_ends``), the corners bucketed by local
    lattice row (CSR ``ptr``, ``xs`` their local x sorted within each row, ``ids`` the
    corner indices), and the pinches bucketed the same way (``pinch_ptr``, ``pinch_xs``)."""
    padded = np.pad(grid.blocked, 1, constant_values=True)
    w, h = grid.width, grid.height
    x, y = corners[:, 0], corners[:, 1]
    local, lx, ly = {0: (padded, x, y), 1: (padded[:, ::-1], x, h - y), 2: (padded.T, y, x), 3: (padded.T[:, ::-1], y, w - x)}[view]
    order = np.lexsort((lx, ly))
    n_rows = local.shape[1] - 1  # lattice rows 0 .. local height
    ptr = np.concatenate([[0], np.cumsum(np.bincount(ly[order].astype(np.int64), minlength=n_rows))]).astype(np.int64)
    px, py = np.argwhere(pinches(grid)).astype(float).T
    plx, ply = {0: (px, py), 1: (px, h - py), 2: (py, px), 3: (py, w - px)}[view]
    porder = np.lexsort((plx, ply))
    pptr = np.concatenate([[0], np.cumsum(np.bincount(ply[porder].astype(np.int64), minlength=n_rows))]).astype(np.int64)
    return (*_runs(local.T), ptr, lx[order], order.astype(np.int64), pptr, plx[porder])


def _runs(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The blocked runs of the padded rows ``rows[y + 1, x + 1]``, row by row (CSR): the runs
    of row r, left to right, have first cells ``starts[ptr[r]:ptr[r + 1]]`` and last cells
    ``ends[ptr[r]:ptr[r + 1]]`` (padded indices)."""
    edges = np.diff(np.pad(rows, ((0, 0), (1, 1))).astype(np.int8), axis=1)
    row, column = np.divmod(np.flatnonzero(edges), edges.shape[1])  # a run's start, then its end, row by row
    ptr = np.concatenate([[0], np.cumsum(np.bincount(row[::2], minlength=rows.shape[0]))]).astype(np.int64)
    return ptr, column[::2].astype(np.int32), (column[1::2] - 1).astype(np.int32)


@njit(cache=True)
def _scan_view(xy, kinds, view, width, height, scan, lo, hi):  # pragma: no cover - compiled
    """``_bitangent_pairs`` for corners ``lo..hi-1`` in direction ``view`` (``scan`` the
    ``scan_tables``): their cone scans, then the tangency test at the far end."""
    cap = 1 << 16
    us, vs = np.empty(cap, np.int64), np.empty(cap, np.int64)
    m = 0
    n = len(xy)
    stamp = np.full(n, -1, dtype=np.int64)
    buf = np.empty(2 * n + 2, dtype=np.int64)  # a corner can fall in two touching intervals
    run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs = _view(scan, view)
    flip = 1 - 2 * (view % 2)  # -1 where local dx has the opposite sign of dx * dy (the flipped views)
    for i in range(lo, hi):
        # tangency at i: k * dx * dy <= 0 keeps one half of the cone (module docstring)
        right = kinds[i] * flip < 0
        ox, oy = _local(view, xy[i, 0], xy[i, 1], width, height)
        count = _cone_scan(ox, oy, 0.0 if right else -1.0, 1.0 if right else 0.0,
                           run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs, buf)
        for k in range(count):
            j = buf[k]
            if j <= i or stamp[j] == i:
                continue
            stamp[j] = i
            dx, dy = xy[j, 0] - xy[i, 0], xy[j, 1] - xy[i, 1]
            if view >= 2 and abs(dx) == abs(dy):
                continue  # on a diagonal: the +-y scans have it
            turn = dx * dy
            if kinds[i] * turn > 0 or kinds[j] * turn > 0:
                continue
            if m == cap:
                cap *= 2
                us, vs = _grown(us, cap), _grown(vs, cap)
            us[m], vs[m] = i, j
            m += 1
    return us[:m], vs[:m]


@njit(cache=True, no_cpython_wrapper=True)
def _view(scan, view):  # pragma: no cover - compiled
    """View ``view``'s eight tables of ``_oriented`` out of the packed ``scan_tables``."""
    rows, lines, run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs = scan
    r0, r1, l0, l1 = rows[view], rows[view + 1], lines[view], lines[view + 1]
    return run_ptr[r0:r1], run_starts, run_ends, ptr[l0:l1], xs, ids, pinch_ptr[l0:l1], pinch_xs


@njit(cache=True, no_cpython_wrapper=True)
def _local(view, x, y, width, height):  # pragma: no cover - compiled
    """Point (x, y) of the map in the local coordinates of ``view`` (``_oriented``)."""
    if view == 0:
        return x, y
    if view == 1:
        return x, height - y
    if view == 2:
        return y, x
    return y, width - x


@njit(cache=True, no_cpython_wrapper=True)
def _cone_scan(ox, oy, slope_lo, slope_hi, run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs, out):  # pragma: no cover - compiled
    """Corners that the point (ox, oy), a lattice point or a cell centre, may see with slope
    ``dx / dy`` in ``[slope_lo, slope_hi]`` (within [-1, 1]), ``dy > 0`` (local coordinates):
    a superset of the visible ones, written to ``out``; their count.

    Row by row, the open directions are kept as closed intervals of slopes. The cell row
    ``r`` (r = 1, 2, ...: the origin's own row for a cell centre, the row above it for a
    lattice point) spans ``dy`` in ``[near, far]``, ``far = r - lag`` and ``near = max(far
    - 1, 0)``, where ``lag = oy - floor(oy)`` is 0 or 1/2. A run of blocked cells in it,
    spanning ``dx`` in ``[c1, c2]``, is entered by the rays whose slope lies strictly
    between the least and the greatest slope of its corners, ``(min(c1/near, c1/far),
    max(c2/near, c2/far))`` (for near = 0: c/0 = -inf or +inf by sign; a run through the
    origin's column blocks the vertical ray too, as it lies between two blocked cells),
    and a run reaching the map's edge extends to infinity. That open interval, shrunk by
    ``SCAN_SLACK`` against rounding, is removed, and so are the slopes within
    ``PINCH_SLACK`` of every pinch on the lattice line ``dy = far`` (a ray through it is
    blocked beyond it); then the corners on that line within the open slopes are the
    candidates. The slopes compared are those of lattice points seen from the origin, so
    from a lattice point two different ones ``p/q``, ``p'/q'`` differ by at least ``1/(q
    q')``, about 1e-7 on a 2048^2 map, and from a cell centre (coordinates doubled: odd
    integers) by at least ``1/(4 q q')``, still far more than either slack, so no slack
    lets through a ray that enters a cell or meets a pinch, nor cuts one that grazes a
    cell; targets are matched with a margin of ``SCAN_SLACK * far``, below the pinch cut
    (tests compare the graph and the corners a cell centre sees with ``Sight``).
    """
    n_padded = run_ends[run_ptr[1] - 1] + 1  # the padding row 0 is one run across the map
    height = len(run_ptr) - 3
    size = 2 * n_padded + 8
    lo, hi = np.empty(size), np.empty(size)
    new_lo, new_hi = np.empty(size), np.empty(size)
    lo[0], hi[0] = slope_lo, slope_hi
    n_open, count = np.int64(1), 0  # np.int64: a literal argument compiles a kernel variant of its own (_shift)
    r = 0
    base = int(np.floor(oy))
    lag = oy - base
    x0 = int(np.floor(ox)) + 1  # padded column of the cell right of (or holding) the origin
    while n_open > 0:
        r += 1
        row = base + r  # padded index of the cell row r
        if row > height:
            break
        far = r - lag
        near = max(far - 1.0, 0.0)
        n_new = np.int64(0)
        for k in range(n_open):
            cur, top = lo[k], hi[k]
            left = max(int(np.floor(min(cur * near, cur * far))) - 1 + x0, 0)
            right = min(int(np.ceil(max(top * near, top * far))) + 1 + x0, n_padded - 1)
            q, q_stop = run_ptr[row], run_ptr[row + 1]
            q = _first_at_least(run_ends, q, q_stop, left)  # the first run ending at or after left
            while q < q_stop and max(run_starts[q], left) <= right:
                x, end = max(run_starts[q], left), run_ends[q]
                q += 1
                c_lo, c_hi = x - 1 - ox, end - ox  # the run's extent in dx (cut at left)
                if r == 1:  # near = 0
                    a = c_lo / far if c_lo >= 0 else -np.inf
                    b = np.inf if c_hi > 0 else c_hi / far
                else:
                    a = min(c_lo / near, c_lo / far)
                    b = max(c_hi / near, c_hi / far)
                if x == 0:
                    a = -np.inf
                if end == n_padded - 1:
                    b = np.inf
                a, b = a + SCAN_SLACK, b - SCAN_SLACK
                if b <= cur:
                    continue
                if a > top:
                    break
                if a >= cur:
                    new_lo[n_new], new_hi[n_new] = cur, a
                    n_new += 1
                cur = max(cur, b)
                if cur > top:
                    break
            if cur <= top:
                new_lo[n_new], new_hi[n_new] = cur, top
                n_new += 1
        lo, new_lo = new_lo, lo
        hi, new_hi = new_hi, hi
        n_open = n_new
        line = base + r
        for p in range(pinch_ptr[line], pinch_ptr[line + 1]):
            slope = (pinch_xs[p] - ox) / far
            n_open = _cut(lo, hi, n_open, slope - PINCH_SLACK, slope + PINCH_SLACK)
        start, stop = ptr[line], ptr[line + 1]
        for k in range(n_open):
            left_x = ox + lo[k] * far - SCAN_SLACK * far
            right_x = ox + hi[k] * far + SCAN_SLACK * far
            j = _first_at_least(xs, start, stop, left_x)
            while j < stop and xs[j] <= right_x:
                out[count] = ids[j]
                count += 1
                j += 1
    return count


@njit(cache=True, no_cpython_wrapper=True)
def _first_at_least(a, lo, hi, x):  # pragma: no cover - compiled
    """The first index k in ``[lo, hi)`` with ``a[k] >= x`` (``a`` sorted there; hi if none):
    ``lo + np.searchsorted(a[lo:hi], x)`` by bisection, quicker to compile."""
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, no_cpython_wrapper=True)
def _cut(lo, hi, n_open, left, right):  # pragma: no cover - compiled
    """Remove the slopes in ``(left, right)`` from the sorted closed intervals
    ``lo[:n_open], hi[:n_open]`` in place (arrays with room for one more); the new count.
    Element loops rather than slice copies: the same result, compiled in a quarter of the time."""
    k = 0
    while k < n_open:
        if hi[k] <= left:
            k += 1
            continue
        if lo[k] >= right:
            break
        keeps_left, keeps_right = lo[k] <= left, hi[k] >= right
        if keeps_left and keeps_right:
            _shift(lo, k + 1, n_open, np.int64(1))
            _shift(hi, k + 1, n_open, np.int64(1))
            lo[k + 1], hi[k + 1], hi[k] = right, hi[k], left
            return n_open + 1
        if keeps_left:
            hi[k] = left
        elif keeps_right:
            lo[k] = right
        else:
            _shift(lo, k + 1, n_open, np.int64(-1))
            _shift(hi, k + 1, n_open, np.int64(-1))
            n_open -= 1
            continue
        k += 1
    return n_open


@njit(cache=True, no_cpython_wrapper=True)
def _shift(a, start, stop, by):  # pragma: no cover - compiled
    """``a[start + by : stop + by] = a[start:stop]`` in place, ``by`` = +1 or -1. Callers
    pass ``np.int64`` values, not literals: numba compiles a literal argument (``1``, or a
    variable still holding its constant) as a variant of its own, seconds each."""
    if by > 0:
        for i in range(stop - 1, start - 1, -1):
            a[i + 1] = a[i]
    else:
        for i in range(start, stop):
            a[i - 1] = a[i]


@njit(cache=True, no_cpython_wrapper=True)
def _grown(a, cap):  # pragma: no cover - compiled
    """``a`` copied into a new array of length ``cap``; element by element (a slice
    assignment compiles numba's shape-mismatch message, seconds of first-call time)."""
    out = np.empty(cap, a.dtype)
    for i in range(len(a)):
        out[i] = a[i]
    return out


@njit(cache=True)
def _query(s, g, width, height, corners, kinds, quadrants, scan, indptr, indices, steps, landmarks):  # pragma: no cover - compiled
    """Nodes of a shortest polyline from the cell centre s to the cell centre g, which does
    not see s (``_astar``; [] if there is none), s and g linked to the corners they see
    (``_visible_corners``)."""
    from_start = _visible_corners(s[0], s[1], width, height, corners, kinds, scan)
    to_goal = _visible_corners(g[0], g[1], width, height, corners, kinds, scan)
    return _astar(indptr, indices, steps, corners, quadrants, landmarks, s, g, from_start, to_goal)


@njit(cache=True, no_cpython_wrapper=True)
def _visible_corners(px, py, width, height, xy, kinds, scan):  # pragma: no cover - compiled
    """Corners that the cell centre (px, py) sees along a segment tangent at the corner
    (``kind * dx * dy <= 0``), sorted: the cone scans of the four views (``scan_tables``)
    over all slopes in [-1, 1], the diagonals from the +-y views only."""
    buf = np.empty(2 * len(xy) + 2, dtype=np.int64)  # a corner can fall in two touching intervals
    seen = np.zeros(len(xy), dtype=np.bool_)
    for view in range(4):
        run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs = _view(scan, view)
        ox, oy = _local(view, px, py, width, height)
        count = _cone_scan(ox, oy, -1.0, 1.0, run_ptr, run_starts, run_ends, ptr, xs, ids, pinch_ptr, pinch_xs, buf)
        for k in range(count):
            j = buf[k]
            dx, dy = xy[j, 0] - px, xy[j, 1] - py
            if not ((view >= 2 and abs(dx) == abs(dy)) or kinds[j] * dx * dy > 0):
                seen[j] = True
    found = np.empty(len(xy), dtype=np.int64)
    m = 0
    for j in range(len(xy)):
        if seen[j]:
            found[m] = j
            m += 1
    return found[:m]


@njit(cache=True, no_cpython_wrapper=True)
def _astar(indptr, indices, steps, xy, quadrants, landmarks, s, g, from_start, to_goal):  # pragma: no cover - compiled
    """A* from node n (start ``s``) to node n + 1 (goal ``g``) over corners 0..n-1: the
    start's edges go to the corners ``from_start``, the goal's come from ``to_goal``, the
    corners' are the CSR graph, edge e a step ``steps[e]`` (s does not see g).
    Heuristic ``_heuristic`` (consistent), computed once per node; the open nodes in an
    indexed binary heap (``_sift_up``, ``_pop``). A corner u passes on only along edges
    that keep the path taut at u (``_taut``). Nodes of the path, or []."""
    n = len(xy)
    lo, hi = _landmark_bounds(landmarks, xy, g, to_goal)
    dist = np.full(n + 2, np.inf)
    pred = np.full(n + 2, -1, dtype=np.int64)
    h = np.full(n, -1.0)
    to_g = np.full(n, np.inf)
    for b in to_goal:
        to_g[b] = np.hypot(xy[b, 0] - g[0], xy[b, 1] - g[1])
    keys, nodes = np.empty(n + 2), np.empty(n + 2, dtype=np.int64)
    slot = np.full(n + 2, OPEN_NEVER, dtype=np.int64)  # a node's place in the heap
    size = np.int64(0)  # not a literal (_shift)
    for v in from_start:  # unique corners, each one edge from the start
        dist[v], pred[v], h[v] = np.hypot(xy[v, 0] - s[0], xy[v, 1] - s[1]), n, _heuristic(landmarks, lo, hi, xy, g, v)
        size = _sift_up(keys, nodes, slot, size, dist[v] + h[v], v)
    while size > 0 and nodes[0] != n + 1:
        u = nodes[0]
        size = _pop(keys, nodes, slot, size)
        if dist[u] + to_g[u] < dist[n + 1]:
            dist[n + 1], pred[n + 1] = dist[u] + to_g[u], u
            size = _sift_up(keys, nodes, slot, size, dist[n + 1], n + 1)
        p = pred[u]
        ax, ay = (xy[u, 0] - s[0], xy[u, 1] - s[1]) if p == n else (xy[u, 0] - xy[p, 0], xy[u, 1] - xy[p, 1])
        side = ax * quadrants[u, 1] - ay * quadrants[u, 0]
        for e in range(indptr[u], indptr[u + 1]):
            if not _taut(ax, ay, side, steps[e, 0], steps[e, 1]):
                continue
            v, d = np.int64(indices[e]), dist[u] + np.hypot(float(steps[e, 0]), float(steps[e, 1]))
            if d < dist[v] and slot[v] != CLOSED:
                dist[v], pred[v] = d, u
                if h[v] < 0:
                    h[v] = _heuristic(landmarks, lo, hi, xy, g, v)
                size = _sift_up(keys, nodes, slot, size, d + h[v], v)
    if size == 0:
        return np.zeros(0, dtype=np.int64)
    count, v = 1, n + 1
    while v != n:
        v, count = pred[v], count + 1
    path = np.empty(count, dtype=np.int64)
    v = n + 1
    for k in range(count - 1, -1, -1):  # the goal back to the start
        path[k], v = v, pred[v]
    return path


#: ``slot`` of a node never in the heap, and of a node taken from it (``_astar``).
OPEN_NEVER, CLOSED = -1, -2


@njit(cache=True, no_cpython_wrapper=True)
def _sift_up(keys, nodes, slot, size, key, v):  # pragma: no cover - compiled
    """Put node v with priority ``key`` into the heap ``keys[:size]``, ``nodes[:size]`` (or
    lower its key, if it is in already); the new size."""
    i = slot[v]
    if i < 0:
        i, size = size, size + 1
    while i > 0 and keys[(i - 1) >> 1] > key:
        parent = (i - 1) >> 1
        keys[i], nodes[i] = keys[parent], nodes[parent]
        slot[nodes[i]] = i
        i = parent
    keys[i], nodes[i], slot[v] = key, v, i
    return size


@njit(cache=True, no_cpython_wrapper=True)
def _pop(keys, nodes, slot, size):  # pragma: no cover - compiled
    """Take the heap's first node out (its slot becomes ``CLOSED``); the new size."""
    slot[nodes[0]] = CLOSED
    size -= 1
    key, v, i = keys[size], nodes[size], 0
    while 2 * i + 1 < size:
        child = 2 * i + 1
        if child + 1 < size and keys[child + 1] < keys[child]:
            child += 1
        if keys[child] >= key:
            break
        keys[i], nodes[i] = keys[child], nodes[child]
        slot[nodes[i]] = i
        i = child
    if size > 0:
        keys[i], nodes[i], slot[v] = key, v, i
    return size


@njit(cache=True, no_cpython_wrapper=True)
def _taut(ax, ay, side, bx, by):  # pragma: no cover - compiled
    """Whether the path that reaches a corner along (ax, ay) and leaves it along (bx, by)
    turns toward the corner's blocked cell, or goes straight on: ``side`` is the cross
    product of (ax, ay) with the blocked quadrant (sx, sy). A turn the other way leaves
    free space on its inner side, so a shortcut there is shorter (docs/paths.md)."""
    return (ax * by - ay * bx) * side >= 0


@njit(cache=True)
def _consistent(indptr, indices, steps, landmarks):  # pragma: no cover - compiled
    """Whether every landmark's column changes by at most the edge's length along every edge
    (up to ``LANDMARK_SLACK``; inf at both ends or neither). That is all ``_heuristic``
    needs to be consistent (docs/paths.md), whatever the table's origin."""
    for u in range(len(indptr) - 1):
        for e in range(indptr[u], indptr[u + 1]):
            v, length = indices[e], np.hypot(float(steps[e, 0]), float(steps[e, 1])) + LANDMARK_SLACK
            for l in range(landmarks.shape[1]):
                a, b = landmarks[u, l], landmarks[v, l]
                if not (abs(a - b) <= length or (a == np.inf and b == np.inf)):
                    return False
    return True


@njit(cache=True, no_cpython_wrapper=True)
def _landmark_bounds(landmarks, xy, g, to_goal):  # pragma: no cover - compiled
    """Per landmark l, ``lo[l] = max(D[b, l] - |b g|)`` and ``hi[l] = min(D[b, l] + |b g|)``
    over the corners b the goal sees with finite D (``lo = inf``, ``hi = -inf`` if none)."""
    n_landmarks = landmarks.shape[1]
    lo, hi = np.full(n_landmarks, np.inf), np.full(n_landmarks, -np.inf)
    for b in to_goal:
        length = np.hypot(xy[b, 0] - g[0], xy[b, 1] - g[1])
        for l in range(n_landmarks):
            d = landmarks[b, l]
            if d < np.inf:
                lo[l] = d - length if lo[l] == np.inf else max(lo[l], d - length)
                hi[l] = d + length if hi[l] == -np.inf else min(hi[l], d + length)
    return lo, hi


@njit(cache=True, no_cpython_wrapper=True)
def _heuristic(landmarks, lo, hi, xy, g, v):  # pragma: no cover - compiled
    """``max(|v g|, D[v, l] - lo[l], hi[l] - D[v, l])`` over the landmarks with finite
    ``D[v, l]`` (``landmark_distances``; the proof is in docs/paths.md)."""
    best = np.hypot(xy[v, 0] - g[0], xy[v, 1] - g[1])
    for l in range(landmarks.shape[1]):
        d = landmarks[v, l]
        if d < np.inf:
            best = max(best, d - lo[l], hi[l] - d)
    return best


def _dense_path(grid: Grid, s: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Shortest polyline s -> g (cell units) over the pruned per-query visibility graph."""
    upper = upper_bound(grid, tuple((s - 0.5).astype(int)), tuple((g - 0.5).astype(int)))
    corners, kinds = candidate_corners(grid, s, g, upper)
    nodes = np.vstack([s, g, corners])
    u, v = candidate_edges(nodes, np.concatenate([[0, 0], kinds]), upper)
    seen = ~Sight(grid).blocked(nodes[u], nodes[v])
    u, v = u[seen], v[seen]
    w = np.hypot(*(nodes[u] - nodes[v]).T)
    graph = sparse.coo_matrix((w, (u, v)), shape=(len(nodes),) * 2).tocsr()
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise SolverError("euclid: goal not reached in the visibility graph although a grid path exists")
    order = [1]
    while order[-1] != 0:
        order.append(int(pred[order[-1]]))
    return nodes[order[::-1]]


def upper_bound(grid: Grid, start, goal) -> float:
    """Length (cells) of a flyable path: the octile-optimal grid path, greedily shortcut."""
    centres = cell_centres(grid, octile_path(grid, start, goal)) / grid.cell
    return float(np.sum(np.hypot(*np.diff(shortcut(closed_cells(grid), centres), axis=0).T)))


def _quadrants(grid: Grid):
    """Blocked flags (int8) of the cells (+,+), (-,+), (+,-), (-,-) of every lattice point."""
    b = np.pad(grid.blocked, 1, constant_values=True).astype(np.int8)
    return b[1:, 1:], b[:-1, 1:], b[1:, :-1], b[:-1, :-1]


def corner_kinds(grid: Grid) -> np.ndarray:
    """``kind[X, Y]`` of lattice point (X, Y): ``sx * sy`` (+-1) of its one blocked cell
    (on side sx, sy = +-1), 0 if it is not a convex obstacle corner. Outside counts as blocked."""
    ne, nw, se, sw = _quadrants(grid)
    single = ne + nw + se + sw == 1
    return np.where(single, np.where(ne + sw == 1, 1, -1), 0).astype(np.int8)


def pinches(grid: Grid) -> np.ndarray:
    """``pinch[X, Y]``: exactly the two diagonal cells of lattice point (X, Y) are blocked."""
    ne, nw, se, sw = _quadrants(grid)
    return (ne + nw + se + sw == 2) & ((ne & sw) | (nw & se)).astype(bool)


def candidate_corners(grid: Grid, s, g, upper: float) -> tuple[np.ndarray, np.ndarray]:
    """Convex corners v (cell units) with ``|s v| + |v g| <= upper``, and their kinds."""
    kinds = corner_kinds(grid)
    xy = np.argwhere(kinds != 0)
    keep = np.hypot(*(xy - s).T) + np.hypot(*(xy - g).T) <= _slack(upper)
    return xy[keep].astype(float), kinds[tuple(xy[keep].T)]


def candidate_edges(nodes: np.ndarray, kinds: np.ndarray, upper: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (u < v) of nodes (0 = start, 1 = goal) passing the ellipse and tangency tests.

    Ellipse: ``min(|s u| + |v g|, |s v| + |u g|) + |u v| <= upper``. Tangency at a corner of
    kind k: ``k * dx * dy <= 0`` for the edge direction (dx, dy), i.e. the edge's line
    misses the blocked quadrant of that corner (kind 0, the endpoints, has no constraint).
    """
    to_start = np.hypot(*(nodes - nodes[0]).T)
    to_goal = np.hypot(*(nodes - nodes[1]).T)
    us, vs = [], []
    for rows in np.array_split(np.arange(len(nodes)), max(1, len(nodes) * len(nodes) // (4 * CHUNK * 50))):
        d = nodes[None, :, :] - nodes[rows, None, :]
        ends = np.minimum(to_start[rows, None] + to_goal[None, :], to_start[None, :] + to_goal[rows, None])
        turn = d[..., 0] * d[..., 1]
        ok = ends + np.hypot(d[..., 0], d[..., 1]) <= _slack(upper)
        ok &= (kinds[rows, None] * turn <= 0) & (kinds[None, :] * turn <= 0)
        ok &= np.arange(len(nodes))[None, :] > rows[:, None]
        r, c = np.nonzero(ok)
        us.append(rows[r])
        vs.append(c)
    return np.concatenate(us), np.concatenate(vs)


def _slack(x: float) -> float:
    return x * (1 + 1e-9) + 1e-9


class Sight:
    """Vectorized exact test whether segments (cell units, inside the map) are blocked for
    the bound: they enter the interior of the obstacle (blocked cells, outside the map) or
    meet a pinch. Touching obstacle edges and corners, or running along them, is allowed.

    Each segment is swept along the axis it spans fewer grid lines on: strip ``i`` (column
    or row ``(i, i+1)``) holds a part of positive length whose other coordinate covers
    ``[lo, hi]``; it enters cells ``floor(lo) <= j <= ceil(hi) - 1`` of the strip. A segment
    lying on a grid line is inside the obstacle where both cells beside it are blocked.
    Lattice points on the segment are checked against the pinches. Every count is O(1)
    from prefix sums along the strips and lines. Segments with a sample point strictly
    inside a blocked cell are blocked at once (most of them, on real maps).
    """

    def __init__(self, grid: Grid):
        padded = np.pad(grid.blocked, 1, constant_values=True)
        self.padded = padded
        pinch = pinches(grid)
        self.sweeps = (_Sweep(padded, pinch), _Sweep(padded.T, pinch.T))

    def blocked(self, a, b) -> np.ndarray:
        a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
        hit = np.zeros(len(a), dtype=bool)
        for n_samples in SAMPLES:
            open_ = np.flatnonzero(~hit)
            for chunk in _chunks(np.full(len(open_), n_samples), np.arange(len(open_))):
                hit[open_[chunk]] = self._sampled_hit(a[open_[chunk]], b[open_[chunk]], n_samples)
        by_columns = np.abs(b[:, 0] - a[:, 0]) <= np.abs(b[:, 1] - a[:, 1])
        for axis, (mask, sweep) in enumerate(zip((by_columns & ~hit, ~by_columns & ~hit), self.sweeps)):
            index = np.flatnonzero(mask)
            u0, u1 = a[index, axis], b[index, axis]
            v0, v1 = a[index, 1 - axis], b[index, 1 - axis]
            swap = u0 > u1
            u0, u1, v0, v1 = np.where(swap, u1, u0), np.where(swap, u0, u1), np.where(swap, v1, v0), np.where(swap, v0, v1)
            n_strips = (np.floor(u1) - np.floor(u0)).astype(np.int64) + 1
            for chunk in _chunks(n_strips, np.argsort(n_strips)):
                hit[index[chunk]] = sweep.blocked(u0[chunk], v0[chunk], u1[chunk], v1[chunk], n_strips[chunk])
        return hit

    def _sampled_hit(self, a: np.ndarray, b: np.ndarray, n_samples: int) -> np.ndarray:
        """Quick sure hits: one of ``n_samples`` points of the segment strictly inside a blocked cell."""
        t = (np.arange(n_samples) + 0.5) / n_samples
        p = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]
        cell = np.floor(p)
        strictly = np.all(np.abs(p - np.round(p)) > _TOUCH, axis=2)
        cell = cell.astype(np.int64) + 1  # padded indices; p lies in the map
        return np.any(strictly & self.padded[cell[..., 0], cell[..., 1]], axis=1)


def _chunks(widths: np.ndarray, order: np.ndarray):
    """Consecutive pieces of ``order`` (sorted by ``widths``) of at most ``CHUNK`` items and
    ``CHUNK_CELLS`` items x widest width, so vectorized tests stay within memory."""
    start = 0
    while start < len(order):
        widest = int(widths[order[min(start + CHUNK, len(order)) - 1]])
        size = max(1, min(CHUNK, CHUNK_CELLS // max(widest, 1)))
        yield order[start : start + size]
        start += size


def _prefix(a: np.ndarray) -> np.ndarray:
    """``p[i, k]`` = sum of ``a[i, :k]``."""
    return np.concatenate([np.zeros((a.shape[0], 1), np.int32), np.cumsum(a, axis=1, dtype=np.int32)], axis=1)


class _Sweep:
    """Prefix counts for sweeping along the first axis (u) of a padded grid (see Sight)."""

    def __init__(self, padded: np.ndarray, pinch: np.ndarray):
        self.cells = _prefix(padded)  # strip i of the map is padded row i + 1
        self.lines = _prefix(padded[:-1] & padded[1:])  # line u = m: both sides blocked, pieces j + 1
        self.pinch = pinch  # lattice points (u, v)
        self.pinch_lines = _prefix(pinch)
        self.n_across = padded.shape[1] - 2

    def blocked(self, u0, v0, u1, v1, n_strips) -> np.ndarray:
        if len(u0) == 0:
            return np.zeros(0, dtype=bool)
        flat = u1 == u0
        on_line = flat & (u0 == np.floor(u0))
        return self._strips(u0, v0, u1, v1, n_strips, flat) | self._along_line(u0, v0, v1, on_line)

    def _strips(self, u0, v0, u1, v1, n_strips, flat) -> np.ndarray:
        """Interior parts in strips, and lattice points where the segment crosses a line u = i."""
        n = self.n_across
        k = np.arange(int(n_strips.max()))[None, :]
        i = np.floor(u0)[:, None] + k
        u0c, v0c, fl = u0[:, None], v0[:, None], flat[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(fl, 0.0, (v1 - v0)[:, None] / (u1 - u0)[:, None])
        ua, ub = np.maximum(i, u0c), np.minimum(i + 1, u1[:, None])
        va = np.where(fl, v0c, v0c + (ua - u0c) * slope)
        vb = np.where(fl, v1[:, None], v0c + (ub - u0c) * slope)
        inside = np.where(fl, (i < u0c) & (u0c < i + 1), ub - ua > _TOUCH) & (k < n_strips[:, None])
        lo, hi = np.minimum(va, vb), np.maximum(va, vb)
        jlo = np.clip(np.floor(lo + _TOUCH), -1, n).astype(np.int64)
        jhi = np.maximum(np.clip(np.ceil(hi - _TOUCH) - 1, -1, n).astype(np.int64), jlo - 1)
        strip = np.clip(i, -1, self.cells.shape[0] - 2).astype(np.int64) + 1
        count = self.cells[strip, jhi + 2] - self.cells[strip, jlo + 1]
        # at a line u = i inside [u0, u1] (where va is v at u = i) the segment meets a
        # lattice point if v is integral there; only those few are looked up
        on_point = ~fl & (i >= u0c) & (i <= u1[:, None]) & (np.abs(va - np.round(va)) < _TOUCH)
        row, col = np.nonzero(on_point)
        pinched = np.zeros(len(u0), dtype=bool)
        pinched[row[self.pinch[i[row, col].astype(np.int64), np.round(va[row, col]).astype(np.int64)]]] = True
        return np.any(inside & (count > 0), axis=1) | pinched

    def _along_line(self, u0, v0, v1, on_line) -> np.ndarray:
        """Segments on a line u = m: obstacle on both sides, or a pinch among its lattice points."""
        m = np.clip(u0, 0, self.lines.shape[0] - 1).astype(np.int64)
        lo, hi = np.minimum(v0, v1), np.maximum(v0, v1)
        jlo = np.floor(lo + _TOUCH).astype(np.int64)
        jhi = np.maximum(np.ceil(hi - _TOUCH).astype(np.int64) - 1, jlo - 1)
        inside = self.lines[m, np.clip(jhi + 2, 0, None)] - self.lines[m, np.clip(jlo + 1, 0, None)]
        plo, phi_ = np.ceil(lo - _TOUCH).astype(np.int64), np.floor(hi + _TOUCH).astype(np.int64)
        top = np.clip(phi_ + 1, 0, self.pinch_lines.shape[1] - 1)
        bottom = np.clip(plo, 0, self.pinch_lines.shape[1] - 1)
        pinched = self.pinch_lines[m, np.maximum(top, bottom)] - self.pinch_lines[m, bottom]
        return on_line & ((inside > 0) | (pinched > 0))
