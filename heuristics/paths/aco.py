"""ACO trajectory planning: the paper's Algorithm 2 on the 8-connected grid (docs/model.md sections 6, 8).

Ants walk from the start cell to the goal cell over 8-neighbour moves (a diagonal needs
both side cells free, docs/model.md section 6). Paper parameters (its algorithm table):
evaporation ``rho = 0.25``, initial pheromone ``PH0 = 3.8`` on every edge, heuristic
weight ``HV = 2.5`` (the exponent beta of the heuristic value), 200 iterations. Our
choices, which the paper leaves open:

- Pheromone lives on edges (cell, heading of the move), ``tau[c, h]``.
- An ant at cell ``c`` that entered it along heading ``h`` picks move ``h'`` with
  probability ``tau[c, h']^alpha * eta^beta`` (``alpha = 1``) among the free neighbours it
  has not visited yet, so the paper's "choose again while the next cell is an obstacle"
  loop becomes one bounded draw. The heuristic value is
  ``eta = 1 / (1 + excess)``, ``excess = w(h, h') + d(next) - d(c) >= 0``: ``w`` is the
  move's share of R (step length plus the turn cost (theta/180)^phi, from the model) and
  ``d`` the exact octile distance to the goal, computed once by one Dijkstra.
- Dead end (no unvisited free neighbour): the ant backtracks to the previous cell of its
  path, the dead cell stays visited. Every ant thus does a randomized depth-first search,
  reaches the goal within ``2 * n_free`` steps, and its path is simple (loop-erased by
  construction).
- Each ant's R is the model's trajectory value of its path (paper eq. 3). Update per
  iteration (Ant System with an elitist ant): ``tau <- (1 - rho) tau``, then every ant
  adds ``Q / R_k`` to its edges and the best-so-far ant adds ``Q / R_best`` once more;
  ``Q`` = the octile distance start-goal, so a deposit is about 1. Pheromone is kept in
  ``[tau_min, inf)``, ``tau_min = PH0 * min_ratio``, so no edge becomes unselectable.
- Ants of an iteration walk simultaneously (numpy, one step of all ants at a time).
- The move weights are computed as products while they stay in float range (the
  settings' ranges keep them there); an ant's row whose products overflow or all
  underflow is computed from their logarithms relative to its largest weight (the same
  proportions), so an ant with a free neighbour always draws one of them.

Time limit (``termination.time_limit``, seconds for the whole call): the walk looks at the deadline
before every step; when it has passed, the ants still walking are dropped and the run
answers the best path of the ants that arrived (this iteration's included), status
``time_limit``, or no path when none did. Between iterations the colony stops when another
iteration as long as the last would end past the deadline.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from formulations.core.deadline import NEVER, Deadline
from formulations.core.grid import Grid
from formulations.core.ranges import Range
from formulations.core.scenario import RANGES
from formulations.core.settings import Settings, setting
from formulations.core.termination import BUDGETED, Termination
from formulations.paths.graph import (STEP_LENGTHS, STEPS, PathResult, cell_centres, move_mask, no_path, path_result, score,
                                      validate_endpoints)
from formulations.core.result import make_rng
from formulations.paths.exact import move_weights, octile_distances

#: Heading index of "no move yet" (the first move pays no turn).
NO_HEADING = len(STEPS)


@dataclass(frozen=True, kw_only=True)
class AcoSettings(Settings):
    """Paper: ``rho``, ``ph0``, ``heuristic_weight`` (beta), ``termination.max_iterations``
    (its 200 iterations). Ours: ``n_ants``, ``alpha`` (pheromone exponent), ``min_ratio``
    (pheromone floor / PH0), ``phi`` (R), ``termination.time_limit`` (s, the whole call,
    module doc: status ``time_limit`` when it stops the colony). ``heuristic_weight`` is at
    least 1: below it the ants' walks approach random depth-first searches, whose length
    grows with the map's free cells, not with the path; ``ph0`` in [1e-3, 1e6] and
    ``min_ratio`` at least 1e-6 keep ``tau^alpha eta^beta`` a finite, non-zero float (a zero
    weight on every move broke the walk)."""

    n_ants: int = setting(20, Range(lo=1, hi=10_000, integer=True), scales="cells")
    termination: Termination = setting(Termination(max_iterations=200), uses=BUDGETED, needs=("max_iterations",))
    rho: float = setting(0.25, Range(lo=0.0, hi=1.0))
    ph0: float = setting(3.8, Range(lo=1e-3, hi=1e6))
    heuristic_weight: float = setting(2.5, Range(lo=1.0, hi=20.0))
    alpha: float = setting(1.0, Range(lo=0.0, hi=10.0))
    min_ratio: float = setting(0.01, Range(lo=1e-6, hi=1.0))
    phi: float = setting(2.0, RANGES["phi"])


@dataclass(frozen=True)
class _Colony:
    """The walk's fixed data over flat cell indices ``x * height + y``."""

    moves: np.ndarray  # (n_cells, 8) bool: move allowed
    neighbour: np.ndarray  # (n_cells, 8) int: target cell (the cell itself where not allowed)
    to_goal: np.ndarray  # (n_cells,) octile distance to the goal
    move_cost: np.ndarray  # (9, 8): R share of move h' after heading h (row 8: first move)
    start: int
    goal: int


def plan(grid: Grid, start, goal, *, settings: AcoSettings | None = None, rng=None) -> PathResult:
    """Run Algorithm 2; status "feasible", the best path found, ``history`` = best R per iteration
    (start and goal in one cell: that cell, status "optimal", no iteration). Cut by
    ``settings.termination.time_limit`` (module doc): status ``time_limit``, the best path
    so far or none."""
    settings = settings or AcoSettings()
    started = time.perf_counter()
    deadline = Deadline(settings.termination.time_limit)
    rng, seed = make_rng(rng)
    start, goal = validate_endpoints(grid, start, goal)
    if start == goal:  # the one-cell path, R = 0: nothing to search
        return path_result(grid, cell_centres(grid, [start]), planner="aco", status="optimal", phi=settings.phi,
                           started=started, seed=None if seed is None else int(seed), iterations=0, history=[])
    colony = _colony(grid, start, goal, settings.phi)
    tau = np.full(colony.moves.shape, settings.ph0)
    q = colony.to_goal[colony.start]
    best_cells, best_heads, best_r, history = None, None, np.inf, []
    timed_out = False
    while len(history) < settings.termination.max_iterations and not timed_out:
        iteration_start = time.perf_counter()
        walks = _walk(colony, tau, settings, rng, deadline)
        if walks:
            values = [score(grid, cell_centres(grid, _xy(grid, cells)), settings.phi).R for cells, _ in walks]
            k = int(np.argmin(values))
            if values[k] < best_r:
                best_cells, best_heads, best_r = *walks[k], values[k]
        if len(walks) < settings.n_ants:  # the deadline passed during the walk
            timed_out = True
            history += [best_r] if walks else []
            break
        tau *= 1 - settings.rho
        for (cells, heads), r in [*zip(walks, values), ((best_cells, best_heads), best_r)]:
            np.add.at(tau, (cells[:-1], heads[1:]), q / r)
        np.maximum(tau, settings.ph0 * settings.min_ratio, out=tau)
        history.append(best_r)
        left = deadline.remaining()
        timed_out = left is not None and left <= time.perf_counter() - iteration_start
    if best_cells is None:
        return no_path("aco", status="time_limit", started=started, seed=seed, iterations=len(history), history=history,
                       message="the time limit passed before any ant reached the goal: no path")
    return path_result(
        grid, cell_centres(grid, _xy(grid, best_cells)), planner="aco", status="time_limit" if timed_out else "feasible",
        phi=settings.phi, started=started, seed=seed, iterations=len(history), history=history,
    )


def _xy(grid: Grid, cells: np.ndarray) -> np.ndarray:
    return np.stack(np.divmod(cells, grid.height), axis=1)


def _colony(grid: Grid, start, goal, phi: float) -> _Colony:
    moves = move_mask(grid).reshape(-1, len(STEPS))
    cells = np.arange(moves.shape[0])
    neighbour = np.where(moves, cells[:, None] + STEPS[:, 0] * grid.height + STEPS[:, 1], cells[:, None])
    cost = np.vstack([move_weights(phi), STEP_LENGTHS])
    to_goal = octile_distances(grid, [goal])[0].reshape(-1)
    return _Colony(moves, neighbour, to_goal, cost, start[0] * grid.height + start[1], goal[0] * grid.height + goal[1])


def _walk(colony: _Colony, tau: np.ndarray, settings: AcoSettings, rng: np.random.Generator,
          deadline: Deadline = NEVER):
    """All ants' walks of one iteration: a list of (cells, headings) per ant, simple paths
    start -> goal; once ``deadline`` has passed, only the ants that arrived (module doc)."""
    n_ants = settings.n_ants
    n_cells = colony.moves.shape[0]
    visited = np.zeros((n_ants, n_cells), dtype=bool)
    visited[:, colony.start] = True
    # The stacks' entries are read only where written, or at the start (column 0; column -1
    # for an ant stuck at the start): those two columns as np.full would fill them, the rest
    # left unfilled (the pages of a deep stack are touched only when a walk gets there).
    stack_cells, stack_heads = np.empty((n_ants, n_cells + 1), dtype=np.int64), np.empty((n_ants, n_cells + 1), dtype=np.int64)
    stack_cells[:, 0], stack_cells[:, -1], stack_heads[:, 0], stack_heads[:, -1] = colony.start, colony.start, NO_HEADING, NO_HEADING
    depth = np.zeros(n_ants, dtype=np.int64)
    walking = np.arange(n_ants)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):  # the move weights (_cumulative_weights)
        while len(walking) and not deadline.expired():
            here = stack_cells[walking, depth[walking]]
            heading = stack_heads[walking, depth[walking]]
            nxt = colony.neighbour[here]
            allowed = colony.moves[here] & ~visited[walking[:, None], nxt]
            excess = colony.move_cost[heading] + colony.to_goal[nxt] - colony.to_goal[here][:, None]
            cumulative = _cumulative_weights(tau[here], excess, allowed, settings.alpha, settings.heuristic_weight)
            stuck = cumulative[:, -1] <= 0
            draw = rng.random(len(walking)) * cumulative[:, -1]
            choice = np.minimum(np.sum(cumulative <= draw[:, None], axis=1), len(STEPS) - 1)
            movers, backers = walking[~stuck], walking[stuck]
            target = nxt[~stuck, choice[~stuck]]
            depth[movers] += 1
            stack_cells[movers, depth[movers]] = target
            stack_heads[movers, depth[movers]] = choice[~stuck]
            visited[movers, target] = True
            depth[backers] -= 1
            walking = np.concatenate([movers[target != colony.goal], backers])
            walking.sort()
    arrived = np.flatnonzero(stack_cells[np.arange(n_ants), depth] == colony.goal)
    return [(stack_cells[k, : depth[k] + 1].copy(), stack_heads[k, : depth[k] + 1].copy()) for k in arrived.tolist()]


def _cumulative_weights(tau, excess, allowed, alpha: float, beta: float) -> np.ndarray:
    """Per row (one ant's 8 moves) the running sums of ``tau^alpha (1 + excess)^-beta`` over
    the ``allowed`` moves (0 elsewhere). A row with an allowed move whose products leave the
    float range (an overflow to inf or nan, or every product 0) is computed from the
    logarithms instead, relative to the row's largest weight (the same proportions, module
    doc); where even those are not finite (pheromone 0 or inf on every move), the moves
    with the largest weight share the draw equally. Called under ``np.errstate`` with over,
    under and invalid ignored (``_walk`` enters it once per walk, not at every step)."""
    cumulative = np.cumsum(np.where(allowed, tau ** alpha * (1.0 + excess) ** -beta, 0.0), axis=1)
    total = cumulative[:, -1]
    if len(total) and np.minimum.reduce(total) > 0 and np.maximum.reduce(total) < np.inf:  # all finite, > 0 (nan fails both)
        return cumulative
    bad = allowed.any(axis=1) & ~(np.isfinite(total) & (total > 0))
    if np.any(bad):
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            log_w = np.where(allowed[bad], alpha * np.log(tau[bad]) - beta * np.log1p(excess[bad]), -np.inf)
            weight = np.exp(log_w - np.max(log_w, axis=1, keepdims=True))
        cumulative[bad] = np.cumsum(np.where(np.isnan(weight), allowed[bad], weight), axis=1)
    return cumulative
