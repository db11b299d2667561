"""``import uavfog``'s functions: thin, typed calls of ``compare.actions`` (docs/interface.md
"Python API"), each returning the library's own result object. Files are accepted wherever
an object is (a scenario path, a Moving AI ``.map`` for ``plan``, a decision file).
"""

from __future__ import annotations

import os

from compare import actions
from formulations import registry
from formulations.core import scenario as scenario_io
from formulations.core.grid import Grid
from formulations.core.model import Decision, Evaluation, Scenario
from formulations.core.result import SolveResult
from formulations.mission.global_stop import GlobalResult
from formulations.mission.run import MissionResult
from formulations.paths.graph import PathResult

PathLike = str | os.PathLike


def scenario(preset: str = "paper", seed: int | None = None, *, eps: float | None = None,
             overrides: dict | None = None, map: PathLike | None = None, out: PathLike | None = None) -> Scenario:
    """A seeded scenario (``uavfog scenario``); ``out`` also writes it as a scenario file."""
    scen = actions.make_scenario(preset, seed, eps=eps, overrides=overrides, map_path=map)
    if out is not None:
        scenario_io.save(scen, out)
    return scen


def solve(scen: Scenario | PathLike, method: str = "best", *, at=None, options: dict | None = None,
          seed: int | None = None, time_limit: float | None = None) -> SolveResult:
    """One assignment method at UAV position ``at`` (metres; default the start; a fleet: one
    ``(x, y)`` per UAV, ``at=[(x, y), ...]``), its settings the defaults with ``options``
    applied (``{"termination.max_iterations": 20, "n_particles": 10}`` or nested dicts;
    ``uavfog.methods()`` lists them) (``uavfog solve``)."""
    return actions.solve(actions.as_scenario(scen), method, at=at, options=options, time_limit=time_limit, seed=seed)


def plan(where: Scenario | Grid | PathLike, planner: str = "exact", *, start=None, goal=None,
         options: dict | None = None, seed: int | None = None, time_limit: float | None = None) -> PathResult:
    """One planner (``uavfog plan``): on a grid or ``.map`` between cells ``start`` and ``goal``;
    on a scenario between points in metres, default the UAV start and the target MD."""
    if isinstance(where, (str, os.PathLike)):
        where = actions.load_map(where) if actions.is_map(where) else actions.load_scenario(where)
    return actions.plan(where, planner, start=start, goal=goal, options=options, time_limit=time_limit, seed=seed)


def mission(scen: Scenario | PathLike, method: str | None = "tdo", *, planner: str | None = None,
            assign: str | None = None, stop: str | None = None, search: str = "bound", jobs: int = 1,
            seed: int | None = None, time_limit: float | None = None, assign_options: dict | None = None,
            planner_options: dict | None = None, stop_options: dict | None = None) -> MissionResult | GlobalResult:
    """A mission (``uavfog mission``): a combination (``method``: ``ca``, ``tdo``, ``aco``,
    ``ours``, ``global``; None: the paper's TDO) with ``planner``/``assign``/``stop``
    (``end``, ``search``, ``global``) overridden, through ``formulations.mission.run.run``.
    ``time_limit`` (s) bounds the whole call (status ``time_limit``, the best answer so far).
    ``*_options`` set the assignment method's, the planner's and the stop's settings
    (``TdoSettings``, or ``GlobalSettings`` for ``global``)."""
    return actions.mission(actions.as_scenario(scen), method, planner=planner, assign=assign, stop=stop, search=search,
                           jobs=jobs, seed=seed, time_limit=time_limit, assign_options=assign_options,
                           planner_options=planner_options, stop_options=stop_options)


def evaluate(scen: Scenario | PathLike, decision: Decision | SolveResult | dict | PathLike, at=None) -> Evaluation:
    """The model's verdict on a decision, a solve result or a decision file at ``at`` (as for
    ``solve``: one position per UAV) (``uavfog evaluate``)."""
    return actions.evaluate(actions.as_scenario(scen), decision, at)


def methods(kind: str | None = None) -> tuple[registry.MethodSpec, ...]:
    """The registered methods, built-in and plug-in (``uavfog methods``)."""
    return tuple(s for k in (registry.KINDS if kind is None else (kind,)) for s in registry.specs(k))
