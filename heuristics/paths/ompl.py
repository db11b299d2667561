"""Grid-free planning with OMPL 2.x: RRT*, BIT*, Informed RRT* (docs/model.md sections 6 and 8).

The UAV flies any polyline in the map rectangle that touches no blocked cell, edges and
corners included (no corner cutting, docs/model.md section 6). OMPL plans in a
``RealVectorStateSpace(2)`` over ``[0, width] x [0, height]`` in cell units with the
path-length objective; states are checked by the closed-cell test and every motion by an
exact closed segment-vs-cells test (``ClosedCells``), never by sampling along the segment.
The solution is simplified by OMPL's ``PathSimplifier`` (which uses the same motion
validator), greedily shortcut (each vertex joined to the farthest later vertex it sees) and
pulled taut (``paths.tighten``: the shortest flyable sub-polyline through points spread
along it), re-verified with ``Grid.segments_hit(closed=True)`` and scored with R (paper
eq. 3) by the model. Only exact solutions are returned.

Budget and reproducibility: the run's seed is ``rng`` when it is an int, one drawn from
fresh entropy when it is None (``replay_seed``), and is the ``seed`` the result reports;
OMPL's global seed is derived from it (``seed_from``, ``ou.RNG.setSeed``) before the
planner is built, so the reported seed, given back as ``rng``, replays the run (a
Generator ``rng`` gives OMPL's seed directly and reports none). By default the run stops after
``termination.max_iterations`` termination checks of the planner (and as many for the simplifier), so the same seed
gives the same path on any machine. ``termination.time_limit`` (seconds, optional) adds a wall-clock
deadline for the WHOLE call, setup included (the simplifier and our post-processing get
the last ``SIMPLIFY_SHARE`` of it); where the run stops then depends on machine speed, so
a run the clock cuts is not reproducible and says so: status ``time_limit``. Statuses:

- ``feasible``: a path, found within the iteration budget (reproducible);
- ``time_limit``: the deadline cut the run; the best path found by then, or an empty path;
- ``iteration_limit``: the iteration budget ended without an exact solution (empty path).
- start and goal in one cell: the trivial one-point path, status ``optimal`` (R = 0).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from formulations.core.errors import SolverError
from formulations.core.grid import Grid
from formulations.core.ranges import Range
from formulations.core.scenario import RANGES
from formulations.core.settings import Rule, Settings, setting
from formulations.core.termination import BUDGETED, Termination
from formulations.paths.graph import (ClosedCells, PathResult, closed_cells, no_path, path_result, shortcut, tighten,
                                      validate_endpoints)
from formulations.core.log import get_logger, solver_output
from formulations.core.result import make_rng, replay_seed

log = get_logger(__name__)
ou.setLogLevel(ou.LogLevel.LOG_NONE)  # plan() switches it on under DEBUG (uavfog -vv)

#: The planners of ``OmplSettings.planner``.
PLANNERS = {"rrtstar": og.RRTstar, "bitstar": og.BITstar, "informedrrtstar": og.InformedRRTstar}
#: Share of ``termination.time_limit`` kept for OMPL's simplifier and our post-processing.
SIMPLIFY_SHARE = 0.1


@dataclass(frozen=True, kw_only=True)
class OmplSettings(Settings):
    """``planner``: bitstar (default: best in the benchmark) | rrtstar | informedrrtstar;
    ``termination.max_iterations``: the planner's termination-check budget (deterministic,
    the default; None: none); ``termination.time_limit``: optional wall-clock limit in s
    for the whole call (not reproducible when it binds); one of the two at least;
    ``simplify``: OMPL simplifier before our shortcut and tightening; ``phi``: turn
    exponent of R."""

    planner: str = setting("bitstar", Range(choices=tuple(PLANNERS)))
    termination: Termination = setting(Termination(max_iterations=20_000), uses=BUDGETED, rules=(
        Rule("set when termination.time_limit is null", key="termination.max_iterations",
             holds=lambda s: s.termination.max_iterations is not None or s.termination.time_limit is not None),))
    simplify: bool = setting(True)
    phi: float = setting(2.0, RANGES["phi"])


def _make_motion_validator(cells: ClosedCells):
    class ExactMotionValidator(ob.MotionValidator):
        def checkMotion(self, a, b):
            return not cells.hits(a[0], a[1], b[0], b[1])

    return ExactMotionValidator


def seed_from(rng) -> int:
    """A positive 31-bit OMPL seed drawn from ``rng`` (None | int | Generator); 0 would mean random."""
    return int(make_rng(rng)[0].integers(1, 2**31 - 1))


def plan(grid: Grid, start, goal, *, settings: OmplSettings | None = None, rng=None) -> PathResult:
    """Plan with OMPL (see the module doc for the budget and the statuses)."""
    settings = settings or OmplSettings()
    ou.setLogLevel(ou.LogLevel.LOG_DEBUG if solver_output(log) else ou.LogLevel.LOG_NONE)
    budget = _Budget(settings.termination.max_iterations, settings.termination.time_limit)
    start, goal = validate_endpoints(grid, start, goal)
    seed = replay_seed(None) if rng is None else make_rng(rng)[1]
    ompl_seed = seed_from(rng if seed is None else seed)
    planner = f"ompl-{settings.planner}"
    if start == goal:
        return path_result(grid, grid.centre(np.array([start])), planner=planner, status="optimal", phi=settings.phi,
                           started=budget.started, seed=seed)
    cells = closed_cells(grid)
    points = None if budget.late(budget.planning_end) else _solve(grid, cells, np.array(start) + 0.5, np.array(goal) + 0.5, settings, ompl_seed, budget)
    if points is None:
        return no_path(planner, status="time_limit" if budget.timed_out else "iteration_limit", started=budget.started,
                       seed=seed)
    points = shortcut(cells, points)
    if not budget.late(budget.end):
        points = tighten(grid, points, deadline=budget.end)
        budget.late(budget.end)
    if np.any(grid.segments_hit(points[:-1] * grid.cell, points[1:] * grid.cell, closed=True)):
        raise SolverError("ompl: the returned path touches a blocked cell")
    return path_result(
        grid, points * grid.cell, planner=planner, status="time_limit" if budget.timed_out else "feasible",
        phi=settings.phi, started=budget.started, seed=seed,
    )


class _Budget:
    """What stops one call: ``max_iterations`` termination checks per OMPL phase (planner,
    simplifier), or the wall clock: the planner until ``planning_end`` (the first
    ``1 - SIMPLIFY_SHARE`` of ``time_limit``), the rest until ``end``. Remembers whether
    the clock fired (``timed_out``)."""

    def __init__(self, iterations: int | None, time_limit: float | None):
        self.started = time.perf_counter()
        self.iterations = math.inf if iterations is None else iterations
        limit = math.inf if time_limit is None else time_limit
        self.planning_end = self.started + (1 - SIMPLIFY_SHARE) * limit
        self.end = self.started + limit
        self.timed_out = False

    def late(self, deadline: float) -> bool:
        """Whether ``deadline`` has passed (and then ``timed_out``)."""
        self.timed_out |= time.perf_counter() > deadline
        return self.timed_out

    def condition(self, deadline: float) -> ob.PlannerTerminationCondition:
        """A fresh termination condition: the full iteration budget, or ``deadline``."""
        left = [self.iterations]

        def done() -> bool:
            left[0] -= 1
            return left[0] < 0 or self.late(deadline)

        return ob.PlannerTerminationCondition(done)


def _solve(grid: Grid, cells: ClosedCells, start, goal, settings: OmplSettings, ompl_seed: int, budget: _Budget) -> np.ndarray | None:
    """Run the OMPL planner from ``start`` to ``goal`` (cell units); the exact solution's vertices or None."""
    ou.RNG.setSeed(ompl_seed)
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
    setup.solve(budget.condition(budget.planning_end))
    if not setup.haveExactSolutionPath():
        return None
    if settings.simplify:
        setup.simplifySolution(budget.condition(budget.end))
    path = setup.getSolutionPath()
    points = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
    points[0], points[-1] = start, goal
    return points
