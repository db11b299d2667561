"""Sweep runner: runs with stable keys, per-key random streams, joblib and Dask backends.

A ``Run`` is one call of one method of the registry (``formulations.registry``): ``solve``
(an assignment method at a UAV position), ``plan`` (a trajectory planner from the UAV start
to the target MD), ``mission`` (``formulations.mission.run.run``) or ``stream`` (a stream of
``where["epochs"]`` batches priced by an assignment method: its certified hindsight optimum
and every online policy, on one set of node solves; docs/model.md section 11).
Its key is the SHA-256 of the canonical JSON of its inputs: the hash of the scenario file
bytes (``formulations.core.scenario.dumps``), the method, its full settings (every field of
the method's settings dataclass, defaults included), the position or mission options and
the root seed. The scenario itself is rebuilt in the worker from its spec (preset, seed,
overrides), and its hash is checked against the key's.

Random stream of a run (``run_seed``): the child of ``SeedSequence(root)`` at spawn key
``(words of the run key)``, i.e. exactly the ``SeedSequence`` that ``spawn`` creates at
that position of the tree; its first 63 bits are the run's integer seed. Streams of
different keys are independent (SeedSequence's guarantee for distinct spawn keys), and a
run gets the same stream however the sweep is ordered, split, resumed or distributed.

Backends: ``local`` (joblib on ``jobs`` processes; in-process when ``jobs == 1``) and
``dask`` (``dask.distributed.Client`` at ``scheduler``, or a ``LocalCluster``). Results are
written to the store by the calling process as they arrive, one transaction per run.

Methods registered at run time (``formulations.registry.register`` in a script, not an
entry point) exist only in the calling process, so the specs of every method the pending
runs use travel with each run (``used_specs``) and a worker registers them before it
executes it (``execute_with``); a worker imports a method's module by its name, so a
method whose module is ``__main__`` (or is not importable by name) is refused before the
first run (``check_importable``), with the fix.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import sys
import time
import traceback
from contextlib import ExitStack, contextmanager
from dataclasses import asdict, dataclass
from functools import lru_cache

import numpy as np

from compare.progress import Progress
from compare.store import NodeStore, Store, dumps
from formulations import registry
from formulations.core.errors import InputError, MethodError
from formulations.core.jobs import check_jobs
from formulations.registry import build_settings
from formulations.core import scenario as scenario_io
from formulations.core.model import Scenario
from formulations import request as requests
from formulations.core.result import json_value
from formulations.mission import run as mission
from formulations.mission.global_stop import GlobalSettings
from formulations.mission.request import PLACEMENTS, STRAIGHT, MissionSpec, resolve_mission, stop_settings_class
from formulations.mission.search import TdoSettings
from formulations.stream import hindsight, policies
from formulations.stream import request as stream_request
from formulations.stream.model import Stream, StreamResult
from formulations.stream.nodes import Nodes

KINDS = ("solve", "plan", "mission", "stream")
#: Output fields that measure wall time: excluded when comparing two sweeps' rows.
TIMING_FIELDS = frozenset({"solve_time_s", "wall_time_s", "elapsed_s", "search_time_s"})


class Unavailable(Exception):
    """A registered method whose module is not installed; the message names the module."""


@dataclass(frozen=True, kw_only=True)
class ScenarioSpec:
    """How a worker rebuilds a scenario: ``generate(preset_params(preset, overrides), seed)``."""

    preset: str
    seed: int
    overrides: tuple = ()  # sorted (name, value) pairs

    def build(self) -> Scenario:
        return _build(self)

    def to_json(self) -> dict:
        return {"preset": self.preset, "seed": self.seed, "overrides": dict(self.overrides)}


def scenario_spec(preset: str, seed: int, **overrides) -> ScenarioSpec:
    return ScenarioSpec(preset=preset, seed=int(seed), overrides=tuple(sorted(overrides.items())))


@lru_cache(maxsize=256)
def _build(spec: ScenarioSpec) -> Scenario:
    overrides = dict(spec.overrides)
    params = scenario_io.preset_params(spec.preset, overrides)
    return scenario_io.generate(params, spec.seed, preset=spec.preset, eps=scenario_io.fixed_eps(overrides, option="--set eps"))


@lru_cache(maxsize=256)
def scenario_hash(spec: ScenarioSpec) -> str:
    """SHA-256 of the scenario file bytes (``formulations.core.scenario.dumps``)."""
    return scenario_io.content_hash(_build(spec))


@dataclass(frozen=True, kw_only=True)
class Run:
    """One method call of a sweep; ``key`` identifies it in the store."""

    kind: str
    method: str
    scenario: ScenarioSpec
    scenario_hash: str
    settings: dict
    where: dict
    root: int
    key: str

    def inputs(self) -> dict:
        return {"kind": self.kind, "method": self.method, "scenario": self.scenario.to_json(),
                "scenario_hash": self.scenario_hash, "settings": self.settings, "where": self.where, "root": self.root}

    def __hash__(self):
        return hash(self.key)


def make_run(kind: str, method: str, spec: ScenarioSpec, *, root: int, settings: dict | None = None,
             where: dict | None = None) -> Run:
    """A run with its full settings resolved and its key computed; ``Unavailable`` if its
    method's module is not installed."""
    if kind not in KINDS:
        raise ValueError(f"unknown run kind {kind!r}")
    where = dict(where or {})
    full = full_settings(kind, method, where, settings or {})
    h = scenario_hash(spec)
    material = {"kind": kind, "method": method, "scenario_hash": h, "settings": full, "where": where, "root": int(root)}
    key = hashlib.sha256(dumps(material).encode()).hexdigest()
    return Run(kind=kind, method=method, scenario=spec, scenario_hash=h, settings=full, where=where, root=int(root), key=key)


def full_settings(kind: str, method: str, where: dict, values: dict) -> dict:
    """Every settings field (defaults included) as JSON; a mission has three parts:
    ``{"assign": <method's settings>, "search": TdoSettings, "planner": <planner's settings or {}>}``,
    a ``global`` mission two: ``{"assign": ..., "global": GlobalSettings}`` (it plans its own
    grid path), a ``kmeans`` or ``stay`` mission one (``assign``); a stream ``{"assign": ..., "hindsight": HindsightSettings}``."""
    if kind == "stream":
        return {"assign": full_settings("solve", method, {}, values.get("assign", {})),
                "hindsight": _plain(asdict(build_settings(hindsight.HindsightSettings, values.get("hindsight", {}))))}
    if kind != "mission":
        settings = method_settings(kind, method, values)
        return {} if settings is None else _plain(asdict(settings))
    if where.get("stop") in PLACEMENTS:
        out = {"assign": full_settings("solve", method, {}, values.get("assign", {}))}
        if where["stop"] == "global":
            out["global"] = _plain(asdict(build_settings(GlobalSettings, values.get("global", {}))))
        return out
    out = {"assign": full_settings("solve", method, {}, values.get("assign", {})),
           "search": _plain(asdict(build_settings(TdoSettings, values.get("search", {})))), "planner": {}}
    planner = where.get("planner", "straight")
    if planner != "straight":
        out["planner"] = full_settings("plan", planner, {}, values.get("planner", {}))
    return out


def _plain(obj):
    return json.loads(dumps(obj))


def run_seed(root: int, key: str) -> int:
    """The run's integer seed: the SeedSequence child of ``root`` at spawn key = 4 words of ``key``."""
    words = tuple(int(w) for w in np.frombuffer(bytes.fromhex(key[:32]), dtype=">u4"))
    child = np.random.SeedSequence(int(root), spawn_key=words)
    return int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))


# ---------------------------------------------------------------------------------------
# Methods come from the one registry (formulations.registry)
# ---------------------------------------------------------------------------------------

REGISTRY_KIND = {"solve": "assignment", "plan": "planner"}


def method_spec(kind: str, method: str) -> registry.MethodSpec:
    """The registry's spec of a ``solve`` or ``plan`` method (InputError if unknown)."""
    return registry.get(REGISTRY_KIND[kind], method)


def method_module(kind: str, method: str) -> registry.Method:
    """A method with its entry point behind the gate (``registry.Method``: every answer a
    sweep stores is vetted), or ``Unavailable("<module> missing")`` if it is not installed."""
    spec = method_spec(kind, method)
    try:
        spec.load()
    except MethodError as exc:
        raise Unavailable(str(exc)) from None
    except InputError:
        raise Unavailable(f"{spec.module} missing") from None
    return registry.Method(spec)


def method_settings(kind: str, method: str, values: dict):
    """The method's settings object from plain values (None for a method without settings)."""
    method_module(kind, method)
    return method_spec(kind, method).make_settings(values)


# ---------------------------------------------------------------------------------------
# Execution of one run (in a worker)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """What one run gave: its outputs, or its error and whether a re-run can change it
    (``retryable``: the machine ran out of memory or a file/OS call failed; any other error
    comes from the run's inputs and seed, which a re-run repeats)."""

    key: str
    outputs: dict | None
    error: str | None
    wall_time_s: float
    retryable: bool = False


def execute(run: Run) -> Outcome:
    """Run one method call; never raises (an exception becomes ``Outcome.error``)."""
    started = time.perf_counter()
    try:
        outputs = _execute(run)
        return Outcome(run.key, outputs, None, time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 -- recorded in the store's failures table, retried next sweep
        detail = traceback.format_exception_only(type(exc), exc)[-1].strip()
        return Outcome(run.key, None, detail, time.perf_counter() - started, retryable=isinstance(exc, (MemoryError, OSError)))


def execute_with(specs: tuple[registry.MethodSpec, ...], run: Run) -> Outcome:
    """``execute`` in a worker process, after registering the caller's ``specs`` there
    (methods registered at run time exist only in the process that registered them)."""
    for spec in specs:
        registry.register(spec, replace_existing=True)
    return execute(run)


def used_specs(runs) -> tuple[registry.MethodSpec, ...]:
    """The registry specs of every method the runs call: assignment methods (``solve`` and
    the missions' ``method``) and planners (``plan`` and the missions' ``planner``)."""
    names = {}
    for run in runs:
        kind = "assignment" if run.kind in ("mission", "stream") else REGISTRY_KIND[run.kind]
        names[(kind, run.method)] = None
        planner = run.where.get("planner", "straight") if run.kind == "mission" else "straight"
        if planner != "straight":
            names[("planner", planner)] = None
    return tuple(registry.get(kind, name) for kind, name in names)


def check_importable(specs) -> None:
    """InputError (before any run) naming a method whose module a worker process cannot
    import by name: one defined in the ``__main__`` script, or one not on ``sys.path``."""
    for spec in specs:
        module = sys.modules.get(spec.module)
        if spec.module.split(".")[0] == "__main__":
            where = "the script you ran (__main__)"
        elif module is not None and module.__spec__ is None:
            where = f"module {spec.module}, which exists only in this process (no file)"
        elif importlib.util.find_spec(spec.module) is None:
            where = f"module {spec.module}, which is not on sys.path"
        else:
            continue
        raise InputError(f"{spec.kind} method {spec.name!r} is defined in {where}, which a worker process cannot import: "
                         f"move it into a module file on sys.path (e.g. {spec.name}.py next to the script) and register "
                         f"MethodSpec(module=\"{spec.name}\", ...), or run with --jobs 1")


def _execute(run: Run) -> dict:
    scen = run.scenario.build()
    if scenario_hash(run.scenario) != run.scenario_hash:
        raise RuntimeError("scenario rebuilt from its spec does not match the key's hash")
    seed = run_seed(run.root, run.key)
    if run.kind == "mission":
        return _mission(run, scen, seed)
    if run.kind == "stream":
        return _stream(run, scen, seed)
    settings = method_settings(run.kind, run.method, run.settings)
    if run.kind == "solve":
        request = requests.resolve_solve(scen, run.method, at=run.where.get("at"), options=settings, seed=seed,
                                         free_cell=False)
        result = requests.solve(request)
        out = result.to_json()
        out["n_evaluations"] = int(result.n_evaluations)
        out["info"] = json_value(result.info)
        return out
    return requests.plan(requests.resolve_plan(scen, run.method, options=settings, seed=seed)).to_json()


def _mission(run: Run, scen: Scenario, seed: int) -> dict:
    """A mission (docs/model.md section 7) of assignment method ``run.method``, by the one
    mission entry point ``formulations.mission.run.run``; the row is ``MissionResult.to_json``.

    ``where``: ``planner`` ("straight", the segment from the UAV start to the target MD, or a
    registered planner) and ``stop``: ``end`` (methods without TDO: stop at the path's end),
    ``search`` (the exact stop search, ``formulations.mission.tdo``) or ``global`` (the best
    stop anywhere, no planner; the row is ``GlobalResult.to_json``: ``L``, ``lower_bound``,
    ``stop_cell``, ``path``, ...; a fleet's certified placement, or ``kmeans``, ``stay``: the
    row is ``FleetMissionResult.to_json``, docs/interface.md section 6). Every path row carries ``L_start`` and ``L_end`` (both
    endpoints are solved with the run's seed), so a search row also gives its path's
    fly-to-the-end cost.
    """
    stop = run.where.get("stop", "end")
    planner = None if stop in PLACEMENTS else run.where.get("planner", STRAIGHT)
    spec = MissionSpec(planner=planner, assign=run.method, stop=stop)
    settings_class = stop_settings_class(stop)
    stop_settings = None if settings_class is None else build_settings(
        settings_class, run.settings["global" if stop == "global" else "search"])
    planner_settings = None if planner in (None, STRAIGHT) else method_settings("plan", planner, run.settings["planner"])
    request = resolve_mission(scen, spec, seed=seed, stop_options=stop_settings, planner_options=planner_settings,
                              assign_options=method_settings("solve", run.method, run.settings["assign"]))
    return json_value(mission.run(request).to_json())


def _stream(run: Run, scen: Scenario, seed: int) -> dict:
    """A stream of ``run.where["epochs"]`` batches priced by ``run.method`` with the run's seed
    at every node (docs/model.md section 11): the hindsight optimum (``J``, ``lower_bound``,
    ``status``, ``exact``, nodes solved and reachable) under ``"hindsight"``, and each
    online policy's ``J`` under its name, all from one ``Nodes`` (so the policies and the
    optimum price every node alike)."""
    flow = Stream(scen, int(run.where["epochs"]))
    nodes = Nodes(flow, run.method, settings=method_settings("solve", run.method, run.settings["assign"]), seed=seed)
    best = hindsight.solve(flow, nodes, settings=build_settings(hindsight.HindsightSettings, run.settings["hindsight"]))
    out = {"epochs": flow.epochs, "hindsight": {k: best.to_json()[k] for k in STREAM_FIELDS}}
    for name in policies.POLICIES:
        out[name] = {"J": policies.run(flow, nodes, policies.make_policy(name)).J}
    return json_value(out)


#: The hindsight keys a stream row keeps (docs/interface.md "stream").
STREAM_FIELDS = ("J", "lower_bound", "status", "exact", "n_solved", "n_reachable")


# ---------------------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class Failure:
    """A failed run: which method, its error line, and whether a re-run can fix it."""

    kind: str
    method: str
    error: str
    retryable: bool

    def sentence(self) -> str:
        fix = ("a re-run retries it" if self.retryable else
               "a re-run fails the same way (same inputs, same seed): fix the method, its settings or its installation")
        return f"first failure: {self.kind} {self.method!r}: {self.error}; {fix}"


@dataclass(frozen=True, kw_only=True)
class SweepStats:
    total: int
    resumed: int
    done: int
    failed: int
    wall_time_s: float
    first_failure: Failure | None = None


def run_sweep(runs, store: Store, *, backend: str = "local", jobs: int = 1, scheduler: str | None = None,
              label: str = "sweep", progress: bool = True) -> SweepStats:
    """Execute the runs whose keys the store lacks, writing each result as it arrives
    (``jobs``: ``formulations.core.jobs.check_jobs``).

    Out of process (``jobs > 1`` or ``dask``) every run carries the specs of the methods the
    pending runs use; InputError before the first run if a worker could not import one."""
    check_jobs(jobs, "jobs")
    started = time.perf_counter()
    unique = {r.key: r for r in runs}
    finished = store.finished(unique)
    pending = [unique[k] for k in sorted(unique) if k not in finished]
    specs = used_specs(pending)
    if pending and (backend != "local" or jobs > 1):
        check_importable(specs)
    done = failed = 0
    first = None
    with Progress(label, total=len(unique), initial=len(finished), unit="run", enabled=progress) as bar:
        for outcome in _outcomes(pending, specs, backend, jobs, scheduler):
            run = unique[outcome.key]
            if outcome.error is None:
                store.add(run.key, run.kind, run.method, run.inputs(), outcome.outputs, outcome.wall_time_s)
                done += 1
            else:
                store.fail(run.key, run.kind, run.method, run.inputs(), outcome.error)
                failed += 1
                first = first or Failure(kind=run.kind, method=run.method, error=outcome.error, retryable=outcome.retryable)
            bar.update(len(finished) + done + failed, f"{failed} failed" if failed else "")
    return SweepStats(total=len(unique), resumed=len(finished), done=done, failed=failed,
                      wall_time_s=time.perf_counter() - started, first_failure=first)


def _outcomes(pending: list[Run], specs: tuple, backend: str, jobs: int, scheduler: str | None):
    if not pending:
        return
    if backend == "local":
        if jobs == 1:
            yield from map(execute, pending)
            return
        from joblib import Parallel, delayed

        yield from Parallel(n_jobs=jobs, return_as="generator_unordered")(delayed(execute_with)(specs, r) for r in pending)
    elif backend == "dask":
        yield from _dask_outcomes(pending, specs, jobs, scheduler)
    else:
        raise ValueError(f"unknown backend {backend!r} (expected local or dask)")


@contextmanager
def dask_client(jobs: int, scheduler: str | None):
    """A ``dask.distributed.Client`` at ``scheduler``, or on a ``LocalCluster`` of ``jobs``
    single-threaded workers (processes when ``jobs > 1``), closed on exit."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=jobs > 1,
                               dashboard_address=None)
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _dask_outcomes(pending: list[Run], specs: tuple, jobs: int, scheduler: str | None):
    from dask.distributed import as_completed

    with dask_client(jobs, scheduler) as client:
        futures = client.map(execute_with, [specs] * len(pending), pending, key=[f"uavfog-{r.key}" for r in pending], pure=False)
        for future in as_completed(futures):
            yield future.result()


def _call(function, args):
    return function(*args)


class DaskMap:
    """``mapper(function, items) -> results`` (in order) on a Dask client: how a stream's
    nodes are solved on a cluster (``formulations.stream.nodes``); ``client`` from ``dask_client``."""

    def __init__(self, client):
        self.client = client

    def __call__(self, function, items) -> list:
        futures = self.client.map(_call, [function] * len(items), list(items), pure=False)
        return self.client.gather(futures)


#: Where a stream's nodes are solved: joblib processes here, or a Dask cluster.
BACKENDS = ("local", "dask")


def check_backend(backend: str, label: str = "backend") -> str:
    """``local`` (joblib) or ``dask``; InputError naming ``label`` otherwise."""
    if backend not in BACKENDS:
        raise InputError(f"{label}: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    return backend


def run_stream(request: stream_request.StreamRequest, *, db=None, backend: str = "local", scheduler: str | None = None,
               callback=None) -> StreamResult:
    """Run a stream request (``formulations.stream.request.run``) with its nodes kept in the
    results store ``db`` (a rerun resumes; None: not kept) and solved on ``backend``
    (``local``: the request's joblib workers; ``dask``: a cluster at ``scheduler``, or a
    local one of the request's ``jobs`` workers)."""
    with ExitStack() as stack:
        store = NodeStore(stack.enter_context(Store(db))) if db is not None else None
        mapper = DaskMap(stack.enter_context(dask_client(request.jobs, scheduler))) if backend == "dask" else None
        return stream_request.run(request, store=store, mapper=mapper, callback=callback)


def comparable(outputs: dict) -> dict:
    """``outputs`` without wall-time fields (for comparing two sweeps' rows)."""
    return {k: comparable(v) if isinstance(v, dict) else v for k, v in outputs.items() if k not in TIMING_FIELDS}

