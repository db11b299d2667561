"""The one mission entry point (docs/model.md sections 7-9, docs/interface.md "mission"):
``run(request)`` plans a path to the target MD, flies it and stops, for every stop kind, and
is what ``uavfog mission``, ``import uavfog``, the sweeps (``compare.sweep``), the benchmark
set and the environments call, with a request ``formulations.mission.request.resolve_mission``
made and checked.

A mission is a ``MissionSpec`` (``formulations.mission.request``): a planner, an assignment
method and a stop kind (``STOPS``):

- ``end``: stop at the planned path's end (the paper's methods without TDO);
- ``search``: the stop search on the planned path (``formulations.mission.tdo``: TDO, the
  paper's Algorithm 3, by the exact bound search or the scan);
- ``global``: the certified best stop over every reachable free cell
  (``formulations.mission.global_stop``, docs/model.md section 9; a fleet's certified
  placement, ``formulations.mission.fleet_stop``, section 13); it flies its own
  8-connected grid path to the stop, so it takes no planner (``planner`` None);
- ``kmeans``, ``stay``: the fleet baselines of ``formulations.mission.fleet_missions``
  (k-means placement; every UAV at its start), no planner either.

A fleet (``n_uav > 1``, docs/model.md sections 12-13) flies ``global``, ``kmeans``, ``stay``
or ``search`` with the ``straight`` planner (``fleet_missions``' per-UAV TDO: each UAV's TDO
toward the busiest MD of its k-means cluster); a fleet answer is a
``fleet_stop.FleetMissionResult``.

The named combinations are ``request.combinations()``: ours, ``ours`` (exact grid path,
``best``, search) and ``global`` (``best``, global), and the paper's (docs/model.md section 8,
registered by ``heuristics.methods``): ``ca`` (straight, CA, end), ``tdo`` (straight, CA,
search: the paper's TDO, the default ``request.default()``) and ``aco`` (ACO path, CA, search);
``kmeans`` and ``stay`` (``best``) are the fleet baselines.

The flown polyline runs from the UAV start to the target MD's position. A grid planner
plans between their cells; the flown path is the UAV start, the planned cell centres, and
the MD's position (the first and last legs stay inside the free start and goal cells).
``path_R`` is the planner's trajectory value R (paper eq. 3) of its planned path. The
planner runs with the scenario's ``phi`` unless its options set another.

``straight`` flies the segment start -> target and IGNORES obstacles, as the paper does for
CA and TDO ("calculated based on the scenario where no obstacles are present, and the UAV
moves along a straight-line trajectory"); ``crosses_obstacles`` in the result says whether
that segment meets a blocked cell. Use a grid planner for an obstacle-aware mission; a
target it cannot reach raises ``InfeasibleError`` (exit code 3), and so does a planner that
returns no path within its budget (OMPL's ``time_limit`` or ``iteration_limit`` without a
path): a mission never flies a path nobody planned. The UAV starting in the target MD's
cell flies the one-cell path (UAV start, cell centre, MD).

What the request refuses up front is ``resolve_mission``'s. Its deadline bounds the whole
call: the planner gets what is left as its own limit when it takes one, then the stop
search or the global search stops at the deadline (``formulations.core.deadline``) with the
best answer solved so far and status ``time_limit``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from formulations.core.errors import InfeasibleError
from formulations.core.log import get_logger
from formulations.core.model import trajectory_value
from formulations.core.result import Result, Stopwatch, json_pairs
from formulations.core.termination import takes_time_limit
from formulations.mission import fleet_missions, fleet_stop, global_stop
from formulations.mission import tdo
from formulations.mission.request import STRAIGHT, MissionRequest, MissionSpec, method_name
from formulations.paths.graph import PathResult
from formulations.request import within

log = get_logger(__name__)


@dataclass(frozen=True, kw_only=True, eq=False)
class Flight:
    """The flown polyline (metres), its planner's R and the planner's answer (None if straight)."""

    planner: str
    path: np.ndarray
    R: float
    length_m: float
    crosses_obstacles: bool
    plan: PathResult | None


def flight_path(request: MissionRequest) -> Flight:
    """Fly from the UAV start to the target MD (module doc): the straight segment, or the
    planner's path between the request's cells with what is left of the deadline as the
    planner's own limit when it takes one."""
    scenario, planner = request.scenario, request.spec.planner
    grid, start, goal = scenario.grid, request.starts[0], request.target
    if planner == STRAIGHT:
        planned = None
        path = np.stack([start, goal])
        R = trajectory_value(path, phi=scenario.params.phi, unit=grid.cell).R
    else:
        settings = request.planner_settings
        if settings is not None and takes_time_limit(type(settings)):
            settings = within(settings, request.deadline, request.labels["time_limit"], planner)
        planned = request.planner_spec.entry(grid, *request.cells, settings=settings, rng=request.seed)
        if planned.R is None:
            raise InfeasibleError(f"--planner {planner}: no path to the target MD within the planner's budget "
                                  f"(status {planned.status}); raise its budget or use the exact planner")
        path = np.vstack([start, np.asarray(planned.path, dtype=float).reshape(-1, 2), goal])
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
    stop_result: tdo.StopResult
    seed: int
    solve_time_s: float

    JSON_FIELDS: ClassVar[tuple] = (
        *(key if key in ("status", "message") else (key, f"stop_result.{attr}")
          for key, attr in json_pairs(tdo.StopResult.JSON_FIELDS)),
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


def run(request: MissionRequest, *, callback=None):
    """The mission of ``request`` (module doc) by its stop kind's flight (``FLIGHTS``; a
    fleet's, ``FLEET_FLIGHTS``, for ``n_uav > 1`` and the fleet baselines): a
    ``MissionResult`` (stop ``end``, ``search``), a ``global_stop.GlobalResult`` (stop
    ``global``) or a ``fleet_stop.FleetMissionResult`` (a fleet; ``kmeans``, ``stay``), each with
    ``L``, ``status`` and ``to_json()`` (the docs/interface.md ``mission`` object). The
    request's seed drives the planner and every assignment solve. ``callback``: a
    ``TdoRecord`` (path stops), ``GlobalRecord`` (global) or ``FleetStopRecord`` (a fleet's
    global) per solve."""
    spec = request.spec
    name = method_name(spec)
    log.info("mission: %s (planner %s, assignment %s, stop %s) on %d tasks, seed %s, time limit %s; %s, %s, %s",
             name, spec.planner, spec.assign, spec.stop, request.scenario.n_tasks, request.seed,
             request.deadline.limit, request.assign_settings, request.planner_settings, request.stop_settings)
    fleet = request.scenario.n_uav > 1 or spec.stop not in FLIGHTS
    result = fly_fleet(request, callback) if fleet else FLIGHTS[spec.stop](request, callback)
    log.info("mission: %s: status %s, L %s, %.3g s", name, result.status, result.L, result.solve_time_s)
    return result


def fly_path(request: MissionRequest, callback=None) -> MissionResult:
    """Stops ``end`` and ``search``: the planned path (``flight_path``), then the stop on it
    (``formulations.mission.tdo.solve``)."""
    clock = Stopwatch()
    spec = request.spec
    flight = flight_path(request)
    stop = tdo.solve(request.scenario, flight.path, assign=spec.assign, assign_settings=request.assign_settings,
                     settings=request.stop_settings, stop=spec.stop, seed=request.seed, callback=callback,
                     deadline=request.deadline)
    return MissionResult(spec=spec, flight=flight, stop_result=stop, seed=request.seed, solve_time_s=clock.elapsed())


def fly_global(request: MissionRequest, callback=None) -> global_stop.GlobalResult:
    """Stop ``global``: the certified best stop anywhere (``formulations.mission.global_stop``)."""
    return global_stop.solve(request.scenario, assign=request.spec.assign, assign_settings=request.assign_settings,
                             settings=request.stop_settings, seed=request.seed, callback=callback,
                             deadline=request.deadline)


#: How each stop kind (``STOPS``) flies its request.
FLIGHTS = {"end": fly_path, "search": fly_path, "global": fly_global}


def fly_fleet_global(request: MissionRequest, callback=None) -> fleet_stop.FleetStopResult:
    """A fleet's ``global``: the certified placement (``formulations.mission.fleet_stop``)."""
    return fleet_stop.solve(request.scenario, assign=request.spec.assign, assign_settings=request.assign_settings,
                            settings=request.stop_settings, seed=request.seed, callback=callback,
                            deadline=request.deadline)


def fly_fleet_baseline(request: MissionRequest, callback=None) -> fleet_stop.FleetMissionResult:
    """A fleet baseline (``formulations.mission.fleet_missions``): ``kmeans``, ``stay``, or
    for ``search`` each UAV's TDO (the stop settings are its stop search's)."""
    kind = "tdo" if request.spec.stop == "search" else request.spec.stop
    return fleet_missions.solve(request.scenario, kind, assign=request.spec.assign,
                                assign_settings=request.assign_settings, settings=request.stop_settings,
                                seed=request.seed, deadline=request.deadline)


#: How a fleet flies each stop kind it has a mission for (``request.flies_a_fleet``).
FLEET_FLIGHTS = {"search": fly_fleet_baseline, "global": fly_fleet_global, "kmeans": fly_fleet_baseline,
                 "stay": fly_fleet_baseline}


def fly_fleet(request: MissionRequest, callback=None) -> fleet_stop.FleetMissionResult:
    """The request flown as a fleet's mission (``FLEET_FLIGHTS``), one UAV included: the
    fleet environments' answer shape for any U."""
    return FLEET_FLIGHTS[request.spec.stop](request, callback)
