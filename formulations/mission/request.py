"""A mission's request, resolved once (docs/architecture.md "Requests", docs/interface.md
"mission"): what ``formulations.mission.run.run`` flies.

A mission is a ``MissionSpec``: a planner, an assignment method and a stop kind
(``STOPS``): ``end`` (stop at the planned path's end), ``search`` (the stop search on the
planned path, ``formulations.mission.tdo``) or ``global`` (the certified best stop over
every reachable free cell, ``formulations.mission.global_stop``; it flies its own grid
path, so it takes no planner). Named combinations are ``combinations()``: ours (``ours``,
``global``) and those other packages register (``register_combination``; the paper's
``ca``, ``tdo``, ``aco`` by ``heuristics.methods``); ``default()`` is the paper's TDO where
the heuristics are installed, else ``ours``.

``resolve_mission`` makes a ``MissionRequest`` from what a user gives (a combination's
name or a ``MissionSpec``, its parts overridden; the parts' options as
``formulations.request`` takes them; ``search`` and ``jobs`` of the stop search; a seed; a
time limit), for the command line, ``import uavfog``, the sweeps, the benchmark set and
the environments alike. It refuses up front (``InputError``, exit code 2) a method that
declares ``bound_only`` (a bound with no decision or path, e.g. ``relax``, ``euclid``), an
empty batch (there is no target MD and nothing to serve), a fleet (``n_uav > 1``: a
mission flies one UAV, docs/model.md section 12), options the stop kind does not use, and
settings that would allocate more than the cap on this scenario. Its ``seed`` is one
integer (drawn once when none is given): it drives the planner and every assignment solve,
and the result reports it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from formulations import options as method_options
from formulations import registry
from formulations.core.deadline import Deadline
from formulations.core.errors import PARAMETERS, InputError, Labels, named
from formulations.core.model import Scenario
from formulations.core.result import replay_seed
from formulations.core.settings import check_allocation, problem_sizes
from formulations.core.termination import check_time_limit
from formulations.mission.global_stop import GlobalSettings
from formulations.mission.search import TdoSettings
from formulations.positions import mission_ends
from formulations.sources import read_scenario

#: The straight segment start -> target (the paper's TDO path); other planners come from the registry.
STRAIGHT = "straight"
#: How a mission stops (module doc).
STOPS = ("end", "search", "global")


@dataclass(frozen=True, kw_only=True)
class MissionSpec:
    """One combination: planner (None for ``global``), assignment method, stop kind."""

    planner: str | None
    assign: str
    stop: str

    def __post_init__(self):
        check_stop(self.stop)
        check_planner(self.planner, self.stop)


def check_stop(stop: str, label: str = "stop") -> None:
    """A stop kind is one of ``STOPS``."""
    if stop not in STOPS:
        raise InputError(f"{label}: unknown stop kind {stop!r} (expected one of {', '.join(STOPS)})")


def check_planner(planner: str | None, stop: str, label: str = "planner") -> None:
    """The global stop takes no planner (it flies its own grid path); a path stop needs one."""
    if stop == "global" and planner is not None:
        raise InputError(f"{label}: not used by the global stop (it searches every reachable cell)")
    if stop != "global" and planner is None:
        raise InputError(f"{label}: a {stop!r} mission needs a planner ({STRAIGHT} or a registered one)")


#: The combinations of ``formulations``'s own methods; other packages add theirs with
#: ``register_combination`` (the paper's, by ``heuristics.methods``).
_COMBINATIONS = {
    "ours": MissionSpec(planner="exact", assign="best", stop="search"),
    "global": MissionSpec(planner=None, assign="best", stop="global"),
}
#: The name of the mission when nothing is chosen (``default``).
_default_name = "ours"


def register_combination(name: str, spec: MissionSpec, *, default: bool = False) -> None:
    """Add a named combination (``default``: the mission when nothing is chosen)."""
    global _default_name
    _COMBINATIONS[name] = spec
    if default:
        _default_name = name


def combinations() -> dict[str, MissionSpec]:
    """Every named combination, those of the installed packages first (the registry's
    entry points register them when it loads them, ``registry.load_plugins``)."""
    registry.load_plugins()
    own = ("ours", "global")
    return {**{k: v for k, v in _COMBINATIONS.items() if k not in own}, **{k: _COMBINATIONS[k] for k in own}}


def default() -> MissionSpec:
    """The mission when nothing is chosen: the paper's TDO where the heuristics are
    installed (they declare it), else ``ours``, which ``formulations`` runs by itself."""
    registry.load_plugins()
    return _COMBINATIONS[_default_name]


def method_name(spec: MissionSpec) -> str:
    """The name of a registered combination, else ``planner+assign+stop`` (``assign+global``)."""
    for name, s in combinations().items():
        if s == spec:
            return name
    return "+".join(p for p in (spec.planner, spec.assign, spec.stop) if p is not None)


def usable(kind: str) -> tuple[str, ...]:
    """The registered methods of ``kind`` a mission can use: those not ``bound_only``
    (plus ``straight`` for planners)."""
    names = registry.names(kind, without="bound_only")
    return (STRAIGHT, *names) if kind == "planner" else names


def serving_method(name: str, option: str = "assign") -> registry.MethodSpec:
    """The registered assignment method ``name`` that serves a batch (a stream's nodes, an
    environment's steps); ``InputError`` (one line, naming ``option`` and the usable
    methods) when it is unknown or ``bound_only``."""
    spec = registry.get("assignment", name)
    if "bound_only" in spec.capabilities:
        raise InputError(f"{option}: {name!r} returns a bound, not a decision, so it cannot serve a batch; "
                         f"use one of {', '.join(usable('assignment'))}")
    return spec


@dataclass(frozen=True, kw_only=True, eq=False)
class MissionRequest:
    """A mission, checked: the scenario, the combination, the UAV's start positions
    (``starts``, a ``(U, 2)`` array; a mission flies one UAV) and the target MD's position, the cells a
    planner runs between, each part's settings (``planner_settings`` None for the straight
    path and the global stop; ``stop_settings`` a ``TdoSettings`` or, for ``global``, a
    ``GlobalSettings``), the one seed and the deadline of the whole call."""

    scenario: Scenario
    spec: MissionSpec
    planner_spec: registry.MethodSpec | None
    starts: np.ndarray
    target: np.ndarray
    cells: tuple[tuple[int, int], tuple[int, int]]
    assign_settings: object
    planner_settings: object
    stop_settings: TdoSettings | GlobalSettings
    seed: int
    deadline: Deadline
    labels: Labels = PARAMETERS


def resolve_mission(scenario: Scenario | str | Path, method: str | MissionSpec | None = None, *,
                    planner: str | None = None, assign: str | None = None, stop: str | None = None,
                    search: str | None = None, jobs: int | None = None, seed=None, time_limit: float | None = None,
                    started: float | None = None, assign_options=None, planner_options=None, stop_options=None,
                    labels: Labels = PARAMETERS) -> MissionRequest:
    """The request of a mission on ``scenario`` (module doc; the inputs as
    ``formulations.request`` takes them). ``stop_options`` set the stop's settings
    (``TdoSettings``; ``GlobalSettings`` for ``global``), ``search`` and ``jobs`` two of the
    stop search's."""
    spec = combination(method, planner=planner, assign=assign, stop=stop, labels=labels)
    if spec.stop == "global":
        refuse_unused({"planner_options": planner_options or None, "search": search, "jobs": jobs}, labels)
    assign_spec, planner_spec = mission_parts(spec, labels)
    deadline = Deadline(check_time_limit(time_limit, labels["time_limit"]), since=started)
    scen = read_scenario(scenario, deadline, labels["time_limit"])
    if scen.n_tasks == 0:
        raise InputError("tasks: the batch is empty, so there is no target MD and nothing to serve")
    if scen.n_uav > 1:
        raise InputError(f"params.n_uav: a mission flies one UAV, the scenario has a fleet of {scen.n_uav} "
                         "(docs/model.md section 12); solve the fleet's batch at its positions with `uavfog solve`")
    stop_settings = stop_settings_of(spec, stop_options, search, jobs, labels)
    check_allocation(stop_settings, problem_sizes(scenario=scen), f"stop {spec.stop!r}")
    starts, target, cells = mission_ends(scen)
    return MissionRequest(
        scenario=scen, spec=spec, planner_spec=planner_spec, starts=starts, target=target, cells=cells,
        assign_settings=method_options.settings_from(assign_spec, assign_options, labels["assign_options"]),
        planner_settings=planner_settings_of(spec, planner_spec, planner_options, scen, labels["planner_options"]),
        stop_settings=stop_settings, seed=replay_seed(seed), deadline=deadline, labels=labels)


def combination(method: str | MissionSpec | None = None, *, planner: str | None = None, assign: str | None = None,
                stop: str | None = None, labels: Labels = PARAMETERS) -> MissionSpec:
    """A combination (``method``: a name of ``combinations()`` or a ``MissionSpec``; None:
    ``default()``) with its parts overridden. ``stop`` may switch a path method
    between ``end`` and ``search``; switching to or from ``global`` contradicts an explicit
    ``method``. A switch of stop kind takes that kind's default assignment unless ``assign``
    is given."""
    named = combinations()
    base = default() if method is None else method if isinstance(method, MissionSpec) else None
    if base is None:
        if method not in named:
            raise InputError(f"{labels['method']}: unknown method {method!r} (expected one of {', '.join(named)})"
                             f"{_part_hint(method)}")
        base = named[method]
    stop = base.stop if stop is None else stop
    check_stop(stop, labels["stop"])
    if method is not None and (stop == "global") != (base.stop == "global"):
        raise InputError(f"{labels['stop']}: {stop!r} contradicts method {method_name(base)!r} (stop {base.stop!r})")
    if stop == "global":
        check_planner(planner, stop, labels["planner"])
    if assign is None:
        assign = base.assign if stop == base.stop else (named["global"] if stop == "global" else default()).assign
    if stop != "global":
        planner = planner or base.planner or default().planner
    return MissionSpec(planner=planner, assign=assign, stop=stop)


def _part_hint(name: str) -> str:
    """For a ``method`` that names a mission's part instead of a combination: which option
    takes it (an assignment method is ``--assign``, a planner ``--planner``)."""
    for kind, flag in (("assignment", "assign"), ("planner", "planner")):
        if name in usable(kind):
            return (f"; {name!r} is {'an assignment method' if kind == 'assignment' else 'a planner'}: give it as "
                    f"--{flag} {name} ({flag}={name!r} in Python), e.g. --method {method_name(default())} --{flag} {name}")
    return ""


def refuse_unused(given: dict, labels: Labels) -> None:
    """The global stop takes no planner options, search or jobs (it searches every reachable cell)."""
    for key, value in given.items():
        if value is not None:
            raise InputError(f"{labels[key]}: not used by the global stop (it searches every reachable cell)")


def mission_parts(spec: MissionSpec, labels: Labels) -> tuple[registry.MethodSpec, registry.MethodSpec | None]:
    """The registered assignment method and planner (None: the straight path or the global
    stop) a mission uses; one that declares ``bound_only`` is refused."""
    parts = {"assignment": (spec.assign, labels["assign"])}
    if spec.planner not in (None, STRAIGHT):
        parts["planner"] = (spec.planner, labels["planner"])
    found = {}
    for kind, (name, label) in parts.items():
        with named(label):
            found[kind] = registry.get(kind, name)
        if "bound_only" in found[kind].capabilities:
            raise InputError(f"{label}: {name!r} returns a bound, not a {'decision' if kind == 'assignment' else 'path'}; "
                             f"a mission can use {', '.join(usable(kind))}")
    return found["assignment"], found.get("planner")


def planner_settings_of(spec: MissionSpec, planner_spec, options, scenario: Scenario, label: str):
    """The planner's settings: its defaults with the scenario's ``phi``, ``options`` applied
    (None for the straight path, which takes none, and for the global stop)."""
    if planner_spec is None:
        if spec.planner == STRAIGHT and options:
            raise InputError(f"{label}: the straight path takes no settings")
        return None
    return method_options.settings_from(planner_spec, options, label, defaults={"phi": scenario.params.phi})


def stop_settings_of(spec: MissionSpec, options, search: str | None, jobs: int | None, labels: Labels):
    """The stop's settings from ``options`` (``GlobalSettings`` for ``global``, else
    ``TdoSettings`` with ``search`` and ``jobs`` when given)."""
    cls = GlobalSettings if spec.stop == "global" else TdoSettings
    label = labels["stop_options"]
    settings = options if isinstance(options, cls) else method_options.build(cls, method_options.option_values(options, label), label)
    for key, value in (("search", search), ("jobs", jobs)):
        if value is not None:
            with named(labels[key]):
                settings = replace(settings, **{key: value})
    return settings
