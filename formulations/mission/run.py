"""The full mission (docs/model.md sections 7-8): plan a path to the target MD, fly it, stop by TDO.

A mission is a planner, an assignment method and whether TDO picks the stop
(``formulations.mission.tdo``); without TDO the UAV stops at the path's end. The paper's methods
(docs/model.md section 8) are the combinations in ``METHODS``:

- ``ca``:   straight path, CA, no TDO (fly to the end);
- ``tdo``:  straight path, CA, TDO;
- ``aco``:  ACO path around the obstacles, CA, TDO;
- ``ours``: exact grid path, ``best`` assignment, TDO.

The flown polyline runs from the UAV start to the target MD's position. A grid planner
plans between their cells; the flown path is the UAV start, the planned cell centres, and
the MD's position (the first and last legs stay inside the free start and goal cells).
``path_R`` is the planner's trajectory value R (paper eq. 3) of its planned path.

``straight`` flies the segment start -> target and IGNORES obstacles, as the paper does for
CA and TDO ("calculated based on the scenario where no obstacles are present, and the UAV
moves along a straight-line trajectory"); ``crosses_obstacles`` in the result says whether
that segment meets a blocked cell. Use a grid planner for an obstacle-aware mission; a
target it cannot reach raises ``InfeasibleError`` (exit code 3), and so does a planner that
returns no path within its budget (OMPL's ``time_limit`` or ``iteration_limit`` without a
path): a mission never flies a path nobody planned. The UAV starting in the target MD's
cell flies the one-cell path (UAV start, cell centre, MD).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations import registry
from formulations.core.errors import InfeasibleError
from formulations.core.model import Scenario, trajectory_value
from formulations.paths.graph import PathResult
from formulations.core.result import Stopwatch, make_rng
from formulations.core.scenario import target_md
from formulations.mission import tdo as tdo_search

#: The straight segment start -> target (the paper's TDO path); other planners come from the registry.
STRAIGHT = "straight"


@dataclass(frozen=True, kw_only=True)
class MissionSpec:
    """One combination: planner, assignment method, TDO on/off."""

    planner: str
    assign: str
    tdo: bool


METHODS = {
    "ca": MissionSpec(planner="straight", assign="ca", tdo=False),
    "tdo": MissionSpec(planner="straight", assign="ca", tdo=True),
    "aco": MissionSpec(planner="aco", assign="ca", tdo=True),
    "ours": MissionSpec(planner="exact", assign="best", tdo=True),
}


def method_name(spec: MissionSpec) -> str:
    """The paper's name of a combination, else ``planner+assign+tdo|end``."""
    for name, s in METHODS.items():
        if s == spec:
            return name
    return f"{spec.planner}+{spec.assign}+{'tdo' if spec.tdo else 'end'}"


@dataclass(frozen=True, kw_only=True, eq=False)
class Flight:
    """The flown polyline (metres), its planner's R and the planner's answer (None if straight)."""

    planner: str
    path: np.ndarray
    R: float
    length_m: float
    crosses_obstacles: bool
    plan: PathResult | None


def flight_path(scenario: Scenario, planner: str, *, settings=None, rng=None) -> Flight:
    """Plan the path from the UAV start to the target MD (module doc)."""
    p = scenario.params
    grid = scenario.grid
    goal = scenario.mds[target_md(scenario)]
    if planner == "straight":
        planned = None
        path = np.stack([scenario.uav_start, goal])
        R = trajectory_value(path, phi=p.phi, unit=grid.cell).R
    else:
        module = registry.load("planner", planner)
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
class MissionResult:
    """A mission's answer: the docs/interface.md ``mission`` JSON via ``to_json``."""

    spec: MissionSpec
    flight: Flight
    stop: tdo_search.StopResult
    seed: int
    solve_time_s: float

    def to_json(self) -> dict:
        """The docs/interface.md mission object: the stop fields of ``StopResult.to_json``
        (L, t_stop, stop, S_at_stop, flight_energy, T_end, stop_fraction, L_start, L_end,
        n_assignment_solves, ...) plus the path (its R, length and the flown polyline ``path``),
        the method and the run's time and seed."""
        st = self.stop
        return {
            **st.to_json(),
            "path_R": float(self.flight.R),
            "method": method_name(self.spec),
            "solve_time_s": float(self.solve_time_s),
            "planner": self.spec.planner,
            "assign": self.spec.assign,
            "tdo": self.spec.tdo,
            "path_length_m": self.flight.length_m,
            "path": np.asarray(self.flight.path, dtype=float).reshape(-1, 2).tolist(),
            "crosses_obstacles": self.flight.crosses_obstacles,
            "seed": self.seed,
            "decision": None if st.result.decision is None else st.result.decision.to_json(),
        }


def run(scenario: Scenario, spec: MissionSpec, *, tdo_settings: tdo_search.TdoSettings | None = None,
        assign_settings=None, planner_settings=None, rng=None, callback=None) -> MissionResult:
    """Plan, then find the stop (``formulations.mission.tdo.solve``); one seed drives the planner and
    every slot's assignment solve (drawn once when ``rng`` is not an int).

    The one mission entry point: ``uavfog mission`` and the sweeps (``compare.sweep``) call it.
    ``tdo_settings.tdo`` is overridden by ``spec.tdo``; ``assign_settings`` and
    ``planner_settings`` are the methods' settings objects (None: their defaults)."""
    clock = Stopwatch()
    gen, seed = make_rng(rng)
    if seed is None:
        seed = int(gen.integers(2**63 - 1))
    assign = registry.load("assignment", spec.assign)
    flight = flight_path(scenario, spec.planner, settings=planner_settings, rng=seed)
    base = tdo_settings or tdo_search.TdoSettings()
    settings = tdo_search.TdoSettings(**{**base.__dict__, "tdo": spec.tdo})
    stop = tdo_search.solve(scenario, flight.path, assign=assign, assign_settings=assign_settings,
                            settings=settings, rng=seed, callback=callback)
    return MissionResult(spec=spec, flight=flight, stop=stop, seed=seed, solve_time_s=clock.elapsed())
