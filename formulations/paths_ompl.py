"""Grid-free planning with OMPL 2.x: RRT*, BIT*, Informed RRT* (MODEL.md sections 6 and 8).

The UAV flies any polyline in the map rectangle that touches no blocked cell, edges and
corners included (no corner cutting, MODEL.md section 6). OMPL plans in a
``RealVectorStateSpace(2)`` over ``[0, width] x [0, height]`` in cell units with the
path-length objective; states are checked by the closed-cell test and every motion by an
exact closed segment-vs-cells test (``ClosedCells``), never by sampling along the segment.
The solution is simplified by OMPL's ``PathSimplifier`` (which uses the same motion
validator; it gets ``SIMPLIFY_SHARE`` of the time limit on top) and then greedily shortcut (each vertex joined to the farthest later vertex it
sees), re-verified with ``Grid.segments_hit(closed=True)`` and scored with R (paper eq. 3)
by the model. Only exact solutions are returned (status "feasible"); when the budget ends
without one the status is "time_limit" and the path is empty.

Reproducibility: OMPL's global seed is set from ``rng`` (``ou.RNG.setSeed``) before the
planner is built. With ``settings.iterations`` the run stops after that many planner
iterations, so the same seed gives the same path; with only ``time_limit`` the samples
are the same but where the run stops depends on machine speed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from formulations.errors import InputError, SolverError
from formulations.grid import Grid
from formulations.paths import PathResult, path_result, validate_endpoints

ou.setLogLevel(ou.LogLevel.LOG_NONE)

#: The planners of ``OmplSettings.planner``.
PLANNERS = {"rrtstar": og.RRTstar, "bitstar": og.BITstar, "informedrrtstar": og.InformedRRTstar}
#: Slack (cells) by which touching tests are widened against rounding; errs on "blocked".
_TOUCH = 1e-9
#: Extra wall time given to OMPL's simplifier, as a share of ``time_limit``.
SIMPLIFY_SHARE = 0.1


@dataclass(frozen=True, kw_only=True)
class OmplSettings:
    """``planner``: rrtstar | bitstar | informedrrtstar; ``time_limit`` in s (wall clock);
    ``iterations``: optional planner-iteration budget (reproducible runs); ``simplify``:
    OMPL simplifier before the greedy shortcut; ``phi``: turn exponent of R."""

    planner: str = "rrtstar"
    time_limit: float = 1.0
    iterations: int | None = None
    simplify: bool = True
    phi: float = 2.0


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


def _make_motion_validator(cells: ClosedCells):
    class ExactMotionValidator(ob.MotionValidator):
        def checkMotion(self, a, b):
            return not cells.hits(a[0], a[1], b[0], b[1])

    return ExactMotionValidator


def seed_from(rng) -> int:
    """A positive 31-bit OMPL seed drawn from ``rng`` (None | int | Generator); 0 would mean random."""
    return int(np.random.default_rng(rng).integers(1, 2**31 - 1))


def plan(grid: Grid, start, goal, *, settings: OmplSettings | None = None, rng=None) -> PathResult:
    """Plan with OMPL; status "feasible" with the shortcut polyline, or "time_limit" without a path."""
    settings = settings or OmplSettings()
    if settings.planner not in PLANNERS:
        raise InputError(f"ompl planner: expected one of {sorted(PLANNERS)}, got {settings.planner!r}")
    started = time.perf_counter()
    start, goal = validate_endpoints(grid, start, goal)
    seed = seed_from(rng)
    cells = ClosedCells(grid)
    points = _solve(grid, cells, np.array(start) + 0.5, np.array(goal) + 0.5, settings, seed)
    if points is None:
        return PathResult(
            planner=f"ompl-{settings.planner}", status="time_limit", R=None, length=None, turns=None,
            path=np.zeros((0, 2)), lower_bound=None, solve_time_s=time.perf_counter() - started, seed=seed,
        )
    points = shortcut(cells, points)
    if np.any(grid.segments_hit(points[:-1] * grid.cell, points[1:] * grid.cell, closed=True)):
        raise SolverError("ompl: the returned path touches a blocked cell")
    return path_result(
        grid, points * grid.cell, planner=f"ompl-{settings.planner}", status="feasible", phi=settings.phi,
        started=started, seed=seed,
    )


def _solve(grid: Grid, cells: ClosedCells, start, goal, settings: OmplSettings, seed: int) -> np.ndarray | None:
    """Run the OMPL planner from ``start`` to ``goal`` (cell units); the exact solution's vertices or None."""
    ou.RNG.setSeed(seed)
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(0, float(grid.width))
    bounds.setHigh(1, float(grid.height))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    info = setup.getSpaceInformation()
    setup.setStateValidityChecker(lambda s: not cells.hits(s[0], s[1], s[0], s[1]))
    info.setMotionValidator(_make_motion_validator(cells)(info))
    setup.setOptimizationObjective(ob.PathLengthOptimizationObjective(info))
    setup.setPlanner(PLANNERS[settings.planner](info))
    a, b = space.allocState(), space.allocState()
    a[0], a[1], b[0], b[1] = *map(float, start), *map(float, goal)
    setup.setStartAndGoalStates(a, b)
    status = setup.solve(_termination(settings))
    if not setup.haveExactSolutionPath():
        return None
    if settings.simplify:
        setup.simplifySolution(_termination(settings, share=SIMPLIFY_SHARE))
    path = setup.getSolutionPath()
    points = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
    del status, path, setup, info, space, bounds, a, b
    points[0], points[-1] = start, goal
    return points


def _termination(settings: OmplSettings, share: float = 1.0) -> ob.PlannerTerminationCondition:
    """Stop after ``share * time_limit`` seconds or ``iterations`` checks, whichever comes first."""
    deadline = time.perf_counter() + share * settings.time_limit
    budget = [settings.iterations if settings.iterations is not None else math.inf]

    def done() -> bool:
        budget[0] -= 1
        return budget[0] < 0 or time.perf_counter() > deadline

    return ob.PlannerTerminationCondition(done)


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
