"""Grid-free planning with OMPL 2.x: RRT*, BIT*, Informed RRT* (docs/model.md sections 6 and 8).

The UAV flies any polyline in the map rectangle that touches no blocked cell, edges and
corners included (no corner cutting, docs/model.md section 6). OMPL plans in a
``RealVectorStateSpace(2)`` over ``[0, width] x [0, height]`` in cell units with the
path-length objective; states are checked by the closed-cell test and every motion by an
exact closed segment-vs-cells test (``ClosedCells``), never by sampling along the segment.
The solution is simplified by OMPL's ``PathSimplifier`` (which uses the same motion
validator; it gets ``SIMPLIFY_SHARE`` of the time limit on top), greedily shortcut (each
vertex joined to the farthest later vertex it sees) and pulled taut (``paths.tighten``:
the shortest flyable sub-polyline through points spread along it), re-verified with
``Grid.segments_hit(closed=True)`` and scored with R (paper eq. 3) by the model. Only exact solutions are returned (status "feasible"); when the budget ends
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

from formulations.core.errors import InputError, SolverError
from formulations.core.grid import Grid
from formulations.paths.graph import ClosedCells, PathResult, closed_cells, path_result, shortcut, tighten, validate_endpoints
from formulations.core.result import make_rng

ou.setLogLevel(ou.LogLevel.LOG_NONE)

#: The planners of ``OmplSettings.planner``.
PLANNERS = {"rrtstar": og.RRTstar, "bitstar": og.BITstar, "informedrrtstar": og.InformedRRTstar}
#: Extra wall time given to OMPL's simplifier, as a share of ``time_limit``.
SIMPLIFY_SHARE = 0.1


@dataclass(frozen=True, kw_only=True)
class OmplSettings:
    """``planner``: bitstar (default: best in the benchmark) | rrtstar | informedrrtstar;
    ``time_limit`` in s (wall clock); ``iterations``: optional planner-iteration budget
    (reproducible runs); ``simplify``: OMPL simplifier before our shortcut and
    tightening; ``phi``: turn exponent of R."""

    planner: str = "bitstar"
    time_limit: float = 1.0
    iterations: int | None = None
    simplify: bool = True
    phi: float = 2.0


def _make_motion_validator(cells: ClosedCells):
    class ExactMotionValidator(ob.MotionValidator):
        def checkMotion(self, a, b):
            return not cells.hits(a[0], a[1], b[0], b[1])

    return ExactMotionValidator


def seed_from(rng) -> int:
    """A positive 31-bit OMPL seed drawn from ``rng`` (None | int | Generator); 0 would mean random."""
    return int(make_rng(rng)[0].integers(1, 2**31 - 1))


def plan(grid: Grid, start, goal, *, settings: OmplSettings | None = None, rng=None) -> PathResult:
    """Plan with OMPL; status "feasible" with the shortcut polyline, or "time_limit" without a path."""
    settings = settings or OmplSettings()
    if settings.planner not in PLANNERS:
        raise InputError(f"ompl planner: expected one of {sorted(PLANNERS)}, got {settings.planner!r}")
    started = time.perf_counter()
    start, goal = validate_endpoints(grid, start, goal)
    seed = seed_from(rng)
    cells = closed_cells(grid)
    points = _solve(grid, cells, np.array(start) + 0.5, np.array(goal) + 0.5, settings, seed)
    if points is None:
        return PathResult(
            planner=f"ompl-{settings.planner}", status="time_limit", R=None, length=None, turns=None,
            path=np.zeros((0, 2)), lower_bound=None, solve_time_s=time.perf_counter() - started, seed=seed,
        )
    points = tighten(grid, shortcut(cells, points))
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
    setup.solve(_termination(settings))
    if not setup.haveExactSolutionPath():
        return None
    if settings.simplify:
        setup.simplifySolution(_termination(settings, share=SIMPLIFY_SHARE))
    path = setup.getSolutionPath()
    points = np.array([[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())])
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
