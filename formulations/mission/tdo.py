"""TDO, the paper's Algorithm 3 (travel distance optimisation), with an exact fast search:
the mission's stop point (docs/model.md section 7, docs/tdo.md).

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

from formulations.core import flight
from formulations.core.model import Scenario
from formulations.core.result import make_rng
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
from formulations.mission.slots import SlotLinks, slot_positions

__all__ = ["BOUNDS", "SAFETY", "SEARCHES", "Bounder", "SlotLinks", "StopResult", "TdoRecord", "TdoSettings",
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
    (it holds the module's functions, not the module), so a parallel search can ship it.

    ``replay`` is ``module.replayer(scenario, settings=, seed=)`` for methods whose runs can be
    replayed along a piece (PSO, CA: ``heuristics.assignment.replay``), else None."""

    def __init__(self, module, scenario: Scenario, *, settings=None, seed: int):
        self.solve, self.scenario, self.settings, self.seed = module.solve, scenario, settings, seed
        make_replay = getattr(module, "replayer", None)
        self.replay = make_replay(scenario, settings=settings, seed=seed) if make_replay is not None else None

    def __call__(self, q):
        return self.solve(self.scenario, at=q, settings=self.settings, rng=self.seed)


def slot_solver(module, scenario: Scenario, *, settings=None, seed: int) -> SlotSolver:
    """The slot solver of ``module`` at fixed ``seed`` (``SlotSolver``)."""
    return SlotSolver(module, scenario, settings=settings, seed=seed)


def solve(scenario: Scenario, path=None, *, assign=None, assign_settings=None, settings: TdoSettings | None = None,
          rng=None, callback=None) -> StopResult:
    """The mission's stop point on ``path`` (default: the straight segment from the UAV
    start to the target MD) with assignment module ``assign`` (default ``heuristics.assignment.ca``).

    ``rng`` gives the one seed used at every slot (drawn once from ``make_rng`` when not an
    int). With ``settings.tdo`` False only the path's end (and its start, for ``L_start``)
    is solved (methods without TDO).
    """
    from formulations.core.scenario import target_md

    if assign is None:
        from heuristics.assignment import ca as assign
    settings = settings or TdoSettings()
    gen, seed = make_rng(rng)
    if seed is None:
        seed = int(gen.integers(2**63 - 1))
    if path is None:
        path = np.stack([scenario.uav_start, scenario.mds[target_md(scenario)]])
    slots = slot_positions(path, scenario.params.v_max, scenario.params.L)
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed)
    if not settings.tdo:
        return end_only(scenario, slots, solve_at, callback=callback)
    if settings.search == "scan":
        return scan(scenario, slots, solve_at, callback=callback)
    return search(scenario, slots, solve_at, settings=settings, callback=callback)
