"""Exact grid planner: the minimum of R over 8-connected grid paths (docs/model.md section 6).

R of a grid path (paper eq. 3) is ``sum of step lengths + sum over turns (theta/180)^phi``.
It is not additive over cells, but it is over moves once the heading is part of the
state: the graph has a node per (cell, heading of the move that entered it), 8 headings,
and an edge ``(c, h) -> (c + step[h'], h')`` for every move allowed by the
no-corner-cutting rule, weighted ``|step[h']| + (theta(h, h') / 180)^phi`` (the model's
value of the three-point polyline minus its first leg). The first move pays no turn: the
search starts from all 8 heading states of the start cell at once (``min_only``), and the
one whose heading equals the first move's enters it for free. The shortest path in this
graph is the R-optimal walk, and that walk is simple: cutting a loop that returns to a
cell removes at least 2 cells of length and changes one turn whose cost is at most 1, so
U-turns (theta = 180) are left out of the graph.

Pruning (exact): with ``U`` = R of the octile-optimal path (an upper bound on the optimum)
and ``d_s``, ``d_g`` the octile distances from start and goal, a path through cell c has
``R >= length >= d_s(c) + d_g(c)``, so the heading graph is built only over the cells with
``d_s + d_g <= U``: a thin corridor around the near-shortest paths.

``octile=True`` drops the turns: plain shortest 8-connected path over cells with steps 1
and sqrt 2, Moving AI's ``optimalLength``.

Time limit (``termination.time_limit``, seconds for the whole call): the search's phases are compiled
calls that cannot be cut, so the deadline is checked between them. The octile-optimal path
(A*) comes first and is the answer so far; the heading search starts only when it is
predicted to end in time (``HEADING_COST`` times the corridor search before it), else the
octile path is returned with status ``time_limit`` (and an empty path when the limit passed
before A* ended). Compiling the A* kernel (once per install, ``COMPILE_S``) cannot be cut:
below that limit, with the kernel not in numba's cache yet, the call is refused up front.

Graphs are built vectorized, straight in CSR order (no sort). The cell graph is cached
per grid; octile queries run A* on it (``octile_path``: a numba-compiled kernel, compiled
once and cached on disk), the heading graph is built per query over the corridor (its
construction is part of every query's time) and searched with scipy's compiled Dijkstra.
"""

from __future__ import annotations

import heapq
import time
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from formulations.core.cache import refuse_unless_compiled
from formulations.core.deadline import NEVER, Deadline
from formulations.core.grid import Grid
from formulations.core.jit import njit
from formulations.core.model import trajectory_value
from formulations.core.scenario import RANGES
from formulations.core.settings import Settings, setting
from formulations.core.termination import TIMED, Termination
from formulations.paths.graph import (
    STEP_LENGTHS,
    STEPS,
    PathResult,
    cell_centres,
    move_mask,
    no_path,
    path_result,
    score,
    validate_endpoints,
)

if TYPE_CHECKING:
    from scipy import sparse

N_HEADINGS = len(STEPS)


#: Seconds to compile the A* kernel on a cold cache (measured about 3 s on 2 cores, 2026): a
#: time limit below this with the kernel not cached is refused (module doc "Time limit").
COMPILE_S = 6.0
#: The heading search (its graph and Dijkstra) in units of the corridor's two-source
#: Dijkstra just before it, a margin over the measured ratio (0.1-0.9 on the Moving AI
#: street maps, 256 to 1024 cells a side): it starts only if that much time is left.
HEADING_COST = 2.0


@dataclass(frozen=True, kw_only=True)
class ExactPathSettings(Settings):
    """``octile``: minimize pure 8-connected length (no turn cost); ``phi``: turn exponent of R;
    ``termination.time_limit``: seconds for the whole call (module doc), None for none."""

    octile: bool = setting(False)
    phi: float = setting(2.0, RANGES["phi"])
    termination: Termination = setting(Termination(), uses=TIMED)


_CELL_GRAPHS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def cell_graph(grid: Grid) -> sparse.csr_matrix:
    """Octile graph over cells ``x * height + y``: 8-neighbour moves without corner cutting."""
    if grid not in _CELL_GRAPHS:
        mask = move_mask(grid).reshape(-1, N_HEADINGS)
        rows, heads = np.nonzero(mask)
        _CELL_GRAPHS[grid] = _csr(mask.sum(axis=1), rows + _offsets(grid)[heads], STEP_LENGTHS[heads], mask.shape[0])
    return _CELL_GRAPHS[grid]


def heading_graph(grid: Grid, phi: float, cells: np.ndarray) -> sparse.csr_matrix:
    """Graph over states ``k * 8 + heading`` of the free cells ``cells[k]`` (flat indices);
    its path weights are R (module docstring). Moves leaving ``cells`` are dropped."""
    weights = move_weights(phi)
    index = np.full(grid.width * grid.height, -1, dtype=np.int64)
    index[cells] = np.arange(len(cells))
    moves = move_mask(grid).reshape(-1, N_HEADINGS)[cells]
    neighbour = np.where(moves, index[np.where(moves, cells[:, None] + _offsets(grid), 0)], -1)
    moves &= neighbour >= 0
    out = moves[:, None, :] & np.isfinite(weights)[None, :, :]  # (cell, h, h')
    flat = np.flatnonzero(out)
    cell, pair = np.divmod(flat, N_HEADINGS * N_HEADINGS)
    new_heading = pair % N_HEADINGS
    targets = neighbour[cell, new_heading] * N_HEADINGS + new_heading
    return _csr(out.sum(axis=2).reshape(-1), targets, weights.reshape(-1)[pair], len(cells) * N_HEADINGS)


def move_weights(phi: float) -> np.ndarray:
    """``w[h, h']`` = R of a move along h' after one along h, minus the first leg (paper eq. 3).

    Computed by the model on the polyline ``-step[h], 0, step[h']``; U-turns are inf.
    """
    w = np.full((N_HEADINGS, N_HEADINGS), np.inf)
    for h in range(N_HEADINGS):
        for h2 in range(N_HEADINGS):
            if (h2 - h) % N_HEADINGS != N_HEADINGS // 2:
                value = trajectory_value([-STEPS[h], (0, 0), STEPS[h2]], phi=phi)
                w[h, h2] = value.R - STEP_LENGTHS[h]
    return w


def _offsets(grid: Grid) -> np.ndarray:
    """Flat-index offset of each heading's move."""
    return STEPS[:, 0] * grid.height + STEPS[:, 1]


def _csr(row_counts, indices, data, n) -> sparse.csr_matrix:
    """A CSR matrix from entries already in row order."""
    from scipy import sparse

    indptr = np.concatenate([[0], np.cumsum(row_counts)]).astype(np.int64)
    return sparse.csr_matrix((np.asarray(data, float), np.asarray(indices, np.int32), indptr), shape=(n, n))


def octile_distances(grid: Grid, sources, *, limit: float = np.inf) -> np.ndarray:
    """Octile distance from each source cell to every cell: array (len(sources), width, height).

    inf where unreachable (or beyond ``limit``). The graph is symmetric, so this is also
    the distance *to* the sources.
    """
    from scipy.sparse import csgraph

    src = np.asarray(sources, dtype=np.int64).reshape(-1, 2)
    idx = src[:, 0] * grid.height + src[:, 1]
    dist = csgraph.dijkstra(cell_graph(grid), indices=idx, limit=limit)
    return dist.reshape(len(src), grid.width, grid.height)


def plan(grid: Grid, start, goal, *, settings: ExactPathSettings | None = None, rng=None) -> PathResult:
    """The exact optimum (status "optimal") of R, or of octile length with ``settings.octile``.

    ``rng`` is accepted for the common planner signature and unused (deterministic).
    """
    settings = settings or ExactPathSettings()
    started = time.perf_counter()
    deadline = Deadline(settings.termination.time_limit)
    start, goal = validate_endpoints(grid, start, goal)
    refuse_unless_compiled("exact", settings.termination.time_limit, COMPILE_S, _astar)
    cell_graph(grid)
    if deadline.expired():
        return no_path("exact", status="time_limit", started=started,
                       message="the time limit passed while the cell graph was built: no path")
    cells = octile_path(grid, start, goal)
    if not settings.octile:
        upper_bound = score(grid, cell_centres(grid, cells), settings.phi).R
        turned = heading_path(grid, start, goal, settings.phi, upper_bound=upper_bound, deadline=deadline)
        if turned is None:
            return path_result(grid, cell_centres(grid, cells), planner="exact", status="time_limit", phi=settings.phi,
                               started=started, message="the time limit left no room for the heading search: "
                                                        "the octile-optimal path, not proven R-optimal")
        cells = turned
    status = "time_limit" if deadline.expired() else "optimal"
    return path_result(grid, cell_centres(grid, cells), planner="exact", status=status, phi=settings.phi, started=started)


def octile_path(grid: Grid, start, goal) -> np.ndarray:
    """Cells of a shortest octile path from start to goal (both reachable, validated).

    A* on the cell graph with the octile heuristic ``h = max(dx, dy) + (sqrt 2 - 1)
    min(dx, dy)``: it is the exact distance on the obstacle-free 8-connected grid, so it
    never overestimates and is consistent (``h(u) <= w(u, v) + h(v)`` on every move), and
    A* with a closed set returns a shortest path (Hart, Nilsson, Raphael 1968).
    """
    g = cell_graph(grid)
    nodes = _astar(g.indptr, g.indices, g.data, grid.height, _flat(grid, start), _flat(grid, goal))
    if len(nodes) == 0:
        raise AssertionError("octile_path needs validated, mutually reachable endpoints")
    return _xy(grid, nodes)


@njit(cache=True)
def _astar(indptr, indices, data, height, source, target):  # pragma: no cover - compiled
    """A* over a CSR graph of cells ``x * height + y`` (see ``octile_path``); [] if unreachable."""
    n = len(indptr) - 1
    dist = np.full(n, np.inf)
    pred = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    tx, ty = target // height, target % height
    dist[source] = 0.0
    heap = [(_octile(source // height - tx, source % height - ty), source)]
    while len(heap) > 0:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        closed[u] = True
        if u == target:
            break
        for k in range(indptr[u], indptr[u + 1]):
            v = indices[k]
            d = dist[u] + data[k]
            if not closed[v] and d < dist[v]:
                dist[v] = d
                pred[v] = u
                heapq.heappush(heap, (d + _octile(v // height - tx, v % height - ty), np.int64(v)))
    if not closed[target]:
        return np.zeros(0, dtype=np.int64)
    count = 1
    node = target
    while node != source:
        node = pred[node]
        count += 1
    out = np.empty(count, dtype=np.int64)
    node = target
    for i in range(count - 1, -1, -1):
        out[i] = node
        node = pred[node]
    return out


@njit(cache=True, inline="always")
def _octile(dx, dy):  # pragma: no cover - compiled
    dx, dy = abs(dx), abs(dy)
    return max(dx, dy) + (np.sqrt(2.0) - 1.0) * min(dx, dy)


def heading_path(grid: Grid, start, goal, phi: float, *, upper_bound: float, deadline: Deadline = NEVER) -> np.ndarray | None:
    """Cells of an R-optimal grid path, given ``upper_bound`` >= the optimum (module docstring);
    None when the heading search is not predicted to end by ``deadline`` (module doc "Time limit")."""
    from scipy.sparse import csgraph

    limit = upper_bound * (1 + 1e-9) + 1e-9
    clock = time.perf_counter()
    from_start, from_goal = csgraph.dijkstra(cell_graph(grid), indices=[_flat(grid, start), _flat(grid, goal)], limit=limit)
    left = deadline.remaining()
    if left is not None and HEADING_COST * (time.perf_counter() - clock) > left:
        return None
    corridor = np.flatnonzero(from_start + from_goal <= limit)
    k_start, k_goal = np.searchsorted(corridor, [_flat(grid, start), _flat(grid, goal)])
    sources = k_start * N_HEADINGS + np.arange(N_HEADINGS)
    dist, pred, _ = csgraph.dijkstra(
        heading_graph(grid, phi, corridor), indices=sources, min_only=True, return_predecessors=True, limit=limit
    )
    goal_states = k_goal * N_HEADINGS + np.arange(N_HEADINGS)
    states = _walk_back(pred, goal_states[np.argmin(dist[goal_states])])
    return _xy(grid, corridor[states // N_HEADINGS])


def _flat(grid: Grid, cell) -> int:
    return int(cell[0]) * grid.height + int(cell[1])


def _xy(grid: Grid, flat: np.ndarray) -> np.ndarray:
    return np.stack(np.divmod(flat, grid.height), axis=1)


def _walk_back(pred: np.ndarray, node: int) -> np.ndarray:
    """Nodes from the search's source to ``node`` along the predecessor array."""
    nodes = [int(node)]
    while pred[nodes[-1]] >= 0:
        nodes.append(int(pred[nodes[-1]]))
    return np.array(nodes[::-1], dtype=np.int64)
