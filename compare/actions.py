"""What the subcommands do, as library functions (docs/interface.md "Python API").

The CLI (``compare.commands``) parses its arguments, calls these and prints; ``import
uavfog`` calls the same functions, so a command and its Python call give the same answer
for the same inputs and seed. Errors name the parameter (``at``, ``time_limit``,
``options``); the CLI checks its own options first, so its messages name the option.
Each function logs one INFO line saying what it runs (``formulations.core.log``).
"""

from __future__ import annotations

from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np

from compare import options as method_options
from compare.store import NodeStore, Store
from compare.sweep import DaskMap, dask_client
from formulations import registry
from formulations.core import scenario as scenario_io
from formulations.core.deadline import Deadline, OutOfTime, earliest
from formulations.core.errors import InputError
from formulations.core.grid import Grid, load_movingai
from formulations.core.jsonfile import load_json
from formulations.core.log import get_logger
from formulations.core.model import Decision, Evaluation, Scenario, decision_from_json
from formulations.core.model import evaluate as model_evaluate
from formulations.core.result import SolveResult
from formulations.core.termination import check_time_limit, with_time_limit
from formulations.data import shipped_map
from formulations.mission import global_stop
from formulations.mission import run as mission_run
from formulations.mission import search as stop_search
from formulations.core.jobs import check_jobs
from formulations.core.result import Stopwatch, make_rng
from formulations.paths.graph import PathResult, validate_endpoints
from formulations.stream import hindsight, policies
from formulations.stream.model import Stream, StreamResult, check_epochs, trajectory_array, trajectory_result
from formulations.stream.nodes import Nodes

log = get_logger(__name__)


def map_source(path: str | Path) -> Path:
    """What a map argument names: the file ``path`` when it exists, else the shipped map of
    that name (``Boston_0_256``, with or without ``.map``: ``formulations.data.shipped_map``),
    else ``path`` as given (reading it then says what is wrong)."""
    given = Path(path)
    return given if given.exists() else shipped_map(path) or given


def is_map(path: str | Path) -> bool:
    """Whether a file argument is a Moving AI map (a ``.map`` file, or a shipped map's name)."""
    return map_source(path).suffix == ".map"


def load_map(path: str | Path) -> Grid:
    """The grid of a Moving AI map file or shipped map (``map_source``)."""
    return load_movingai(map_source(path))


def load_scenario(path: str | Path, *, time_limit: float | None = None) -> Scenario:
    """A scenario file; a Moving AI map (``is_map``) is refused with the commands that take one.
    ``time_limit`` (s): refused (``deadline.OutOfTime``) when reading takes longer."""
    if is_map(path):
        raise InputError(f"{path}: this is a Moving AI map, not a scenario: use `uavfog plan {path}` "
                         f"or `uavfog scenario --map {path}`")
    return scenario_io.load(path, time_limit=time_limit)


def as_scenario(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def make_scenario(preset: str = "paper", seed: int | None = None, *, eps: float | None = None,
                  overrides: dict | None = None, map_path: str | Path | None = None) -> Scenario:
    """A seeded scenario from a preset, parameter overrides and an optional Moving AI map
    (docs/interface.md section 2): same arguments, same scenario."""
    params = scenario_io.preset_params(preset, overrides)
    eps = scenario_io.fixed_eps(overrides, eps)
    if map_path is not None:
        scen = scenario_io.scenario_from_map(map_source(map_path), params, seed, eps=eps)
    else:
        scen = scenario_io.generate(params, seed, preset=preset, eps=eps)
    log.info("scenario %s, seed %s: %d tasks, K=%d MDs, %dx%d grid with %d blocked cells, eps %g",
             scen.preset, scen.seed, scen.n_tasks, scen.K, scen.params.G, scen.params.G,
             int(scen.grid.blocked.sum()), scen.params.eps)
    return scen


def remaining(deadline: Deadline, time_limit: float | None) -> float | None:
    """What is left of a call's ``time_limit`` (s), counted from the call (``deadline``), when its
    method starts: checking the input, building the settings and loading the method's module
    count against it. None without a limit; ``OutOfTime`` when nothing is left."""
    left = deadline.remaining()
    if left is not None and left <= 0:
        raise OutOfTime(f"time_limit: the {time_limit:g} s were spent before the method could start; raise the limit")
    return left


def limited(settings, spec: registry.MethodSpec, deadline: Deadline, time_limit: float | None):
    """``settings`` with what is left of ``time_limit`` (``remaining``) as their own limit (unchanged without one)."""
    left = remaining(deadline, time_limit)
    return settings if left is None else with_time_limit(settings, left, method=spec.name)


def check_point(scenario: Scenario, point, name: str = "at") -> np.ndarray | None:
    """A position in metres inside the area and in a free cell (docs/interface.md section 1)."""
    if point is None:
        return None
    q = _in_area(point, name, scenario)
    if not scenario.grid.is_free(scenario.grid.cell_of(q)):
        raise InputError(f"{name}: point {q.tolist()} lies in an obstacle cell")
    return q


def solve(scenario: Scenario, method: str = "best", *, at=None, options: dict | None = None,
          time_limit: float | None = None, seed=None, callback=None, option: str = "options") -> SolveResult:
    """One registered assignment method on one batch at one UAV position (default: the start);
    ``time_limit`` (s) counts from this call (``remaining``)."""
    deadline = Deadline(check_time_limit(time_limit))
    spec = registry.get("assignment", method)
    q = check_point(scenario, at)
    settings = method_options.method_settings(spec, options, time_limit=time_limit, option=option)
    where = scenario.uav_start if q is None else q
    log.info("solve: %s on %d tasks, K=%d MDs, UAV at (%.6g, %.6g), seed %s, settings %s",
             spec.name, scenario.n_tasks, scenario.K, where[0], where[1], seed, settings)
    result = spec.entry(scenario, at=q, settings=limited(settings, spec, deadline, time_limit), rng=seed,
                        callback=callback)
    log.info("solve: %s: status %s, objective %s, lower bound %s, %d iterations, %.3g s", spec.name, result.status,
             result.objective, result.lower_bound, result.iterations or 0, result.solve_time_s)
    return result


def plan_problem(where: Grid | Scenario, start=None, goal=None) -> tuple[Grid, tuple[int, int], tuple[int, int], float]:
    """Grid, start cell, goal cell and phi: a grid takes cells (required), a scenario metres
    (default: the UAV start and the target MD, docs/model.md section 7)."""
    if isinstance(where, Grid):
        if start is None or goal is None:
            raise InputError("start/goal: a map needs start and goal cells")
        return where, _cell(start, "start"), _cell(goal, "goal"), 2.0
    if (start is None) != (goal is None):
        raise InputError("start/goal: give both or neither")
    grid = where.grid
    if start is None:
        points = where.uav_start, where.mds[scenario_io.target_md(where)]
    else:
        points = _in_area(start, "start", where), _in_area(goal, "goal", where)
    first, last = (tuple(int(v) for v in grid.cell_of(p)) for p in points)
    return grid, first, last, where.params.phi


def plan(where: Grid | Scenario, planner: str, *, start=None, goal=None, options: dict | None = None,
         time_limit: float | None = None, seed=None, option: str = "options") -> PathResult:
    """One registered planner between two cells of a grid, or from the UAV start to the
    target MD of a scenario (``plan_problem``). The planner's ``phi`` is the scenario's
    (2 on a map) unless ``options`` set it. ``time_limit`` (s) counts from this call (``remaining``)."""
    deadline = Deadline(check_time_limit(time_limit))
    grid, first, last, phi = plan_problem(where, start, goal)
    validate_endpoints(grid, first, last)
    spec = registry.get("planner", planner)
    cls = spec.settings_class()
    derived = {"phi": phi} if cls is not None and "phi" in {i.key for i in method_options.describe(cls)} else {}
    settings = method_options.method_settings(spec, {**derived, **method_options.nested(options, option)},
                                              time_limit=time_limit, option=option)
    log.info("plan: %s from cell %s to cell %s on a %dx%d grid with %d blocked cells, seed %s, settings %s",
             spec.name, first, last, grid.width, grid.height, int(grid.blocked.sum()), seed, settings)
    result = spec.entry(grid, first, last, settings=limited(settings, spec, deadline, time_limit), rng=seed)
    log.info("plan: %s: status %s, R %s, length %s, %.3g s", spec.name, result.status, result.R, result.length,
             result.solve_time_s)
    return result


def mission_spec(method: str | None = None, *, planner: str | None = None, assign: str | None = None,
                 stop: str | None = None) -> mission_run.MissionSpec:
    """A combination of ``formulations.mission.run.METHODS`` (``method``; None: ``run.DEFAULT``,
    the paper's TDO) with its parts overridden. ``stop`` may switch a path method between
    ``end`` and ``search``; switching to or from ``global`` contradicts an explicit ``method``.
    A switch of stop kind takes that kind's default assignment unless ``assign`` is given."""
    base = mission_run.DEFAULT
    if method is not None:
        if method not in mission_run.METHODS:
            raise InputError(f"method: unknown method {method!r} (expected one of {', '.join(mission_run.METHODS)})"
                             f"{_mission_part_hint(method)}")
        base = mission_run.METHODS[method]
    stop = base.stop if stop is None else stop
    if stop not in mission_run.STOPS:
        raise InputError(f"stop: unknown stop kind {stop!r} (expected one of {', '.join(mission_run.STOPS)})")
    if method is not None and (stop == "global") != (base.stop == "global"):
        raise InputError(f"stop: {stop!r} contradicts method {method!r} (stop {base.stop!r})")
    if stop == "global":
        if planner is not None:
            raise InputError("planner: not used by the global stop (it searches every reachable cell)")
    else:
        planner = planner or base.planner or mission_run.DEFAULT.planner
    if assign is None:
        assign = base.assign if stop == base.stop else (mission_run.METHODS["global"] if stop == "global"
                                                         else mission_run.DEFAULT).assign
    return mission_run.MissionSpec(planner=None if stop == "global" else planner, assign=assign, stop=stop)


def _mission_part_hint(name: str) -> str:
    """For a ``--method`` that names a mission's part instead of a combination: which
    option takes it (an assignment method is ``--assign``, a planner ``--planner``)."""
    for kind, flag in (("assignment", "assign"), ("planner", "planner")):
        if name in mission_run.usable(kind):
            return (f"; {name!r} is {'an assignment method' if kind == 'assignment' else 'a planner'}: give it as "
                    f"--{flag} {name} ({flag}={name!r} in Python), e.g. --method {mission_run.method_name(mission_run.DEFAULT)} --{flag} {name}")
    return ""


#: How ``mission`` names its three groups of options in errors (the CLI passes its flags).
MISSION_OPTIONS = ("assign_options", "planner_options", "stop_options")


def mission(scenario: Scenario, method: str | None = "tdo", *, planner: str | None = None, assign: str | None = None,
            stop: str | None = None, search: str = "bound", jobs: int = 1, seed=None, time_limit: float | None = None,
            assign_options: dict | None = None, planner_options: dict | None = None,
            stop_options: dict | None = None, callback=None, names: tuple[str, str, str] = MISSION_OPTIONS):
    """A mission through the one entry point ``formulations.mission.run.run``: a
    ``MissionResult`` (stop ``end``, ``search``) or a ``GlobalResult`` (stop ``global``).
    ``*_options`` set the assignment method's, the planner's and the stop's settings
    (``TdoSettings``; ``GlobalSettings`` for ``global``); ``time_limit`` (s) bounds the whole call,
    from this call on (``remaining``)."""
    deadline = Deadline(check_time_limit(time_limit))
    assign_name, planner_name, stop_name = names
    spec = mission_spec(method, planner=planner, assign=assign, stop=stop)
    assign_settings = method_options.method_settings(registry.get("assignment", spec.assign), assign_options, option=assign_name)
    if spec.stop == "global":
        if planner_options:
            raise InputError(f"{planner_name}: not used by the global stop (it searches every reachable cell)")
        planner_settings = None
        settings = method_options.build(global_stop.GlobalSettings, stop_options, stop_name)
    else:
        planner_settings = planner_settings_for(spec.planner, planner_options, planner_name)
        settings = method_options.build(stop_search.TdoSettings,
                                        {"search": search, "jobs": jobs, **method_options.nested(stop_options, stop_name)},
                                        stop_name)
    log.info("mission: %s (planner %s, assignment %s, stop %s) on %d tasks, seed %s, time limit %s; %s, %s, %s",
             mission_run.method_name(spec), spec.planner, spec.assign, spec.stop, scenario.n_tasks, seed, time_limit,
             assign_settings, planner_settings, settings)
    return mission_run.run(scenario, spec, settings=settings, assign_settings=assign_settings,
                           planner_settings=planner_settings, rng=seed, time_limit=remaining(deadline, time_limit),
                           callback=callback)


def planner_settings_for(planner: str, values: dict | None, option: str):
    """A mission planner's settings from ``values`` (None: its defaults); the straight path takes none."""
    if planner == mission_run.STRAIGHT:
        if values:
            raise InputError(f"{option}: the straight path takes no settings")
        return None
    spec = registry.get("planner", planner)
    return method_options.method_settings(spec, values, option=option) if values else None


def decision_object(path: str | Path) -> dict:
    """A decision JSON file: a decision object, or a solve result holding one."""
    obj = load_json(path, "decision")
    if isinstance(obj, dict) and isinstance(obj.get("decision"), dict):
        obj = obj["decision"]
    return obj


def as_decision(scenario: Scenario, decision: Decision | SolveResult | dict | str | Path) -> Decision:
    """A decision from a ``Decision``, a solve result, a decision object (docs/interface.md
    section 3, or a solve result's JSON holding one) or a file holding either."""
    source = "decision"
    if isinstance(decision, SolveResult):
        if decision.decision is None:
            raise InputError(f"decision: the {decision.method} result holds no decision (status {decision.status})")
        return decision.decision
    if isinstance(decision, (str, Path)):
        source, decision = str(decision), decision_object(decision)
    elif isinstance(decision, dict) and isinstance(decision.get("decision"), dict):
        decision = decision["decision"]
    if isinstance(decision, Decision):
        return decision
    return decision_from_json(decision, scenario, source=source)


def evaluate(scenario: Scenario, decision: Decision | SolveResult | dict | str | Path, at=None) -> Evaluation:
    """The model's verdict (docs/model.md section 4) on a decision (``as_decision``) at ``at``
    (metres; default: the UAV start)."""
    decision = as_decision(scenario, decision)
    q = check_point(scenario, at)
    log.info("evaluate: a decision of %d tasks at %s", scenario.n_tasks, "the UAV start" if q is None else tuple(q.tolist()))
    return model_evaluate(scenario, decision, q)


def _cell(value, name: str) -> tuple[int, int]:
    cell = np.asarray(value, dtype=float)
    if cell.shape != (2,) or not np.all(np.isfinite(cell)) or not np.all(cell == np.round(cell)):
        raise InputError(f"{name}: a map cell needs two integers (x, y), got {value!r}")
    if not np.all(np.abs(cell) < 2**31):
        raise InputError(f"{name}: cell {value!r} outside any map")
    return int(cell[0]), int(cell[1])


def _in_area(point, name: str, scenario: Scenario) -> np.ndarray:
    """A scenario point must lie in ``[0, S)^2`` (docs/interface.md section 1)."""
    q = np.asarray(point, dtype=float)
    if q.shape != (2,) or not np.all(np.isfinite(q)):
        raise InputError(f"{name}: expected two finite numbers (x, y), got {point!r}")
    S = scenario.params.S
    if not np.all((q >= 0) & (q < S)):
        raise InputError(f"{name}: point {q.tolist()} outside the area [0, {S:g})^2")
    return q


#: How ``stream`` names its two groups of options in errors (the CLI passes its flags).
STREAM_OPTIONS = ("assign_options", "options")
#: Where a stream's nodes are solved: joblib processes here, or a Dask cluster.
BACKENDS = ("local", "dask")
#: ``stream``'s policies: the online ones and the certified hindsight optimum.
STREAM_POLICIES = (*policies.POLICIES, "hindsight")


def stream(scenario: Scenario, epochs: int | None = None, policy: str | None = None, *, trajectory=None,
           assign: str = "best", assign_options: dict | None = None, options: dict | None = None, seed=None,
           jobs: int = 1, time_limit: float | None = None, db: str | Path | None = None, backend: str = "local",
           scheduler: str | None = None, callback=None, names: tuple[str, str] = STREAM_OPTIONS) -> StreamResult:
    """A stream of ``epochs`` batches (docs/model.md section 11): the trajectory of an online
    ``policy``, the certified hindsight optimum (``policy`` ``hindsight``, the default), or
    the cost of a given ``trajectory`` (one cell per epoch, None for the start), all priced
    by ``assign`` with one seed at every node. ``options`` set the policy's or the
    hindsight search's settings; ``db`` keeps the solved nodes (a results store: a rerun
    resumes); ``jobs`` workers (``backend`` ``local`` or ``dask``); ``time_limit`` (s)
    bounds the whole call; ``callback(done)`` after every round or epoch."""
    assign_name, option_name = names
    trajectory, epochs = stream_horizon(trajectory, epochs, policy)
    policy = None if trajectory is not None else stream_policy(policy)
    spec = mission_run.serving_method(assign)
    check_jobs(jobs, "jobs")
    check_backend(backend)
    end = Deadline(check_time_limit(time_limit))
    flow = Stream(scenario, epochs)
    settings = stream_settings(policy if trajectory is None else None, options, option_name)
    assign_settings = method_options.method_settings(spec, assign_options, option=assign_name)
    if seed is None:
        gen, _ = make_rng(None)
        seed = int(gen.integers(2**63 - 1))
    deadline = stream_deadline(flow, policy, settings, end)
    log.info("stream: %s over %d epochs of %s, assignment %s (%s), seed %s, %d workers (%s), time limit %s",
             "a given trajectory" if trajectory is not None else policy, epochs, scenario.preset, assign,
             assign_settings, seed, jobs, backend, time_limit)
    with _node_backends(db, backend, jobs, scheduler) as (store, mapper):
        nodes = Nodes(flow, assign, settings=assign_settings, seed=seed, jobs=jobs, mapper=mapper, store=store,
                      deadline=deadline)
        if trajectory is not None:
            return _scored(flow, nodes, trajectory)
        if policy == "hindsight":
            return hindsight.solve(flow, nodes, settings=settings, deadline=deadline,
                                   callback=None if callback is None else (lambda search: callback(nodes.n_solved)))
        return policies.run(flow, nodes, policies.make_policy(policy, settings), deadline=deadline,
                            callback=None if callback is None else (lambda epoch: callback(epoch + 1)))


def stream_deadline(flow: Stream, policy: str | None, settings, end: Deadline) -> Deadline:
    """The deadline of a stream's node solves and search: ``end`` (the whole call's), for
    ``hindsight`` the earlier of it and its ``termination.time_limit``, less the search's
    finishing work (``hindsight.search_deadline``)."""
    if policy != "hindsight":
        return end
    return hindsight.search_deadline(flow, earliest(end, Deadline(settings.termination.time_limit)))


def stream_horizon(trajectory, epochs, policy) -> tuple[np.ndarray | None, int]:
    """The trajectory as cells ``(H, 1, 2)`` (or None) and the horizon H: ``epochs``, or the
    trajectory's length; InputError for neither, a mismatch, or a trajectory with a policy."""
    if trajectory is None:
        if epochs is None:
            raise InputError("epochs: give the number of epochs (or a trajectory)")
        return None, check_epochs(epochs)
    if policy is not None:
        raise InputError("trajectory: a given trajectory is scored as it is; it takes no policy")
    if not isinstance(trajectory, (list, tuple, np.ndarray)):
        raise InputError("trajectory: must be a list of one cell [x, y] (or null for the start) per epoch")
    cells = trajectory_array(trajectory, len(trajectory) if epochs is None else check_epochs(epochs))
    return cells, len(cells)


def stream_policy(policy: str | None) -> str:
    """``policy`` (None: ``hindsight``) if it is one of ``STREAM_POLICIES``, else InputError."""
    policy = policy or "hindsight"
    if policy not in STREAM_POLICIES:
        raise InputError(f"policy: unknown policy {policy!r} (expected one of {', '.join(STREAM_POLICIES)})")
    return policy


def check_backend(backend: str) -> str:
    """``local`` (joblib) or ``dask``; InputError otherwise."""
    if backend not in BACKENDS:
        raise InputError(f"backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    return backend


def stream_settings(policy: str | None, values: dict | None, option: str):
    """The settings ``--option`` sets: ``HindsightSettings`` (hindsight), ``RecedingSettings``
    (receding); the other policies and a given trajectory take none."""
    cls = {"hindsight": hindsight.HindsightSettings, "receding": policies.RecedingSettings}.get(policy)
    if cls is None:
        if values:
            raise InputError(f"{option}: {'a given trajectory' if policy is None else f'policy {policy!r}'} takes no settings")
        return None
    return method_options.build(cls, values, option)


def _scored(flow: Stream, nodes: Nodes, cells) -> StreamResult:
    """A given trajectory priced by the model (every node solved)."""
    clock = Stopwatch()
    flow.actions(cells)
    values = nodes.values(list(enumerate(map(tuple, cells[:, 0].tolist()))))
    return trajectory_result(flow, cells, values, nodes=nodes, policy="given", solve_time_s=clock.elapsed())


@contextmanager
def _node_backends(db, backend: str, jobs: int, scheduler: str | None):
    """``(store, mapper)`` of a stream's nodes: a ``NodeStore`` on the results store ``db``
    (None without), and a Dask map for ``backend`` ``dask`` (None: joblib or in-process)."""
    with ExitStack() as stack:
        store = NodeStore(stack.enter_context(Store(db))) if db is not None else None
        mapper = DaskMap(stack.enter_context(dask_client(jobs, scheduler))) if backend == "dask" else None
        yield store, mapper
