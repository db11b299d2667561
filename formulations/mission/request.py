"""A mission's request, resolved once (docs/architecture.md "Requests", docs/interface.md
"mission"): what ``formulations.mission.run.run`` flies.

A mission is a ``MissionSpec``: a planner, an assignment method and a stop kind
(``STOPS``): ``end`` (stop at the planned path's end), ``search`` (the stop search on the
planned path, ``formulations.mission.tdo``) or ``global`` (the certified best stop over
every reachable free cell, ``formulations.mission.global_stop``; for a fleet the certified
placement, ``formulations.mission.fleet_stop``; it flies its own grid path, so it takes no
planner), ``kmeans`` or ``stay`` (a fleet's k-means placement, every UAV at its start:
``formulations.mission.fleet_missions``, no planner either; ``PLACEMENTS`` are the kinds
that place the UAVs themselves). Named combinations are ``combinations()``: ours
(``ours``, ``global``, ``kmeans``, ``stay``) and those other packages register
(``register_combination``; the paper's ``ca``, ``tdo``, ``aco`` by
``heuristics.methods``); ``default()`` is the paper's TDO where the heuristics are
installed, else ``ours``.

``resolve_mission`` makes a ``MissionRequest`` from what a user gives (a combination's
name or a ``MissionSpec``, its parts overridden; the parts' options as
``formulations.request`` takes them; ``search`` and ``jobs`` of the stop search; a seed; a
time limit), for the command line, ``import uavfog``, the sweeps, the benchmark set and
the environments alike. It refuses up front (``InputError``, exit code 2) a method that
declares ``bound_only`` (a bound with no decision or path, e.g. ``relax``, ``euclid``), an
empty batch (there is no target MD and nothing to serve), a fleet (``n_uav > 1``) on a
combination that has no fleet mission (``flies_a_fleet``: the ``PLACEMENTS`` and the stop
search on the straight path, each UAV's TDO; docs/model.md section 13), options the stop
kind does not use, and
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
STOPS = ("end", "search", "global", "kmeans", "stay")
#: The stop kinds that place the UAVs themselves (no planner, no stop search).
PLACEMENTS = ("global", "kmeans", "stay")


@dataclass(frozen=True, kw_only=True)
class MissionSpec:
    """One combination: planner (None for the ``PLACEMENTS``), assignment method, stop kind."""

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
    """A placement takes no planner (it flies its own grid path); a path stop needs one."""
    if stop in PLACEMENTS and planner is not None:
        raise InputError(f"{label}: {not_used(stop)}")
    if stop not in PLACEMENTS and planner is None:
        raise InputError(f"{label}: a {stop!r} mission needs a planner ({STRAIGHT} or a registered one)")


def not_used(stop: str) -> str:
    """Why a placement ``stop`` refuses a path option."""
    if stop == "global":
        return "not used by the global stop (it searches every reachable cell)"
    return f"not used by the {stop} stop (it places the UAVs on the grid itself)"


def flies_a_fleet(spec: MissionSpec) -> bool:
    """Whether the combination has a fleet mission (module doc)."""
    return spec.stop in PLACEMENTS or (spec.stop == "search" and spec.planner == STRAIGHT)


#: The combinations of ``formulations``'s own methods; other packages add theirs with
#: ``register_combination`` (the paper's, by ``heuristics.methods``).
_COMBINATIONS = {
    "ours": MissionSpec(planner="exact", assign="best", stop="search"),
    "global": MissionSpec(planner=None, assign="best", stop="global"),
    "kmeans": MissionSpec(planner=None, assign="best", stop="kmeans"),
    "stay": MissionSpec(planner=None, assign="best", stop="stay"),
}
#: The combinations of ``formulations``'s own, listed after those of other packages.
_OWN = ("ours", "global", "kmeans", "stay")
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
    return {**{k: v for k, v in _COMBINATIONS.items() if k not in _OWN}, **{k: _COMBINATIONS[k] for k in _OWN}}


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
    """A mission, checked: the scenario, the combination, the UAVs' start positions
    (``starts``, a ``(U, 2)`` array; more than one UAV only for a fleet mission) and the target MD's position, the cells a
    planner runs between, each part's settings (``planner_settings`` None for the straight
    path and the placements; ``stop_settings`` a ``TdoSettings``, for ``global`` a
    ``GlobalSettings``, None for ``kmeans`` and ``stay``), the one seed and the deadline of the whole call."""

    scenario: Scenario
    spec: MissionSpec
    planner_spec: registry.MethodSpec | None
    starts: np.ndarray
    target: np.ndarray
    cells: tuple[tuple[int, int], tuple[int, int]]
    assign_settings: object
    planner_settings: object
    stop_settings: TdoSettings | GlobalSettings | None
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
    (``TdoSettings``; ``GlobalSettings`` for ``global``; none for ``kmeans``, ``stay``),
    ``search`` and ``jobs`` two of the stop search's."""
    spec = combination(method, planner=planner, assign=assign, stop=stop, labels=labels)
    if spec.stop in PLACEMENTS:
        refuse_unused(spec.stop, {"planner_options": planner_options or None, "search": search, "jobs": jobs}, labels)
    assign_spec, planner_spec = mission_parts(spec, labels)
    deadline = Deadline(check_time_limit(time_limit, labels["time_limit"]), since=started)
    scen = read_scenario(scenario, deadline, labels["time_limit"])
    if scen.n_tasks == 0:
        raise InputError("tasks: the batch is empty, so there is no target MD and nothing to serve")
    if scen.n_uav > 1 and not flies_a_fleet(spec):
        raise InputError(f"params.n_uav: a fleet of {scen.n_uav} flies --stop {', '.join(PLACEMENTS)} or --stop "
                         f"search with --planner {STRAIGHT} (docs/model.md section 13), not {method_name(spec)!r}")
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
    between ``end`` and ``search``; switching to or from a placement (``PLACEMENTS``)
    contradicts an explicit ``method``. A switch of stop kind takes that kind's default assignment unless ``assign``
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
    placement = stop in PLACEMENTS
    if method is not None and stop != base.stop and (placement or base.stop in PLACEMENTS):
        raise InputError(f"{labels['stop']}: {stop!r} contradicts method {method_name(base)!r} (stop {base.stop!r})")
    if placement:
        check_planner(planner, stop, labels["planner"])
    if assign is None:
        assign = base.assign if stop == base.stop else (named[stop] if placement else default()).assign
    if not placement:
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


def refuse_unused(stop: str, given: dict, labels: Labels) -> None:
    """A placement takes no planner options, search or jobs (``not_used``)."""
    for key, value in given.items():
        if value is not None:
            raise InputError(f"{labels[key]}: {not_used(stop)}")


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
    (None for the straight path, which takes none, and for the placements)."""
    if planner_spec is None:
        if spec.planner == STRAIGHT and options:
            raise InputError(f"{label}: the straight path takes no settings")
        return None
    return method_options.settings_from(planner_spec, options, label, defaults={"phi": scenario.params.phi})


def stop_settings_of(spec: MissionSpec, options, search: str | None, jobs: int | None, labels: Labels):
    """The stop's settings from ``options`` (``GlobalSettings`` for ``global``, None for
    ``kmeans`` and ``stay``, which take none, else ``TdoSettings`` with ``search`` and
    ``jobs`` when given)."""
    label = labels["stop_options"]
    cls = stop_settings_class(spec.stop)
    if cls is None:
        if options:
            raise InputError(f"{label}: the {spec.stop} stop takes no settings")
        return None
    settings = options if isinstance(options, cls) else method_options.build(cls, method_options.option_values(options, label), label)
    for key, value in (("search", search), ("jobs", jobs)):
        if value is not None:
            with named(labels[key]):
                settings = replace(settings, **{key: value})
    return settings


def stop_settings_class(stop: str) -> type | None:
    """The settings of a stop kind: ``GlobalSettings`` for ``global``, none for ``kmeans``
    and ``stay``, ``TdoSettings`` for the path stops."""
    return GlobalSettings if stop == "global" else None if stop in PLACEMENTS else TdoSettings
