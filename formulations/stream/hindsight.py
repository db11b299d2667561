"""The certified hindsight optimum of a stream (docs/model.md section 11): the best
trajectory when every batch is known in advance, and a proven lower bound.

The time-expanded grid
----------------------
Node ``(e, p)``: epoch e and a position p the UAV can hold in it: ``START`` (``q0``, while it
has not moved) or a free cell reachable by at most e + 1 moves (every action of
``formulations.stream.model``: a hover keeps the cell). Edges are the actions, from
``START`` only to the cells one move from ``c0``. A trajectory is a path through epochs
0..H-1, its cost ``J = sum_e [c(e, p_e) + f(p_{e-1} -> p_e)]`` with node cost
``c = S_h,e(p)`` (the method's objective, ``formulations.stream.nodes``) and edge cost
``f = eps E_fly`` (known exactly). ``J* = min J`` over every trajectory.

Node bounds
-----------
The nodes of epoch e are covered by the regions of a quadtree over its candidate cells
(``global_stop.Quadtree``), each with a lower bound ``b(R)`` on ``S*_e`` over R from
``global_stop.RegionBounder`` on epoch e's batch: the optimistic links of R's box
(a cell: its exact links), then the bounds of ``settings.bounds`` (``cheap``, then the
weak-duality ``dual`` at the budget prices of (0, 0), of the relaxation at the root's
links, and of the epoch's last solved node): ``b(R) <= S*_e(q) <= S_h,e(q)`` for every q of
R (the global stop's module doc proves it). A child region inherits its parent's bound,
so bounds only rise. ``START`` is bounded at its exact links the same way.

The lazy search
---------------
Optimistic node costs ``o(e, p) = S_h,e(p)`` if the node is solved, else the bound of the
leaf region holding p. A round: the least-cost path P under ``o`` (the dynamic programme
``shortest``); if every node of P is solved, stop; else each unsolved node of P has its
leaf region tightened by the next bound kind, split into its quadrants, or (a cell with
every bound) solved, the round's solves together (``Nodes.values``: parallel).

Proof that the answer is the exact ``J*``. ``o <= S_h`` node by node, so for every
trajectory Q its cost ``J(Q) >= o(Q)`` (the same sum with larger terms; floating-point
addition is monotone). The dynamic programme computes ``d_e(p) = min over predecessors of
d_{e-1}(p') + (o(e, p) + f(p' -> p))``, the path costs summed in epoch order exactly as
``model.stream_cost`` sums them, and monotone addition makes the least of these the least
over every path: ``o(P) <= o(Q)`` for every Q. At the stop every node of P is solved, so
``J(P) = o(P) <= o(Q) <= J(Q)``: P is a least-cost trajectory and ``J* = J(P)``, the same
float as the exhaustive dynamic programme over every node's ``S_h`` (what the tests check).
The search ends: a round that does not stop refines a leaf (each region is tightened at
most ``len(bounds) - 1`` times and split once) or solves a node (each at most once).

Lower bound. With ``l(e, p) = max(lower_bound of the method, leaf bound)`` at solved nodes
and the leaf bound elsewhere, ``l <= S*_e``, so the least path cost under ``l``,
``lower_bound``, is at most ``min_Q sum_e [S*_e(q_e) + f]``: no trajectory can cost less,
whatever method prices the nodes. It is below ``J*`` by at most the nodes' own certified
gaps along that path (``l`` and ``o`` differ only at solved nodes). ``status`` is
``optimal`` only when ``lower_bound`` certifies ``J*`` within the project's one tolerance
(``formulations.core.result.certified_status``: ``OPTIMALITY_TOLERANCE``), else ``feasible``.

Determinism. A round's nodes are the DP's (ties broken in a fixed order: hover, the moves of
``STEPS``, then a move out of ``START``), and every node is solved with the same seed, so
the trajectory, ``J*``, ``lower_bound`` and the nodes solved are the same for any number of
workers.

Time limit. The search stops at the deadline: the set-up checks it between epochs, a round
before every bound and every solve (a solve past it raises ``Expired``, a running solve at
its next progress callback). While no solved path spans the horizon, once the time left
would only just hold the solves of the optimistic path's unsolved nodes (twice their
expected time, ``must_finish``), it solves them at once, then goes on with the rounds. The
answer is then the least-cost path over the solved nodes alone (``J`` None when none spans
the horizon), with the valid ``lower_bound`` (the bound of an epoch the set-up did not reach
is 0: ``S >= 0``) and status ``time_limit``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from formulations.core.deadline import NEVER, Deadline, Expired, earliest
from formulations.core.errors import InputError
from formulations.core.model import links
from formulations.core.result import Stopwatch, certified_status
from formulations.mission.global_stop import GlobalSettings, Quadtree, RegionBounder, box_links
from formulations.paths.graph import STEPS
from formulations.stream.model import START, Stream, StreamResult, trajectory_result
from formulations.stream.nodes import Nodes

#: Largest ``H x`` (cells within H moves of the start) the search holds (four float arrays).
MAX_NODES = 10_000_000
#: Under a deadline, the optimistic path's nodes are all solved once the time left is below
#: this many times their expected solve time (``Search.must_finish``); the expected time of
#: a solve before any was timed.
FINISH_SAFETY = 2.0
FIRST_SOLVE_S = 1.0
#: Dynamic programmes the search runs once its deadline has passed: the optimistic path of
#: the round it was starting, then the lower bound's and the answer's (``solve``).
FINAL_DPS = 3
#: DP predecessor codes: 0 hover, 1 + k a move along ``STEPS[k]``, 9 + k that move out of ``START``.
FROM_START = 1 + len(STEPS)


@dataclass(frozen=True, kw_only=True)
class HindsightSettings(GlobalSettings):
    """The global stop's region settings (``GlobalSettings``: ``bounds``, tried in this order,
    ``n_levels``, ``n_dual_levels``), which bound every epoch's nodes here, and
    ``termination.time_limit`` (s): the whole search."""


def shift(values: np.ndarray, dx: int, dy: int, fill) -> np.ndarray:
    """``out[x + dx, y + dy] = values[x, y]`` where both are inside the array, ``fill`` elsewhere."""
    out = np.full_like(values, fill)
    w, h = values.shape
    src_x, dst_x = slice(max(0, -dx), min(w, w - dx)), slice(max(0, dx), min(w, w + dx))
    src_y, dst_y = slice(max(0, -dy), min(h, h - dy)), slice(max(0, dy), min(h, h + dy))
    out[dst_x, dst_y] = values[src_x, src_y]
    return out


class Graph:
    """The time-expanded grid of a stream in the window of cells within H moves of ``c0``
    (``x0, y0`` its first cell): the move mask there, the candidate cells of every epoch,
    and the least-cost path under given node costs (``shortest``)."""

    def __init__(self, stream: Stream):
        self.stream, H = stream, stream.epochs
        cx, cy = stream.start_cell
        G_w, G_h = stream.grid.width, stream.grid.height
        self.x0, self.y0 = max(0, cx - H), max(0, cy - H)
        x1, y1 = min(G_w, cx + H + 1), min(G_h, cy + H + 1)
        self.shape = (x1 - self.x0, y1 - self.y0)
        if H * self.shape[0] * self.shape[1] > MAX_NODES:
            raise InputError(f"epochs: {H} epochs over the {self.shape[0]} x {self.shape[1]} cells within reach exceed "
                             f"{MAX_NODES} nodes; use fewer epochs or a coarser grid")
        self.mask = stream.mask[self.x0:x1, self.y0:y1]
        self.start = (cx - self.x0, cy - self.y0)
        self.start_moves = [k for k in range(len(STEPS)) if stream.mask[cx, cy, k]]
        self.candidates = self._reach()

    def _reach(self) -> np.ndarray:
        """``reach[e]``: the cells the UAV can be at in epoch e (at most e + 1 moves)."""
        reach = np.zeros((self.stream.epochs, *self.shape), dtype=bool)
        first = np.zeros(self.shape, dtype=bool)
        for k in self.start_moves:
            first[self.start[0] + STEPS[k, 0], self.start[1] + STEPS[k, 1]] = True
        reach[0] = first
        for e in range(1, len(reach)):
            reach[e] = reach[e - 1]
            for k, (dx, dy) in enumerate(STEPS.tolist()):
                reach[e] |= shift(reach[e - 1] & self.mask[:, :, k], dx, dy, False)
        return reach

    @property
    def n_reachable(self) -> int:
        """Every (epoch, position) node: the candidate cells and ``START`` in every epoch."""
        return int(self.candidates.sum()) + self.stream.epochs

    def cell(self, wx: int, wy: int) -> tuple[int, int]:
        """The grid cell of window cell (wx, wy)."""
        return self.x0 + wx, self.y0 + wy

    def shortest(self, cost: np.ndarray, start_cost: np.ndarray) -> tuple[float, np.ndarray]:
        """The least ``J`` over every trajectory under node costs ``cost[e]`` (window cells)
        and ``start_cost[e]`` (``START``), and its positions ``(H, 2)`` (module doc)."""
        s = self.stream
        dp = np.full(self.shape, np.inf)
        at_start = 0.0
        pred = np.zeros((s.epochs, *self.shape), dtype=np.int8)
        for e in range(s.epochs):
            node = cost[e]
            options = np.empty((1 + len(STEPS), *self.shape))
            options[0] = dp + (node + s.hover_flight)
            for k, (dx, dy) in enumerate(STEPS.tolist()):
                options[1 + k] = shift(np.where(self.mask[:, :, k], dp, np.inf), dx, dy, np.inf) + (node + s.move_flight[k])
            best = options.min(axis=0)
            pred[e] = options.argmin(axis=0)
            for k in self.start_moves:
                t = (self.start[0] + STEPS[k, 0], self.start[1] + STEPS[k, 1])
                value = at_start + (node[t] + s.start_flight[k])
                if value < best[t]:
                    best[t], pred[e][t] = value, FROM_START + k
            at_start = at_start + (start_cost[e] + s.hover_flight)
            dp = best
        flat = int(np.argmin(dp))
        if at_start <= dp.flat[flat]:
            return at_start, np.tile(START, (s.epochs, 1))
        return float(dp.flat[flat]), self._walk_back(pred, np.unravel_index(flat, self.shape))

    def _walk_back(self, pred: np.ndarray, end) -> np.ndarray:
        cells = np.tile(START, (self.stream.epochs, 1))
        x, y = int(end[0]), int(end[1])
        for e in range(self.stream.epochs - 1, -1, -1):
            cells[e] = self.cell(x, y)
            code = int(pred[e][x, y])
            if code >= FROM_START:
                break
            if code > 0:
                x, y = x - int(STEPS[code - 1, 0]), y - int(STEPS[code - 1, 1])
        return cells


class Epoch:
    """One epoch's nodes: the leaf regions of its quadtree (``leaf``, ``regions``), their
    bounds on the candidate cells (``bound``), and the ``START`` node's bound and level."""

    def __init__(self, graph: Graph, epoch: int, settings: HindsightSettings, deadline: Deadline):
        stream = graph.stream
        self.graph, self.epoch, self.kinds = graph, epoch, settings.bounds
        self.batch = stream.batch(epoch)
        self.tree = Quadtree(graph.candidates[epoch], np.zeros(graph.shape, dtype=np.int64),
                             height=stream.grid.height, origin=(graph.x0, graph.y0))
        root = self.tree.root()
        root_link = links(self.batch) if root is None else box_links(self.batch, root)
        self.bounder = RegionBounder(self.batch, settings, root_link, deadline)
        self.leaf = np.full(graph.shape, -1, dtype=np.int64)
        self.bound = np.full(graph.shape, np.inf)
        self.regions = []
        if root is not None:
            self._add(self.bounded(root, 0))
        self.start_level = 0
        self.start_bound = self.bounder.at(self.kinds[0], links(self.batch))

    def bounded(self, region, level: int):
        """``region`` tightened by bound kind ``level`` (never below its inherited bound)."""
        return replace(region, bound=max(region.bound, self.bounder(self.kinds[level], region)), level=level)

    def _box(self, region):
        g = self.graph
        return slice(region.x0 - g.x0, region.x1 - g.x0), slice(region.y0 - g.y0, region.y1 - g.y0)

    def _set(self, index: int, region) -> None:
        bx, by = self._box(region)
        mine = self.graph.candidates[self.epoch][bx, by]
        self.bound[bx, by][mine] = region.bound
        self.leaf[bx, by][mine] = index

    def _add(self, region) -> None:
        self.regions.append(region)
        self._set(len(self.regions) - 1, region)

    def refine(self, wx: int, wy: int) -> bool:
        """Refine the leaf holding window cell (wx, wy): the next bound kind, or its
        quadrants; False when it is a cell with every bound (it must be solved)."""
        index = int(self.leaf[wx, wy])
        region = self.regions[index]
        if region.level + 1 < len(self.kinds):
            self.regions[index] = self.bounded(region, region.level + 1)
            self._set(index, self.regions[index])
        elif not region.is_cell:
            children = [self.bounded(child, 0) for child in self.tree.children(region)]
            self.regions[index] = children[0]
            self._set(index, children[0])
            for child in children[1:]:
                self._add(child)
        else:
            return False
        return True

    def refine_start(self) -> bool:
        """Tighten the ``START`` node's bound; False when every kind is done."""
        if self.start_level + 1 >= len(self.kinds):
            return False
        self.start_level += 1
        self.start_bound = max(self.start_bound, self.bounder.at(self.kinds[self.start_level], links(self.batch)))
        return True


class Search:
    """The lazy search of the module doc over one stream's nodes."""

    def __init__(self, stream: Stream, nodes: Nodes, settings: HindsightSettings, deadline: Deadline):
        self.stream, self.nodes, self.settings, self.deadline = stream, nodes, settings, deadline
        self.graph = Graph(stream)
        H, shape = stream.epochs, self.graph.shape
        self.objective = np.full((H, *shape), np.nan)
        self.method_bound = np.full((H, *shape), -np.inf)
        self.start_objective = np.full(H, np.nan)
        self.start_method_bound = np.full(H, -np.inf)
        self.epochs = []
        for e in range(H):
            if deadline.expired():
                break
            self.epochs.append(Epoch(self.graph, e, settings, deadline))
        self.rounds = 0
        self.has_answer = False

    @property
    def set_up(self) -> bool:
        """Whether every epoch's regions were bounded before the deadline."""
        return len(self.epochs) == self.stream.epochs

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The leaf bounds of every node: ``(H, w, h)`` and ``START``'s ``(H,)``; 0 (``S >= 0``)
        in the epochs the deadline left unbounded."""
        missing = self.stream.epochs - len(self.epochs)
        cells = [ep.bound for ep in self.epochs] + [np.zeros(self.graph.shape)] * missing
        return np.stack(cells), np.array([ep.start_bound for ep in self.epochs] + [0.0] * missing)

    def optimistic(self) -> tuple[np.ndarray, np.ndarray]:
        """``o``: the objective where solved, else the leaf bound."""
        cells, start = self.bounds()
        return (np.where(np.isnan(self.objective), cells, self.objective),
                np.where(np.isnan(self.start_objective), start, self.start_objective))

    def certified(self) -> tuple[np.ndarray, np.ndarray]:
        """``l``: the larger of the method's bound and the leaf bound where solved, else the leaf bound."""
        cells, start = self.bounds()
        return (np.where(np.isnan(self.objective), cells, np.maximum(cells, self.method_bound)),
                np.where(np.isnan(self.start_objective), start, np.maximum(start, self.start_method_bound)))

    def solved_only(self) -> tuple[np.ndarray, np.ndarray]:
        """The objectives of the solved nodes, +inf elsewhere (the incumbent of a cut search)."""
        return np.nan_to_num(self.objective, nan=np.inf), np.nan_to_num(self.start_objective, nan=np.inf)

    def run(self, callback=None) -> tuple[np.ndarray, bool]:
        """Rounds until the optimistic path is solved (True) or the deadline (False), and the
        last optimistic path. The deadline is checked before every bound and every solve
        (a solve past it raises ``Expired``), so the search ends at it. While no solved path
        spans the horizon and what is left of the deadline would only just hold the solves of
        the optimistic path's unsolved nodes (``must_finish``), they are solved at once, so a
        cut search has a trajectory to answer; the rounds then go on with the time left."""
        if not self.set_up:
            return self.graph.shortest(*self.optimistic())[1], False
        while True:
            _, path = self.graph.shortest(*self.optimistic())
            if self.deadline.expired():
                return path, False
            todo = [(e, tuple(c)) for e, c in enumerate(path.tolist()) if not self.is_solved(e, tuple(c))]
            if not todo:
                return path, True
            finish = not self.has_answer and self.must_finish(len(todo))
            try:
                self.solve(todo if finish else self.refined(todo))
            except Expired:
                return path, False
            self.has_answer = self.has_answer or finish
            self.rounds += 1
            if callback is not None:
                callback(self)

    def refined(self, todo: list[tuple]) -> list[tuple]:
        """Refine the leaf of each node of ``todo`` (``refine``); the nodes left to solve (a
        cell with every bound). ``Expired`` once the deadline has passed."""
        unsolvable = []
        for epoch, cell in todo:
            self.deadline.tick()
            if not self.refine(epoch, cell):
                unsolvable.append((epoch, cell))
        return unsolvable

    def must_finish(self, n_unsolved: int) -> bool:
        """Whether the deadline leaves less than ``FINISH_SAFETY`` times the time ``n_unsolved``
        solves take on the workers (at the median wall time of the nodes solved so far,
        ``FIRST_SOLVE_S`` before any)."""
        left = self.deadline.remaining()
        if left is None:
            return False
        times = [v.solve_time_s for v in self.nodes.known.values()]
        per_node = float(np.median(times)) if times else FIRST_SOLVE_S
        return left < FINISH_SAFETY * math.ceil(n_unsolved / max(self.nodes.jobs, 1)) * per_node

    def is_solved(self, epoch: int, cell) -> bool:
        if cell == START:
            return not np.isnan(self.start_objective[epoch])
        return not np.isnan(self.objective[epoch][self.window(cell)])

    def window(self, cell) -> tuple[int, int]:
        return cell[0] - self.graph.x0, cell[1] - self.graph.y0

    def refine(self, epoch: int, cell) -> bool:
        if cell == START:
            return self.epochs[epoch].refine_start()
        return self.epochs[epoch].refine(*self.window(cell))

    def solve(self, todo: list[tuple]) -> None:
        """Solve the nodes ``todo`` together and learn each epoch's budget prices."""
        for (e, cell), value in zip(todo, self.nodes.values(todo)):
            if cell == START:
                self.start_objective[e], self.start_method_bound[e] = value.objective, value.lower_bound
            else:
                w = self.window(cell)
                self.objective[e][w], self.method_bound[e][w] = value.objective, value.lower_bound
            if math.isfinite(value.lam) and math.isfinite(value.mu):
                self.epochs[e].bounder.learn_prices(value.lam, value.mu)


def search_deadline(stream: Stream, end: Deadline) -> Deadline:
    """The deadline of the search and of its node solves when the whole call must end by
    ``end``: earlier by the work after the search (``FINAL_DPS`` dynamic programmes over this
    stream's time-expanded grid, one timed here, times ``FINISH_SAFETY``). ``end`` itself
    when it is no limit."""
    if end.at is None:
        return end
    clock = Stopwatch()
    graph = Graph(stream)
    graph.shortest(np.zeros((stream.epochs, *graph.shape)), np.zeros(stream.epochs))
    return end.earlier(FINISH_SAFETY * FINAL_DPS * clock.elapsed())


def solve(stream: Stream, nodes: Nodes, *, settings: HindsightSettings | None = None, callback=None,
          deadline: Deadline = NEVER) -> StreamResult:
    """``J*``, its trajectory and the proven ``lower_bound`` (module doc). ``nodes`` prices
    the nodes (its method, seed, workers and store); the search stops at the earlier of
    ``deadline`` and ``search_deadline(settings.termination.time_limit)``, and the node
    solves at ``nodes``' own deadline (give them the same, as ``uavfog stream`` does);
    ``callback(search)`` after every round."""
    clock = Stopwatch()
    settings = settings or HindsightSettings()
    if settings.termination.time_limit is not None:
        deadline = earliest(deadline, search_deadline(stream, Deadline(settings.termination.time_limit)))
    search = Search(stream, nodes, settings, deadline)
    path, finished = search.run(callback)
    lower, _ = search.graph.shortest(*search.certified())
    if finished:
        J, cells = search.graph.shortest(*search.optimistic())
        status, message = certified_status(J, lower)
    else:
        J, cells = search.graph.shortest(*search.solved_only())
        status, message = "time_limit", "the time limit cut the hindsight search: the best trajectory over the nodes solved by then, lower_bound valid"
    values = nodes.values(list(enumerate(map(tuple, cells.tolist())))) if math.isfinite(J) else None
    return trajectory_result(stream, path if values is None else cells, values, nodes=nodes, policy="hindsight",
                             status=status, message=message, lower_bound=float(lower),
                             n_reachable=search.graph.n_reachable, exact=finished, solve_time_s=clock.elapsed())
