"""The stop search on a planned path (the mission's stop kinds ``search`` and ``end``): TDO,
the paper's Algorithm 3 (travel distance optimisation), with an exact fast search
(docs/model.md section 7, docs/tdo.md). The paper's method ``tdo`` (``formulations.mission.run.METHODS``)
is the straight path with this search.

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
from formulations.core import flight
from formulations.core.model import Scenario
from formulations.core.result import make_rng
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
from formulations.core.deadline import NEVER, Deadline
from formulations.core.termination import takes_time_limit, time_limit_of, with_time_limit
from formulations.mission.slots import SlotLinks, slot_positions

#: The assignment method of the paper's TDO (CA), the default of every path mission.
DEFAULT_ASSIGN = "ca"
#: The least time limit handed to a solve (s): time limits must be positive.
MIN_TIME_LIMIT = 1e-3
#: The stop kinds on a planned path: the stop search, or the path's end.
PATH_STOPS = ("search", "end")

__all__ = ["DEFAULT_ASSIGN", "PATH_STOPS", "BOUNDS", "SAFETY", "SEARCHES", "Bounder", "SlotLinks", "StopResult", "TdoRecord", "TdoSettings",
           "certified_objective", "cheap_bound", "end_only", "flight_energy", "movement_energy", "scan", "search",
           "SlotSolver", "slot_positions", "slot_solver", "solve", "stop_cost"]


def movement_energy(scenario: Scenario) -> float:
    """``E_u``, the energy of one flying slot (``formulations.core.flight.slot_energy``)."""
    return flight.slot_energy(scenario.params)


def flight_energy(scenario: Scenario, t: int) -> float:
    """The weighted flight term of t slots, ``eps t E_u`` (``formulations.core.flight.flight_energy``)."""
    return flight.flight_energy(scenario.params, t)


class SlotSolver:
    """``q -> solve(scenario, at=q, settings=settings, rng=seed)``: the same seed at every slot,
    so a seeded heuristic is a deterministic function of q (what ``search`` needs). Picklable
    (it holds the method's functions, not its module), so a parallel search can ship it.

    ``replay`` is the method's ``replayer(scenario, settings=, seed=, callback=)`` when its spec
    declares the ``replay`` capability (``formulations.registry``; docs/tdo.md "Declaring
    replay"), else None. With a ``deadline`` (``formulations.core.deadline``) every solve
    gets ``deadline.tick`` as its callback, and a method that takes a time limit gets the
    time left as its own; ``last`` solves once more within what is left (the answer of a
    search that was cut before it had one)."""

    def __init__(self, spec: registry.MethodSpec, scenario: Scenario, *, settings=None, seed: int,
                 deadline: Deadline = NEVER):
        if spec.kind != "assignment":
            raise ValueError(f"slot_solver: {spec.name!r} is a {spec.kind}, not an assignment method")
        self.solve, self.scenario, self.settings, self.seed = spec.entry, scenario, settings, seed
        self.deadline = deadline
        self.limited = deadline.at is not None and takes_time_limit(spec.settings_class())
        self.spec_settings = spec.settings_class()
        callback = None if deadline.at is None else deadline.tick
        self.replay = (spec.load().replayer(scenario, settings=settings, seed=seed, callback=callback)
                       if "replay" in spec.capabilities else None)

    def __call__(self, q):
        if self.deadline.at is None:
            return self.solve(self.scenario, at=q, settings=self.settings, rng=self.seed)
        settings = self._within(self.deadline.remaining()) if self.replay is None else self.settings
        return self.solve(self.scenario, at=q, settings=settings, rng=self.seed, callback=self.deadline.tick)

    def last(self, q):
        """The solve at q with no more than the time left as its limit (methods that take one)."""
        return self.solve(self.scenario, at=q, settings=self._within(self.deadline.remaining() or 0.0), rng=self.seed)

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


def solve(scenario: Scenario, path=None, *, assign: str = DEFAULT_ASSIGN, assign_settings=None,
          settings: TdoSettings | None = None, stop: str = "search", rng=None, callback=None,
          deadline: Deadline = NEVER) -> StopResult:
    """The mission's stop point on ``path`` (default: the straight segment from the UAV
    start to the target MD) with the registered assignment method ``assign``.

    ``stop``: ``search`` (the stop search of ``settings.search``) or ``end`` (only the path's
    end, and its start for ``L_start``, are solved: methods without TDO). ``rng`` gives the
    one seed used at every slot (drawn once from ``make_rng`` when not an int). Past
    ``deadline`` the best slot solved so far, status ``time_limit``.
    """
    if stop not in PATH_STOPS:
        raise ValueError(f"stop must be one of {PATH_STOPS}, got {stop!r}")
    settings = settings or TdoSettings()
    gen, seed = make_rng(rng)
    if seed is None:
        seed = int(gen.integers(2**63 - 1))
    if path is None:
        path = np.stack([scenario.uav_start, scenario.mds[target_md(scenario)]])
    slots = slot_positions(path, scenario.params.v_max, scenario.params.L)
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed, deadline=deadline)
    if stop == "end":
        return end_only(scenario, slots, solve_at, callback=callback, deadline=deadline)
    if settings.search == "scan":
        return scan(scenario, slots, solve_at, callback=callback, deadline=deadline)
    return search(scenario, slots, solve_at, settings=settings, callback=callback, deadline=deadline)
