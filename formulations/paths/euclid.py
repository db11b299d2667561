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
lattice; a pinch is never a bend, as the free quadrants there are convex). The visibility
graph over start, goal and those corners is searched with scipy's Dijkstra; visibility is
the exact vectorized ``Sight`` test.

Pruning (each step keeps the optimum): with ``U`` the length of a flyable path (the
octile-optimal grid path, greedily shortcut), a corner ``v`` with ``|s v| + |v g| > U``
and an edge ``u v`` with ``|s u| + |u v| + |v g| > U`` cannot be on a shortest path; and an
edge of a shortest path is tangent to the obstacle at each corner it ends in (its line
does not enter the corner's blocked quadrant).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from formulations.core.errors import SolverError
from formulations.core.grid import Grid
from formulations.paths.graph import PathResult, cell_centres, closed_cells, score, shortcut, validate_endpoints
from formulations.paths.exact import octile_path

#: Segments tested per vectorized visibility call, and their cap on segments x strips.
CHUNK = 20000
CHUNK_CELLS = 2_000_000
#: Points per segment of the quick sampled pre-tests of ``Sight`` (a coarse, then a fine pass).
SAMPLES = (16, 64)
#: Slack (cells) against rounding in the sight test. Nodes have half-integer coordinates,
#: so a segment either meets a lattice point exactly or misses it by >= 1 / (2 * span).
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
