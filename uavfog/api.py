"""``import uavfog``'s functions (docs/interface.md "Python API"): each resolves its request
once (``formulations.request``, ``formulations.mission.request``,
``formulations.stream.request``), as the command line does, runs it and returns the library's own result object. Files are accepted wherever an
object is (a scenario path, a Moving AI ``.map`` or a shipped map's name for ``plan``, a
decision file).
"""

from __future__ import annotations

import os

from compare.sweep import check_backend, run_stream
from formulations import registry
from formulations import request as requests
from formulations.core import scenario as scenario_io
from formulations.core.grid import Grid
from formulations.core.model import Decision, Evaluation, Scenario
from formulations.core.result import SolveResult
from formulations.mission import run as mission_run
from formulations.mission.global_stop import GlobalResult
from formulations.mission.request import resolve_mission
from formulations.mission.run import MissionResult
from formulations.paths.graph import PathResult
from formulations.sources import make_scenario
from formulations.stream.model import StreamResult
from formulations.stream.request import resolve_stream
from heuristics import methods as _paper_methods  # noqa: F401  (registers the paper's methods)

PathLike = str | os.PathLike


def scenario(preset: str = "paper", seed: int | None = None, *, eps: float | None = None,
             overrides: dict | None = None, map: PathLike | None = None, out: PathLike | None = None) -> Scenario:
    """A seeded scenario (``uavfog scenario``); ``out`` also writes it as a scenario file."""
    scen = make_scenario(preset, seed, eps=eps, overrides=overrides, map_path=map)
    if out is not None:
        scenario_io.save(scen, out)
    return scen


def solve(scen: Scenario | PathLike, method: str = "best", *, at=None, options: dict | None = None,
          seed: int | None = None, time_limit: float | None = None, callback=None) -> SolveResult:
    """One assignment method at UAV position ``at`` (metres; default the start; a fleet: one
    ``(x, y)`` per UAV, ``at=[(x, y), ...]``), its settings the defaults with ``options``
    applied (``{"termination.max_iterations": 20, "n_particles": 10}`` or nested dicts;
    ``uavfog.methods()`` lists them) (``uavfog solve``)."""
    request = requests.resolve_solve(scen, method, at=at, options=options, seed=seed, time_limit=time_limit)
    return requests.solve(request, callback=callback)


def plan(where: Scenario | Grid | PathLike, planner: str = "exact", *, start=None, goal=None,
         options: dict | None = None, seed: int | None = None, time_limit: float | None = None) -> PathResult:
    """One planner (``uavfog plan``): on a grid or a map between cells ``start`` and ``goal``;
    on a scenario between points in metres, default the UAV start and the target MD."""
    request = requests.resolve_plan(where, planner, start=start, goal=goal, options=options, seed=seed,
                                    time_limit=time_limit)
    return requests.plan(request)


def mission(scen: Scenario | PathLike, method: str | None = "tdo", *, planner: str | None = None,
            assign: str | None = None, stop: str | None = None, search: str | None = None, jobs: int | None = None,
            seed: int | None = None, time_limit: float | None = None, assign_options: dict | None = None,
            planner_options: dict | None = None, stop_options: dict | None = None,
            callback=None) -> MissionResult | GlobalResult:
    """A mission (``uavfog mission``): a combination (``method``: ``ca``, ``tdo``, ``aco``,
    ``ours``, ``global``; None: the paper's TDO) with ``planner``/``assign``/``stop``
    (``end``, ``search``, ``global``) overridden, through ``formulations.mission.run.run``.
    ``search`` (``bound``, ``scan``) and ``jobs``: the stop search's (None: its defaults).
    ``time_limit`` (s) bounds the whole call (status ``time_limit``, the best answer so far).
    ``*_options`` set the assignment method's, the planner's and the stop's settings
    (``TdoSettings``, or ``GlobalSettings`` for ``global``)."""
    request = resolve_mission(scen, method, planner=planner, assign=assign, stop=stop, search=search, jobs=jobs,
                              seed=seed, time_limit=time_limit, assign_options=assign_options,
                              planner_options=planner_options, stop_options=stop_options)
    return mission_run.run(request, callback=callback)


def stream(scen: Scenario | PathLike, epochs: int | None = None, policy: str | None = None, *, trajectory=None,
           assign: str = "best", assign_options: dict | None = None, options: dict | None = None,
           seed: int | None = None, jobs: int = 1, time_limit: float | None = None, db: PathLike | None = None,
           backend: str = "local", scheduler: str | None = None) -> StreamResult:
    """A stream of ``epochs`` batches (``uavfog stream``): the certified hindsight optimum
    (``policy`` None or ``hindsight``), an online policy (``stay``, ``patrol``, ``busiest``,
    ``greedy``, ``receding``) or a given ``trajectory`` (one cell ``(x, y)`` per epoch, None
    for the start), every node priced by ``assign`` with one seed; ``db`` keeps the solved
    nodes (resumable); ``options`` the policy's or the search's settings."""
    check_backend(backend)
    request = resolve_stream(scen, epochs, policy, trajectory=trajectory, assign=assign, assign_options=assign_options,
                             options=options, seed=seed, jobs=jobs, time_limit=time_limit)
    return run_stream(request, db=db, backend=backend, scheduler=scheduler)


def evaluate(scen: Scenario | PathLike, decision: Decision | SolveResult | dict | PathLike, at=None) -> Evaluation:
    """The model's verdict on a decision, a solve result or a decision file at ``at`` (as for
    ``solve``: one position per UAV) (``uavfog evaluate``)."""
    return requests.evaluate(scen, decision, at)


def methods(kind: str | None = None) -> tuple[registry.MethodSpec, ...]:
    """The registered methods, built-in and plug-in (``uavfog methods``)."""
    return tuple(s for k in (registry.KINDS if kind is None else (kind,)) for s in registry.specs(k))
