"""The one mission entry point (docs/model.md sections 7-9, docs/interface.md "mission"):
``run(scenario, spec, ...)`` plans a path to the target MD, flies it and stops, for every
stop kind, and is what ``uavfog mission``, the sweeps (``compare.sweep``) and the
environments call.

A mission is a ``MissionSpec``: a planner, an assignment method and a stop kind
(``STOPS``):

- ``end``: stop at the planned path's end (the paper's methods without TDO);
- ``search``: the stop search on the planned path (``formulations.mission.tdo``: TDO, the
  paper's Algorithm 3, by the exact bound search or the scan);
- ``global``: the certified best stop over every reachable free cell
  (``formulations.mission.global_stop``, docs/model.md section 9; a fleet's certified
  placement, ``formulations.mission.fleet_stop``, section 12); it flies its own
  8-connected grid path to the stop, so it takes no planner (``planner`` None);
- ``kmeans``, ``stay``: the fleet baselines of ``formulations.mission.fleet_missions``
  (k-means placement; every UAV at its start), no planner either.

A fleet (``n_uav > 1``, docs/model.md sections 11-12) flies ``global``, ``kmeans``, ``stay``
or ``search`` with the ``straight`` planner (``fleet_missions``' per-UAV TDO: each UAV's TDO
toward the busiest MD of its k-means cluster); a fleet answer is a
``fleet_stop.FleetMissionResult``.

The paper's methods (docs/model.md section 8) and ours are the combinations in ``METHODS``:
``ca`` (straight, CA, end), ``tdo`` (straight, CA, search: the paper's TDO), ``aco`` (ACO
path, CA, search), ``ours`` (exact grid path, ``best``, search) and ``global`` (``best``,
global). ``DEFAULT`` (the paper's TDO) is the CLI's default.

The flown polyline runs from the UAV start to the target MD's position. A grid planner
plans between their cells; the flown path is the UAV start, the planned cell centres, and
the MD's position (the first and last legs stay inside the free start and goal cells).
``path_R`` is the planner's trajectory value R (paper eq. 3) of its planned path. The
planner runs with the scenario's ``phi`` unless its settings are given.

``straight`` flies the segment start -> target and IGNORES obstacles, as the paper does for
CA and TDO ("calculated based on the scenario where no obstacles are present, and the UAV
moves along a straight-line trajectory"); ``crosses_obstacles`` in the result says whether
that segment meets a blocked cell. Use a grid planner for an obstacle-aware mission; a
target it cannot reach raises ``InfeasibleError`` (exit code 3), and so does a planner that
returns no path within its budget (OMPL's ``time_limit`` or ``iteration_limit`` without a
path): a mission never flies a path nobody planned. The UAV starting in the target MD's
cell flies the one-cell path (UAV start, cell centre, MD).

Refused up front (``InputError``, exit code 2): a method that declares ``bound_only`` (a bound
with no decision or path, e.g. ``relax``, ``euclid``), an empty batch (one rule for every
stop kind: there is no target MD and nothing to serve), a fleet on any other combination
and ``jobs`` outside ``1..max_jobs()``
(``formulations.core.jobs``: 4 per usable core).

``time_limit`` (seconds) bounds the whole call: the planner gets what is left as its own
limit when it takes one, then the stop search or the global search stops at the deadline
(``formulations.core.deadline``) with the best answer solved so far and status
``time_limit``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import ClassVar

import numpy as np

from formulations import registry
from formulations.core.errors import InfeasibleError, InputError
from formulations.core.jobs import check_jobs
from formulations.core.model import Scenario, trajectory_value
from formulations.core.result import Result, Stopwatch, json_pairs, replay_seed
from formulations.core.scenario import target_md
from formulations.mission import fleet_missions, fleet_stop, global_stop
from formulations.mission import tdo as stop_search
from formulations.core.deadline import Deadline
from formulations.core.settings import check_allocation, problem_sizes
from formulations.core.termination import takes_time_limit, with_time_limit
from formulations.paths.graph import PathResult

#: The straight segment start -> target (the paper's TDO path); other planners come from the registry.
STRAIGHT = "straight"
#: How a mission stops (module doc).
STOPS = ("end", "search", "global", "kmeans", "stay")
#: The stop kinds that place the UAVs themselves (no planner).
PLACEMENTS = ("global", "kmeans", "stay")
#: Most worker processes of a stop search (``jobs``); more cannot help on any machine we know
#: and would only fork until the process limit.


@dataclass(frozen=True, kw_only=True)
class MissionSpec:
    """One combination: planner (None for the ``PLACEMENTS``), assignment method, stop kind."""

    planner: str | None
    assign: str
    stop: str

    def __post_init__(self):
        if self.stop not in STOPS:
            raise InputError(f"stop: unknown stop kind {self.stop!r} (expected one of {', '.join(STOPS)})")
        if self.stop in PLACEMENTS and self.planner is not None:
            raise InputError(f"planner: not used by the {self.stop} stop (it flies its own grid path), got {self.planner!r}")
        if self.stop not in PLACEMENTS and self.planner is None:
            raise InputError(f"planner: a {self.stop!r} mission needs a planner ({STRAIGHT} or a registered one)")


METHODS = {
    "ca": MissionSpec(planner=STRAIGHT, assign=stop_search.DEFAULT_ASSIGN, stop="end"),
    "tdo": MissionSpec(planner=STRAIGHT, assign=stop_search.DEFAULT_ASSIGN, stop="search"),
    "aco": MissionSpec(planner="aco", assign=stop_search.DEFAULT_ASSIGN, stop="search"),
    "ours": MissionSpec(planner="exact", assign="best", stop="search"),
    "global": MissionSpec(planner=None, assign="best", stop="global"),
    "kmeans": MissionSpec(planner=None, assign="best", stop="kmeans"),
    "stay": MissionSpec(planner=None, assign="best", stop="stay"),
}
#: The mission when nothing is chosen: the paper's TDO.
DEFAULT = METHODS["tdo"]


def method_name(spec: MissionSpec) -> str:
    """The paper's name of a combination, else ``planner+assign+stop`` (``assign+global``)."""
    for name, s in METHODS.items():
        if s == spec:
            return name
    return "+".join(p for p in (spec.planner, spec.assign, spec.stop) if p is not None)


def usable(kind: str) -> tuple[str, ...]:
    """The registered methods of ``kind`` a mission can use: those not ``bound_only``
    (plus ``straight`` for planners)."""
    names = registry.names(kind, without="bound_only")
    return (STRAIGHT, *names) if kind == "planner" else names


@dataclass(frozen=True, kw_only=True, eq=False)
class Flight:
    """The flown polyline (metres), its planner's R and the planner's answer (None if straight)."""

    planner: str
    path: np.ndarray
    R: float
    length_m: float
    crosses_obstacles: bool
    plan: PathResult | None


def planner_settings_for(scenario: Scenario, planner: str, settings=None, *, time_limit: float | None = None):
    """The planner's settings: ``settings``, or its defaults with the scenario's ``phi``
    (as ``uavfog plan``); with ``time_limit`` as its own limit when it takes one."""
    spec = registry.get("planner", planner)
    cls = spec.settings_class()
    if cls is None:
        return settings
    if settings is None:
        settings = cls(**({"phi": scenario.params.phi} if "phi" in {f.name for f in fields(cls)} else {}))
    if time_limit is None or not takes_time_limit(cls):
        return settings  # a planner without a time limit runs to its end
    return with_time_limit(settings, time_limit, method=planner)


def flight_path(scenario: Scenario, planner: str, *, settings=None, rng=None, time_limit: float | None = None) -> Flight:
    """Plan the path from the UAV start to the target MD (module doc); ``settings`` None: the
    planner's defaults with the scenario's ``phi``."""
    p = scenario.params
    grid = scenario.grid
    goal = scenario.mds[target_md(scenario)]
    if planner == STRAIGHT:
        planned = None
        path = np.stack([scenario.uav_start, goal])
        R = trajectory_value(path, phi=p.phi, unit=grid.cell).R
    else:
        module = registry.load("planner", planner)
        settings = planner_settings_for(scenario, planner, settings, time_limit=time_limit)
        start_cell, goal_cell = grid.cell_of(scenario.uav_start), grid.cell_of(goal)
        planned = module.plan(grid, tuple(start_cell.tolist()), tuple(goal_cell.tolist()), settings=settings, rng=rng)
        if planned.R is None:
            raise InfeasibleError(f"--planner {planner}: no path to the target MD within the planner's budget "
                                  f"(status {planned.status}); raise its budget or use the exact planner")
        path = np.vstack([scenario.uav_start, np.asarray(planned.path, dtype=float).reshape(-1, 2), goal])
        R = float(planned.R)
    legs = np.hypot(*np.diff(path, axis=0).T)
    crosses = bool(np.any(grid.segments_hit(path[:-1], path[1:])))
    return Flight(planner=planner, path=path, R=R, length_m=float(legs.sum()), crosses_obstacles=crosses, plan=planned)


@dataclass(frozen=True, kw_only=True, eq=False)
class MissionResult(Result):
    """A path mission's answer (stop kinds ``end``, ``search``): the docs/interface.md
    ``mission`` JSON via ``to_json``: the stop's fields (``stop_result``, a ``StopResult``: L,
    t_stop, stop, S_at_stop, flight_energy, T_end, stop_fraction, L_start, L_end,
    n_assignment_solves, status, message, ...) plus the path (its R, length and the flown
    polyline ``path``), the method and the run's time and seed; each JSON key is also an
    attribute (``mission.t_stop``, ``mission.stop``: the stop position). ``status`` and
    ``message`` are the stop's. (``global`` answers a ``global_stop.GlobalResult``.)"""

    status: str = ""
    spec: MissionSpec
    flight: Flight
    stop_result: stop_search.StopResult
    seed: int
    solve_time_s: float

    JSON_FIELDS: ClassVar[tuple] = (
        *(key if key in ("status", "message") else (key, f"stop_result.{attr}")
          for key, attr in json_pairs(stop_search.StopResult.JSON_FIELDS)),
        "path_R", "method", "solve_time_s", "planner", "assign", "stop_kind", "path_length_m", "path",
        "crosses_obstacles", "seed", "decision")

    def __post_init__(self):
        object.__setattr__(self, "status", self.stop_result.status)
        object.__setattr__(self, "message", self.message or self.stop_result.message)
        super().__post_init__()

    @property
    def path_R(self) -> float:
        return self.flight.R

    @property
    def method(self) -> str:
        return method_name(self.spec)

    @property
    def planner(self) -> str | None:
        return self.spec.planner

    @property
    def assign(self) -> str:
        return self.spec.assign

    @property
    def stop_kind(self) -> str:
        return self.spec.stop

    @property
    def path_length_m(self) -> float:
        return self.flight.length_m

    @property
    def path(self) -> np.ndarray:
        return np.asarray(self.flight.path, dtype=float).reshape(-1, 2)

    @property
    def crosses_obstacles(self) -> bool:
        return self.flight.crosses_obstacles

    @property
    def decision(self):
        return self.stop_result.result.decision


def check(scenario: Scenario, spec: MissionSpec, *, jobs: int = 1) -> None:
    """What ``run`` refuses up front (module doc), as ``InputError`` naming the field."""
    for kind, name, option in (("assignment", spec.assign, "assign"), ("planner", spec.planner, "planner")):
        if name is None or name == STRAIGHT:
            continue
        if "bound_only" in registry.get(kind, name).capabilities:
            raise InputError(f"{option}: {name!r} returns a bound, not a {'decision' if kind == 'assignment' else 'path'}; "
                             f"a mission can use {', '.join(usable(kind))}")
    check_jobs(jobs, "jobs")
    if scenario.n_tasks == 0:
        raise InputError("tasks: the batch is empty, so there is no target MD and nothing to serve")
    if scenario.n_uav > 1 and not flies_a_fleet(spec):
        raise InputError(f"params.n_uav: a fleet of {scenario.n_uav} flies --stop {', '.join(PLACEMENTS)} or --stop "
                         f"search with --planner {STRAIGHT} (docs/model.md section 12), not {method_name(spec)!r}")


def flies_a_fleet(spec: MissionSpec) -> bool:
    """Whether the combination has a fleet mission (module doc)."""
    return spec.stop in PLACEMENTS or (spec.stop == "search" and spec.planner == STRAIGHT)


def run(scenario: Scenario, spec: MissionSpec = DEFAULT, *, settings=None, assign_settings=None, planner_settings=None,
        rng=None, time_limit: float | None = None, jobs: int | None = None, callback=None):
    """The mission ``spec`` on ``scenario`` (module doc); returns a ``MissionResult`` (stop
    ``end``, ``search``) or a ``global_stop.GlobalResult`` (stop ``global``), both with ``L``,
    ``status`` and ``to_json()`` (the docs/interface.md ``mission`` object).

    ``settings``: the stop's settings (``tdo.TdoSettings`` for ``search``,
    ``global_stop.GlobalSettings`` for ``global``; None: defaults); ``assign_settings``,
    ``planner_settings``: the methods' settings objects (None: their defaults, the planner's
    with the scenario's ``phi``). One seed (``rng``, drawn once when not an int) drives the
    planner and every assignment solve. ``time_limit``: seconds for the whole call (module
    doc); ``jobs``: worker processes of the stop search (None: ``settings.jobs``).
    ``callback``: a ``TdoRecord`` (path stops) or ``GlobalRecord`` (global) per solve."""
    clock = Stopwatch()
    deadline = Deadline(time_limit)
    search_settings = settings if spec.stop == "search" and settings is not None else stop_search.TdoSettings()
    if jobs is not None:
        check(scenario, spec, jobs=jobs)
        search_settings = replace(search_settings, jobs=jobs)
    else:
        check(scenario, spec, jobs=search_settings.jobs)
    stop_settings = (settings or global_stop.GlobalSettings()) if spec.stop == "global" else search_settings
    check_allocation(stop_settings, problem_sizes(scenario=scenario), f"stop {spec.stop!r}")
    seed = replay_seed(rng)
    if scenario.n_uav > 1 or spec.stop in fleet_missions.KINDS:
        return fleet_mission(scenario, spec, settings=settings, assign_settings=assign_settings, rng=seed,
                             callback=callback, deadline=deadline)
    if spec.stop == "global":
        return global_stop.solve(scenario, assign=spec.assign, assign_settings=assign_settings, settings=settings,
                                 rng=seed, callback=callback, deadline=deadline)
    flight = flight_path(scenario, spec.planner, settings=planner_settings, rng=seed, time_limit=deadline.remaining())
    stop = stop_search.solve(scenario, flight.path, assign=spec.assign, assign_settings=assign_settings,
                             settings=search_settings, stop=spec.stop, rng=seed, callback=callback, deadline=deadline)
    return MissionResult(spec=spec, flight=flight, stop_result=stop, seed=seed, solve_time_s=clock.elapsed())


def fleet_mission(scenario: Scenario, spec: MissionSpec, *, settings, assign_settings, rng: int, callback,
                  deadline: Deadline) -> fleet_stop.FleetMissionResult:
    """A fleet's mission (module doc): the certified placement for ``global``, else the
    ``fleet_missions`` baseline (``search``: the per-UAV TDO)."""
    if spec.stop == "global":
        return fleet_stop.solve(scenario, assign=spec.assign, assign_settings=assign_settings, settings=settings,
                                rng=rng, callback=callback, deadline=deadline)
    kind = "tdo" if spec.stop == "search" else spec.stop
    return fleet_missions.solve(scenario, kind, assign=spec.assign, assign_settings=assign_settings, rng=rng,
                                deadline=deadline)
