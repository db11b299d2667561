"""Shared pieces of the trajectory planners (docs/model.md section 6, docs/interface.md "Planning a trajectory").

Every planner (``formulations.paths.exact``, ``formulations.paths.euclid``,
``heuristics.paths.ompl``, ``heuristics.paths.aco``) has the entry point
``plan(grid, start, goal, *, settings=None, rng=None) -> PathResult`` with integer cells
``start``/``goal`` = (x, y). This module holds the result type, the endpoint validation
(InputError / InfeasibleError, fast on 1024^2 maps), the 8-neighbour move table with the
no-corner-cutting rule, and the scoring of a polyline by the model's trajectory value.
"""

from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from formulations.core.errors import InfeasibleError, InputError
from formulations.core.grid import Grid
from formulations.core.model import TrajectoryValue, trajectory_value
from formulations.core.result import Result

#: The 8 headings, counter-clockwise from +x: (dx, dy) of one grid move.
STEPS = np.array([(1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)], dtype=np.int64)
#: Length of each move in cells (1 or sqrt 2).
STEP_LENGTHS = np.hypot(STEPS[:, 0], STEPS[:, 1])
#: Slack (cells) by which touching tests are widened against rounding; errs on "blocked".
_TOUCH = 1e-9


@dataclass(frozen=True, kw_only=True, eq=False)
class PathResult(Result):
    """A planner's answer; the fields of the ``plan`` JSON (docs/interface.md).

    ``path`` is an (n, 2) float array of points in the grid's length unit (cell centres for
    grid paths). ``R``, ``length`` and ``turns`` are re-scored by ``model.trajectory_value``
    (lengths in cells); ``R`` is None when the polyline is not a flyable path (the
    Euclidean bound). ``lower_bound`` is a proven lower bound on R of every obstacle-free
    path between the endpoints, or None. ``status`` and ``message``: ``Result``.
    """

    planner: str
    R: float | None
    length: float | None
    turns: int | None
    path: np.ndarray
    lower_bound: float | None
    solve_time_s: float
    seed: int | None = None
    iterations: int | None = None
    history: list[float] = field(default_factory=list)

    JSON_FIELDS: ClassVar[tuple] = ("planner", "status", "message", "R", "length", "turns", "path", "lower_bound",
                                    "solve_time_s", "seed", "iterations", "history")

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "path", np.asarray(self.path, dtype=float).reshape(-1, 2))


def score(grid: Grid, points, phi: float) -> TrajectoryValue:
    """Trajectory value R of a polyline in the grid's unit (paper eq. 3, docs/model.md section 6)."""
    return trajectory_value(points, phi=phi, unit=grid.cell)


def path_result(
    grid: Grid, points, *, planner: str, status: str, phi: float, started: float, lower_bound=None, **extra
) -> PathResult:
    """A PathResult for a flyable polyline, with R/length/turns from the model."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    value = score(grid, points, phi)
    return PathResult(
        planner=planner,
        status=status,
        R=value.R,
        length=value.length,
        turns=value.turns,
        path=points,
        lower_bound=lower_bound,
        solve_time_s=time.perf_counter() - started,
        **extra,
    )


def no_path(planner: str, *, status: str, started: float, lower_bound=None, **extra) -> PathResult:
    """A PathResult without a path (R, length and turns None, an empty ``path``): a planner
    stopped before it found one, with ``lower_bound`` where it has one."""
    return PathResult(planner=planner, status=status, R=None, length=None, turns=None, path=np.zeros((0, 2)),
                      lower_bound=lower_bound, solve_time_s=time.perf_counter() - started, **extra)


def as_cell(cell, name: str) -> tuple[int, int]:
    """An (x, y) integer cell from a pair; InputError naming ``name`` otherwise."""
    try:
        c = np.asarray(cell).reshape(-1)
        if len(c) != 2 or not np.all(np.equal(np.mod(c, 1), 0)):
            raise ValueError
        return int(c[0]), int(c[1])
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected an integer cell (x, y), got {cell!r}") from None


def validate_endpoints(grid: Grid, start, goal) -> tuple[tuple[int, int], tuple[int, int]]:
    """Check start and goal: inside the map and free (InputError), connected (InfeasibleError).

    Reachability under the no-corner-cutting rule equals 4-connectivity: a diagonal move
    needs both side cells free, and then the two 4-moves through a side cell exist too.
    """
    cells = {"start": as_cell(start, "start"), "goal": as_cell(goal, "goal")}
    for name, c in cells.items():
        if not grid.in_bounds(np.array(c)):
            raise InputError(f"{name} cell {c} is outside the {grid.width}x{grid.height} map")
        if grid.blocked[c]:
            raise InputError(f"{name} cell {c} is blocked")
    labels = components(grid)
    if labels[cells["start"]] != labels[cells["goal"]]:
        raise InfeasibleError(f"no path: goal cell {cells['goal']} is not reachable from start cell {cells['start']}")
    return cells["start"], cells["goal"]


_COMPONENTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def components(grid: Grid) -> np.ndarray:
    """4-connected component label of every free cell (0 on blocked cells); cached per grid."""
    if grid not in _COMPONENTS:
        from scipy import ndimage

        _COMPONENTS[grid] = ndimage.label(~grid.blocked)[0]
    return _COMPONENTS[grid]


def move_mask(grid: Grid) -> np.ndarray:
    """``mask[x, y, h]``: the move from free cell (x, y) along heading h stays on free cells
    and cuts no corner (a diagonal needs both side cells free; docs/model.md section 6)."""
    free = np.pad(~grid.blocked, 1, constant_values=False)
    w, h = grid.width, grid.height

    def shifted(dx, dy):
        return free[1 + dx : 1 + dx + w, 1 + dy : 1 + dy + h]

    here = shifted(0, 0)
    return np.stack([here & shifted(dx, dy) & shifted(dx, 0) & shifted(0, dy) for dx, dy in STEPS], axis=-1)


def cell_centres(grid: Grid, cells) -> np.ndarray:
    """Points of a grid path: the centres of its cells, in the grid's unit (docs/interface.md)."""
    return grid.centre(np.asarray(cells, dtype=np.int64).reshape(-1, 2))


class ClosedCells:
    """Exact test whether a segment (cell units) meets a closed blocked cell or leaves the map.

    Sweeping the axis along which the segment spans fewer grid lines: strip ``i`` (a
    column ``[i, i+1]``, or a row) holds a part of the segment whose other coordinate lies
    in ``[lo, hi]``, so the segment meets the closed cells ``j`` of that strip with
    ``ceil(lo) - 1 <= j <= floor(hi)``; a prefix count of blocked cells along each strip
    (the map padded by one blocked ring, as Python lists for speed inside OMPL's callbacks)
    answers each strip in O(1).
    """

    def __init__(self, grid: Grid):
        padded = np.pad(grid.blocked, 1, constant_values=True).astype(np.int64)
        self.columns = _prefix_lists(padded)
        self.rows = _prefix_lists(padded.T)
        self.width, self.height = grid.width, grid.height

    def hits(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        if abs(x1 - x0) <= abs(y1 - y0):
            return _sweep(self.columns, self.height, x0, y0, x1, y1)
        return _sweep(self.rows, self.width, y0, x0, y1, x1)


_CLOSED_CELLS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def closed_cells(grid: Grid) -> ClosedCells:
    """The grid's ClosedCells tester, cached per grid."""
    if grid not in _CLOSED_CELLS:
        _CLOSED_CELLS[grid] = ClosedCells(grid)
    return _CLOSED_CELLS[grid]


def _prefix_lists(padded: np.ndarray) -> list[list[int]]:
    """``p[i][k]`` = blocked cells among the first k of padded strip i."""
    return np.concatenate([np.zeros((padded.shape[0], 1), np.int64), np.cumsum(padded, axis=1)], axis=1).tolist()


def _sweep(prefix: list[list[int]], n_across: int, u0: float, v0: float, u1: float, v1: float) -> bool:
    """Closed-cell hit test of segment (u0, v0)-(u1, v1), strip by strip along u (see ClosedCells)."""
    if u0 > u1:
        u0, v0, u1, v1 = u1, v1, u0, v0
    du = u1 - u0
    slope = (v1 - v0) / du if du > 0 else 0.0
    for i in range(math.ceil(u0 - _TOUCH) - 1, math.floor(u1 + _TOUCH) + 1):
        if du > 0:
            va = v0 + (max(i, u0) - u0) * slope
            vb = v0 + (min(i + 1, u1) - u0) * slope
        else:
            va, vb = v0, v1
        lo, hi = (va, vb) if va <= vb else (vb, va)
        jlo = max(math.ceil(lo - _TOUCH) - 1, -1)
        jhi = min(math.floor(hi + _TOUCH), n_across)
        strip = prefix[i + 1]
        if strip[jhi + 2] - strip[jlo + 1]:
            return True
    return False


def shortcut(cells: ClosedCells, points: np.ndarray) -> np.ndarray:
    """Greedy shortcut: from each kept vertex jump to the farthest later vertex it sees (closed test)."""
    kept = [0]
    while kept[-1] < len(points) - 1:
        i = kept[-1]
        j = len(points) - 1
        while j > i + 1 and cells.hits(*points[i], *points[j]):
            j -= 1
        kept.append(j)
    return points[kept]


#: Segment pairs tested between two looks at ``tighten``'s deadline.
TIGHTEN_CHUNK = 64


def tighten(grid: Grid, points: np.ndarray, *, rounds: int = 4, n_points: int = 96,
            deadline: float = math.inf) -> np.ndarray:
    """Pull a flyable polyline (cell units) taut: each round spreads about ``n_points`` points
    along it and keeps the shortest sub-polyline through them whose every segment is
    flyable (exact closed test over all pairs, then a DAG shortest path). The result is
    never longer than the input and stays flyable. ``deadline`` (``time.perf_counter``
    time): checked every ``TIGHTEN_CHUNK`` pair tests; a round it cuts is dropped and the
    polyline of the rounds before is returned."""
    for _ in range(rounds):
        dense = _densify(points, n_points)
        i, j = np.triu_indices(len(dense), k=1)
        free = np.zeros(len(i), dtype=bool)
        for lo in range(0, len(i), TIGHTEN_CHUNK):
            if time.perf_counter() > deadline:
                return points
            k = slice(lo, lo + TIGHTEN_CHUNK)
            free[k] = ~grid.segments_hit(dense[i[k]] * grid.cell, dense[j[k]] * grid.cell, closed=True)
        free |= j == i + 1  # the polyline's own pieces are flyable
        best = _dag_shortest(dense, i[free], j[free])
        if _length(best) >= _length(points) * (1 - 1e-9):
            break
        points = best
    return points


def _densify(points: np.ndarray, n_points: int) -> np.ndarray:
    """The polyline with every segment split into pieces of at most ``length / n_points``."""
    step = _length(points) / n_points
    pieces = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        k = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        pieces.append(a + (b - a) * (np.arange(1, k + 1) / k)[:, None])
    return np.vstack(pieces)


def _dag_shortest(points: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Shortest path 0 -> last over the forward edges (i < j) given, by a DP in index order."""
    n = len(points)
    w = np.hypot(*(points[j] - points[i]).T)
    dist, pred = np.full(n, np.inf), np.zeros(n, dtype=np.int64)
    dist[0] = 0.0
    order = np.argsort(j, kind="stable")
    i, j, w = i[order], j[order], w[order]
    bounds = np.searchsorted(j, np.arange(n + 1))
    for v in range(1, n):
        lo, hi = bounds[v], bounds[v + 1]
        k = lo + int(np.argmin(dist[i[lo:hi]] + w[lo:hi]))
        dist[v], pred[v] = dist[i[k]] + w[k], i[k]
    path = [n - 1]
    while path[-1] != 0:
        path.append(int(pred[path[-1]]))
    return points[path[::-1]]


def _length(points: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
