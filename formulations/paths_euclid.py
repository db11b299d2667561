"""Euclidean lower bound: the shortest path among the blocked cells (MODEL.md sections 6, 8).

Every flyable path (a grid path or a grid-free polyline that touches no blocked cell)
keeps out of the blocked cells' interiors, so the length of the shortest curve that only
avoids those interiors (and stays in the map) is a lower bound on its length, hence on
its R = length + turn costs >= length (paper eq. 3). Status "bound"; ``R`` is None since
the bounding polyline grazes obstacle corners and is not itself flyable.

The shortest such curve is a polyline whose bends are convex corners of the merged
obstacles (the union of the blocked cells with the outside of the map): lattice points
with exactly one blocked cell among their four, or two diagonal ones (a pinch the curve
may pass through). These are exactly the convex vertices of the shapely
``unary_union`` of the cell boxes, read straight off the lattice. The visibility graph
over start, goal and those corners is searched with scipy's Dijkstra. Visibility is the
grid's exact open-cell test (``Grid.segments_hit(closed=False)``), vectorized in chunks.

Pruning (each step keeps the optimum): with ``U`` the length of a flyable path (the
octile-optimal grid path, greedily shortcut), a corner ``v`` with
``|s v| + |v g| > U`` and an edge ``u v`` with ``|s u| + |u v| + |v g| > U`` cannot be
on a shortest path; and an edge of a shortest path is tangent to the obstacles at each
corner it ends in (its line does not enter the blocked quadrants there).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from formulations.errors import SolverError
from formulations.grid import Grid
from formulations.paths import PathResult, cell_centres, closed_cells, score, shortcut, validate_endpoints
from formulations.paths_exact import octile_path

#: Segments tested per vectorized visibility call.
CHUNK = 20000
#: Slack (cells) against rounding in the open-cell test; errs on "free".
_TOUCH = 1e-9


@dataclass(frozen=True, kw_only=True)
class EuclidSettings:
    """No tunable parameters; ``phi`` is kept for the common planner signature (unused by the bound)."""

    phi: float = 2.0


def plan(grid: Grid, start, goal, *, settings: EuclidSettings | None = None, rng=None) -> PathResult:
    """Euclidean shortest-path length (status "bound", ``lower_bound = length``); ``rng`` unused."""
    settings = settings or EuclidSettings()
    started = time.perf_counter()
    start, goal = validate_endpoints(grid, start, goal)
    s, g = np.array(start) + 0.5, np.array(goal) + 0.5
    upper = upper_bound(grid, start, goal)
    corners, kinds = candidate_corners(grid, s, g, upper)
    nodes = np.vstack([s, g, corners])
    u, v = candidate_edges(nodes, np.concatenate([[0, 0], kinds]), upper)
    seen = ~OpenCells(grid).hits(nodes[u], nodes[v])
    u, v = u[seen], v[seen]
    w = np.hypot(*(nodes[u] - nodes[v]).T)
    graph = sparse.coo_matrix((w, (u, v)), shape=(len(nodes),) * 2).tocsr()
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=0, return_predecessors=True)
    if not np.isfinite(dist[1]):
        raise SolverError("euclid: goal not reached in the visibility graph although a grid path exists")
    order = [1]
    while order[-1] != 0:
        order.append(int(pred[order[-1]]))
    points = nodes[order[::-1]] * grid.cell
    length = score(grid, points, settings.phi).length
    return PathResult(
        planner="euclid", status="bound", R=None, length=length, turns=None, path=points,
        lower_bound=length, solve_time_s=time.perf_counter() - started,
    )


def upper_bound(grid: Grid, start, goal) -> float:
    """Length (cells) of a flyable path: the octile-optimal grid path, greedily shortcut."""
    centres = cell_centres(grid, octile_path(grid, start, goal)) / grid.cell
    return float(np.sum(np.hypot(*np.diff(shortcut(closed_cells(grid), centres), axis=0).T)))


def corner_kinds(grid: Grid) -> np.ndarray:
    """``kind[X, Y]`` for lattice point (X, Y): +1 or -1 if it is a convex obstacle corner, else 0.

    The sign is ``sx * sy`` of the blocked quadrant(s) (sx, sy = +-1 the side of the blocked
    cell); a pinch's two diagonal blocked cells share it. Outside the map counts as blocked.
    """
    b = np.pad(grid.blocked, 1, constant_values=True).astype(np.int8)
    ne, nw, se, sw = b[1:, 1:], b[:-1, 1:], b[1:, :-1], b[:-1, :-1]  # quadrants (+,+), (-,+), (+,-), (-,-)
    n_blocked = ne + nw + se + sw
    positive = (ne + sw == n_blocked) & (n_blocked >= 1)
    negative = (nw + se == n_blocked) & (n_blocked >= 1)
    single_or_pinch = (n_blocked == 1) | ((n_blocked == 2) & (positive | negative))
    return np.where(single_or_pinch, np.where(positive, 1, -1), 0).astype(np.int8)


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
    misses the blocked quadrants of that corner (kind 0, the endpoints, has no constraint).
    """
    to_start = np.hypot(*(nodes - nodes[0]).T)
    to_goal = np.hypot(*(nodes - nodes[1]).T)
    us, vs = [], []
    for rows in np.array_split(np.arange(len(nodes)), max(1, len(nodes) * len(nodes) // (4 * CHUNK * 50))):
        d = nodes[None, :, :] - nodes[rows, None, :]
        ends = np.minimum(to_start[rows, None] + to_goal[None, :], to_start[None, :] + to_goal[rows, None])
        turn = d[..., 0] * d[..., 1]
        ok = (ends + np.hypot(d[..., 0], d[..., 1]) <= _slack(upper))
        ok &= (kinds[rows, None] * turn <= 0) & (kinds[None, :] * turn <= 0)
        ok &= np.arange(len(nodes))[None, :] > rows[:, None]
        r, c = np.nonzero(ok)
        us.append(rows[r])
        vs.append(c)
    return np.concatenate(us), np.concatenate(vs)


def _slack(x: float) -> float:
    return x * (1 + 1e-9) + 1e-9


class OpenCells:
    """Vectorized exact test whether open segments (cell units, inside the map) enter the
    interior of a blocked cell. Touching edges or corners and running along grid lines is
    allowed (the bound's relaxation of MODEL.md section 6's no-corner-cutting rule).

    Each segment is swept along the axis it spans fewer grid lines on: strip ``i`` (column
    or row ``(i, i+1)``) holds a part of positive length whose other coordinate covers
    ``[lo, hi]``; its interior enters cells ``floor(lo) <= j <= ceil(hi) - 1`` of the
    strip, counted in O(1) by prefix sums along the strip. Rounding slack errs on "free",
    which keeps the bound valid.
    """

    def __init__(self, grid: Grid):
        padded = np.pad(grid.blocked, 1, constant_values=True)
        self.columns, self.column_lines = _strip_prefixes(padded)
        self.rows, self.row_lines = _strip_prefixes(padded.T)
        self.width, self.height = grid.width, grid.height

    def hits(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.asarray(a, float).reshape(-1, 2), np.asarray(b, float).reshape(-1, 2)
        hit = np.zeros(len(a), dtype=bool)
        by_columns = np.abs(b[:, 0] - a[:, 0]) <= np.abs(b[:, 1] - a[:, 1])
        sweeps = (
            (by_columns, (self.columns, self.column_lines), self.height, 0),
            (~by_columns, (self.rows, self.row_lines), self.width, 1),
        )
        for mask, prefix, n_across, axis in sweeps:
            index = np.flatnonzero(mask)
            u0, u1 = a[index, axis], b[index, axis]
            v0, v1 = a[index, 1 - axis], b[index, 1 - axis]
            swap = u0 > u1
            u0, u1 = np.where(swap, u1, u0), np.where(swap, u0, u1)
            v0, v1 = np.where(swap, v1, v0), np.where(swap, v0, v1)
            n_strips = (np.floor(u1) - np.floor(u0)).astype(np.int64) + 1
            order = np.argsort(n_strips)
            for chunk in np.array_split(order, max(1, -(-len(order) // CHUNK))):
                hit[index[chunk]] = _sweep_open(prefix, n_across, u0[chunk], v0[chunk], u1[chunk], v1[chunk], n_strips[chunk])
        return hit


def _strip_prefixes(padded: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Prefix counts along each padded strip of blocked cells, and of grid-line pieces with
    blocked cells on both sides (line u = m lies between padded strips m and m + 1)."""
    both = padded[:-1] & padded[1:]
    return tuple(
        np.concatenate([np.zeros((a.shape[0], 1), np.int32), np.cumsum(a, axis=1, dtype=np.int32)], axis=1)
        for a in (padded, both)
    )


def _sweep_open(prefixes, n_across, u0, v0, u1, v1, n_strips) -> np.ndarray:
    """OpenCells test of segments swept along u (see OpenCells), all strips at once.

    A segment lying on a grid line ``u = m`` is inside the obstacles where the cells on
    both sides of the line are blocked.
    """
    prefix, line_prefix = prefixes
    if len(u0) == 0:
        return np.zeros(0, dtype=bool)
    k = np.arange(int(n_strips.max()))[None, :]
    i = np.floor(u0)[:, None] + k
    du = (u1 - u0)[:, None]
    flat = du == 0
    ua = np.maximum(i, u0[:, None])
    ub = np.minimum(i + 1, u1[:, None])
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(flat, 0.0, (v1 - v0)[:, None] / du)
    va = np.where(flat, v0[:, None], v0[:, None] + (ua - u0[:, None]) * slope)
    vb = np.where(flat, v1[:, None], v0[:, None] + (ub - u0[:, None]) * slope)
    inside = np.where(flat, (i < u0[:, None]) & (u0[:, None] < i + 1), ub - ua > _TOUCH)
    inside &= k < n_strips[:, None]
    lo, hi = np.minimum(va, vb), np.maximum(va, vb)
    jlo = np.clip(np.floor(lo + _TOUCH), -1, n_across).astype(np.int64)
    jhi = np.clip(np.ceil(hi - _TOUCH) - 1, -1, n_across).astype(np.int64)
    strip = np.clip(i, -1, prefix.shape[0] - 2).astype(np.int64) + 1
    top = np.maximum(jhi, jlo - 1) + 2
    count = prefix[strip, top] - prefix[strip, jlo + 1]
    on_line = flat[:, 0] & (u0 == np.floor(u0))
    line = np.clip(u0, 0, line_prefix.shape[0] - 1).astype(np.int64)
    along = line_prefix[line, top[:, 0]] - line_prefix[line, jlo[:, 0] + 1]
    return np.any(inside & (count > 0), axis=1) | (on_line & (along > 0))
