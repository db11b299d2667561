"""Requests: one solve and one plan, each resolved once (docs/architecture.md "Requests").

A request holds everything one call needs, checked once where it is made: the scenario (a
plan: the grid), the UAV positions or the start and goal cells, the method's spec and
settings, the seed and the deadline. ``resolve_solve`` and ``resolve_plan`` make them from
what a user gives, for the command line, ``import uavfog``, the sweeps and the benchmark
set alike (a mission's is ``formulations.mission.request.resolve_mission``); ``solve``
and ``plan`` run them, and nothing downstream checks again what a request guarantees.

What the resolvers accept:

- the scenario: a ``Scenario`` or a scenario file (read within the time limit); a plan
  also a ``Grid``, a Moving AI map file or a shipped map's name
  (``formulations.sources``);
- a position: two numbers (a pair, an array or the text ``"x,y"``), metres inside
  ``[0, S)^2`` and in a free cell; ``positions`` are one of them per UAV, a ``(U, 2)``
  array (a fleet: docs/model.md section 12; one UAV also takes the point alone); a map
  cell: two integers;
- options: a dict of setting values (dotted keys or nested dicts), ``KEY=VALUE`` texts
  (the command line's ``--option``, ``formulations.options``), or a settings object,
  taken as it is (it was checked when it was made);
- ``time_limit``: seconds (``termination.check_time_limit``, the one check) counting from
  ``started`` (``time.monotonic``; None: the call), a ``Deadline`` the method's own limit
  is taken from when it starts (``Deadline.left``);
- ``seed``: None | int | Generator, handed to the method as its ``rng``;
- ``labels``: how errors name each input (``Labels``; the command line passes its flags).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from formulations import options as method_options
from formulations import registry
from formulations.core import model
from formulations.core.deadline import Deadline
from formulations.core.errors import PARAMETERS, InputError, Labels, named
from formulations.core.grid import Grid
from formulations.core.log import get_logger
from formulations.core.model import Decision, Evaluation, Scenario
from formulations.core.model import evaluate as model_evaluate
from formulations.core.result import SolveResult
from formulations.core.termination import time_limit_of, with_time_limit
from formulations.paths.graph import PathResult, validate_endpoints
from formulations.positions import endpoint_cells, map_cell, method_at, positions
from formulations.sources import as_decision, as_scenario, read_scenario, read_where

log = get_logger(__name__)


@dataclass(frozen=True, kw_only=True, eq=False)
class SolveRequest:
    """One assignment method on one batch at the UAV positions ``positions`` (a ``(U, 2)``
    array, metres, one row per UAV of a fleet; None: the UAV starts)."""

    scenario: Scenario
    spec: registry.MethodSpec
    positions: np.ndarray | None
    settings: object
    seed: object
    deadline: Deadline
    labels: Labels = PARAMETERS

    @property
    def at(self) -> np.ndarray | None:
        """The position(s) the method is given (``solve(..., at=)``, ``positions.method_at``):
        ``(2,)`` for one UAV, all ``U`` rows for a fleet."""
        return method_at(self.positions)


@dataclass(frozen=True, kw_only=True, eq=False)
class PlanRequest:
    """One planner on ``grid`` from cell ``start`` to cell ``goal`` (both free and connected)."""

    grid: Grid
    spec: registry.MethodSpec
    start: tuple[int, int]
    goal: tuple[int, int]
    settings: object
    seed: object
    deadline: Deadline
    labels: Labels = PARAMETERS


def resolve_solve(scenario: Scenario | str | Path, method: str = "best", *, at=None, options=None, seed=None,
                  time_limit: float | None = None, started: float | None = None, free_cell: bool = True,
                  labels: Labels = PARAMETERS) -> SolveRequest:
    """The request of one registered assignment method on ``scenario`` at ``at`` (module doc).
    ``free_cell``: ``at`` must lie in a free cell, the rule of what a user gives; a sweep
    solves at the slots of straight paths, which ignore obstacles as the paper does."""
    spec = method_spec("assignment", method, labels)
    deadline = Deadline(spec.time_limit(time_limit, labels["time_limit"]), since=started)
    settings = method_options.settings_from(spec, options, labels["options"])
    scen = read_scenario(scenario, deadline, labels["time_limit"])
    return SolveRequest(scenario=scen, spec=spec, positions=positions(scen, at, labels["at"], free_cell=free_cell),
                        settings=settings,
                        seed=seed, deadline=deadline, labels=labels)


def solve(request: SolveRequest, *, callback=None) -> SolveResult:
    """Run a solve request: the method gets what is left of the deadline as its own limit."""
    spec, scen, at = request.spec, request.scenario, request.at
    settings = within(request.settings, request.deadline, request.labels["time_limit"], spec.name)
    log.info("solve: %s on %d tasks, K=%d MDs, %d UAV(s) at %s, seed %s, settings %s", spec.name, scen.n_tasks,
             scen.K, scen.n_uav, model.positions(scen, at).tolist(), request.seed, settings)
    result = spec.entry(scen, at=at, settings=settings, rng=request.seed, callback=callback)
    log.info("solve: %s: status %s, objective %s, lower bound %s, %d iterations, %.3g s", spec.name, result.status,
             result.objective, result.lower_bound, result.iterations or 0, result.solve_time_s)
    return result


def resolve_plan(where: Grid | Scenario | str | Path, planner: str = "exact", *, start=None, goal=None, options=None,
                 defaults: dict | None = None, seed=None, time_limit: float | None = None,
                 started: float | None = None, labels: Labels = PARAMETERS) -> PlanRequest:
    """The request of one registered planner (module doc): on a grid or a map between the
    cells ``start`` and ``goal`` (required), on a scenario between points in metres (default:
    the UAV start and the target MD, docs/model.md section 7), planned between their cells.
    ``defaults``: setting values taken where the planner's settings have the key, before
    ``options``; the scenario's ``phi`` is one (2 on a map)."""
    spec = method_spec("planner", planner, labels)
    deadline = Deadline(spec.time_limit(time_limit, labels["time_limit"]), since=started)
    endpoints = labels["endpoints"]
    if (start is None) != (goal is None):
        raise InputError(f"{endpoints}: give both or neither")
    source, where = read_where(where, deadline, labels["time_limit"])
    ends = endpoints if source is None else f"{source}: {endpoints}"
    if isinstance(where, Grid):
        if start is None:
            raise InputError(f"{ends}: a map needs start and goal cells")
        grid, phi, cells = where, 2.0, (map_cell(start, labels["start"]), map_cell(goal, labels["goal"]))
    else:
        grid, phi, cells = where.grid, where.params.phi, endpoint_cells(where, start, goal, labels)
    with named(ends):
        first, last = validate_endpoints(grid, *cells)
    given = {**(defaults or {}), "phi": phi}
    settings = method_options.settings_from(spec, options, labels["options"], defaults=given)
    return PlanRequest(grid=grid, spec=spec, start=first, goal=last, settings=settings, seed=seed, deadline=deadline,
                       labels=labels)


def plan(request: PlanRequest) -> PathResult:
    """Run a plan request: the planner gets what is left of the deadline as its own limit."""
    spec, grid = request.spec, request.grid
    settings = within(request.settings, request.deadline, request.labels["time_limit"], spec.name)
    log.info("plan: %s from cell %s to cell %s on a %dx%d grid with %d blocked cells, seed %s, settings %s",
             spec.name, request.start, request.goal, grid.width, grid.height, int(grid.blocked.sum()), request.seed,
             settings)
    result = spec.entry(grid, request.start, request.goal, settings=settings, rng=request.seed)
    log.info("plan: %s: status %s, R %s, length %s, %.3g s", spec.name, result.status, result.R, result.length,
             result.solve_time_s)
    return result


def evaluate(scenario: Scenario | str | Path, decision: Decision | SolveResult | dict | str | Path, at=None,
             *, labels: Labels = PARAMETERS) -> Evaluation:
    """The model's verdict (docs/model.md section 4) on a decision (``sources.as_decision``)
    at ``at`` (metres, one position per UAV, ``positions.positions``; default: the starts)."""
    scen = as_scenario(scenario)
    choice = as_decision(scen, decision)
    q = positions(scen, at, labels["at"])
    log.info("evaluate: a decision of %d tasks at %s", scen.n_tasks, "the UAV start(s)" if q is None else q.tolist())
    return model_evaluate(scen, choice, method_at(q))


def method_spec(kind: str, name: str, labels: Labels) -> registry.MethodSpec:
    """The registered method ``name`` of ``kind``; an unknown one is named by the input's label."""
    with named(labels["planner" if kind == "planner" else "method"]):
        return registry.get(kind, name)


def within(settings, deadline: Deadline, label: str, method: str):
    """``settings`` with what is left of ``deadline`` as their time limit, the smaller of the
    two when they hold one too (unchanged without a deadline); ``OutOfTime`` when nothing is
    left (``Deadline.left``)."""
    left = deadline.left(label)
    if left is None:
        return settings
    own = time_limit_of(settings)
    return with_time_limit(settings, left if own is None else min(own, left), method=method)


