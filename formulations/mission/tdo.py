"""The stop search on a planned path (the mission's stop kinds ``search`` and ``end``): TDO,
the paper's Algorithm 3 (travel distance optimisation), with an exact fast search
(docs/model.md section 7, docs/tdo.md). The paper's method ``tdo`` (a combination of ``formulations.mission.request.combinations()``,
registered by ``heuristics.methods``) is the straight path with this search.

This module is the stop search's entry point (``solve``) and keeps the public names of the
parts, which live in focused modules:

- ``formulations.mission.slots``: slot positions ``q(t)``, the links at every slot and the
  staircase pieces (where an MD enters or leaves range);
- ``formulations.mission.bounds``: certified lower bounds on ``S*`` over an interval of slots;
- ``formulations.mission.search``: ``TdoSettings``, ``StopResult``, the scan (Algorithm 3),
  the end-only stop and the exact staircase search, with its proof;
- ``formulations.core.flight``: the flight energy ``E_u`` (``flight_model`` paper | rotary).
"""

from __future__ import annotations

import numpy as np

from formulations import registry
from formulations.core.errors import one_line
from formulations.core.model import Scenario
from formulations.core.scenario import target_md
from formulations.mission.bounds import BOUNDS, SAFETY, Bounder, cheap_bound
from formulations.mission.search import (
    SEARCHES,
    StopResult,
    TdoRecord,
    TdoSettings,
    certified_objective,
    end_only,
    scan,
    search,
    stop_cost,
)
from formulations.core.deadline import NEVER, Deadline, Expired, OutOfTime
from formulations.core.termination import takes_time_limit, time_limit_of, with_time_limit
from formulations.mission.slots import SlotLinks, slot_positions

#: The least time limit handed to a solve (s): time limits must be positive.
MIN_TIME_LIMIT = 1e-3

__all__ = ["BOUNDS", "SAFETY", "SEARCHES", "Bounder", "SlotLinks", "StopResult", "TdoRecord", "TdoSettings",
           "certified_objective", "cheap_bound", "end_only", "scan", "search",
           "SlotSolver", "slot_positions", "slot_solver", "solve", "stop_cost"]


class SlotSolver:
    """``q -> solve(scenario, at=q, settings=settings, rng=seed)``: the same seed at every slot,
    so a seeded heuristic is a deterministic function of q (what ``search`` needs). Picklable
    (it holds the method's functions, not its module), so a parallel search can ship it.

    ``replay`` is the method's ``replayer(scenario, settings=, seed=, callback=)`` when its spec
    declares the ``replay`` capability (``formulations.registry``; docs/tdo.md "Declaring
    replay"), else None. With a ``deadline`` (``formulations.core.deadline``) a method that
    takes a time limit and is not replayed gets the time left as its own (and answers what
    it has at its end), every other solve gets ``deadline.tick`` as its callback (it stops
    at its next iteration past the deadline), and a solve whose set-up the time left cannot
    hold (``OutOfTime``) raises ``Expired``: the search is out of time. ``last`` solves once
    more within what is left (the answer of a search that was cut before it had one); when
    even that cannot start, the mission has no answer and is refused (``OutOfTime``)."""

    def __init__(self, spec: registry.MethodSpec, scenario: Scenario, *, settings=None, seed: int,
                 deadline: Deadline = NEVER):
        if spec.kind != "assignment":
            raise ValueError(f"slot_solver: {spec.name!r} is a {spec.kind}, not an assignment method")
        self.solve, self.scenario, self.settings, self.seed = spec.entry, scenario, settings, seed
        self.name, self.deadline = spec.name, deadline
        self.spec_settings = spec.settings_class()
        self.limited = deadline.at is not None and takes_time_limit(self.spec_settings)
        callback = None if deadline.at is None else deadline.tick
        self.replay = (spec.load().replayer(scenario, settings=settings, seed=seed, callback=callback)
                       if "replay" in spec.capabilities else None)

    def __call__(self, q):
        if self.deadline.at is None:
            return self.solve(self.scenario, at=q, settings=self.settings, rng=self.seed)
        own = self.limited and self.replay is None
        settings = self._within(self.deadline.remaining()) if own else self.settings
        try:
            return self.solve(self.scenario, at=q, settings=settings, rng=self.seed,
                              callback=None if own else self.deadline.tick)
        except OutOfTime:
            raise Expired from None

    def last(self, q):
        """The solve at q with no more than the time left as its limit (methods that take one)."""
        try:
            return self.solve(self.scenario, at=q, settings=self._within(self.deadline.remaining() or 0.0), rng=self.seed)
        except OutOfTime as exc:
            raise OutOfTime(f"--time-limit: the mission has no answer: its time ran out before one {self.name} solve "
                            f"could end ({one_line(exc)})") from None

    def _within(self, seconds: float | None):
        if not self.limited or seconds is None:
            return self.settings
        settings = self.settings if self.settings is not None else self.spec_settings()
        own = time_limit_of(settings)
        seconds = max(seconds, MIN_TIME_LIMIT)
        return with_time_limit(settings, seconds if own is None else min(own, seconds))


def slot_solver(assign: str, scenario: Scenario, *, settings=None, seed: int, deadline: Deadline = NEVER) -> SlotSolver:
    """The slot solver of the registered assignment method ``assign`` at fixed ``seed`` (``SlotSolver``)."""
    return SlotSolver(registry.get("assignment", assign), scenario, settings=settings, seed=seed, deadline=deadline)


def solve(scenario: Scenario, path=None, *, assign: str, assign_settings=None,
          settings: TdoSettings | None = None, stop: str = "search", seed: int, callback=None,
          deadline: Deadline = NEVER) -> StopResult:
    """The mission's stop point on ``path`` (default: the straight segment from the UAV
    start to the target MD) with the registered assignment method ``assign``.

    ``stop``: ``search`` (the stop search of ``settings.search``) or ``end`` (only the path's
    end, and its start for ``L_start``, are solved: methods without TDO), as a
    ``MissionSpec`` holds it. ``seed``: the one seed used at every slot. Past ``deadline``
    the best slot solved so far, status ``time_limit``.
    """
    settings = settings or TdoSettings()
    if path is None:
        path = np.stack([scenario.uav_start, scenario.mds[target_md(scenario)]])
    slots = slot_positions(path, scenario.params.v_max, scenario.params.L)
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed, deadline=deadline)
    if stop == "end":
        return end_only(scenario, slots, solve_at, callback=callback, deadline=deadline)
    if settings.search == "scan":
        return scan(scenario, slots, solve_at, callback=callback, deadline=deadline)
    return search(scenario, slots, solve_at, settings=settings, callback=callback, deadline=deadline)
