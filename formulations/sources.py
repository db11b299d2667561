"""Where a request's inputs come from: scenario files, Moving AI maps (files or the shipped
ones by name), presets with a seed, and decision files (docs/interface.md sections 1-3).

``formulations.request`` and ``formulations.mission.request`` read their scenario, grid or
decision through these, for the command line and ``import uavfog`` alike; a file is read
within what is left of the request's deadline (``read_scenario``, ``read_where``).
"""

from __future__ import annotations

from pathlib import Path

from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError
from formulations.core.deadline import Deadline, OutOfTime
from formulations.core.grid import Grid, load_movingai
from formulations.core.jsonfile import load_json
from formulations.core.log import get_logger
from formulations.core.model import Decision, Scenario, decision_from_json
from formulations.core.result import SolveResult
from formulations.data import shipped_map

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


def as_scenario(scenario: Scenario | str | Path, *, time_limit: float | None = None) -> Scenario:
    """A scenario object as given, else the scenario file it names (``load_scenario``)."""
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario, time_limit=time_limit)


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


def read_scenario(scenario: Scenario | str | Path, deadline: Deadline, label: str = "time_limit") -> Scenario:
    """``scenario`` as given, or the file it names read within what is left of ``deadline``
    (the time limit named ``label``)."""
    if isinstance(scenario, Scenario):
        return scenario
    try:
        return as_scenario(scenario, time_limit=deadline.left(label))
    except OutOfTime as exc:
        raise OutOfTime(f"{label} {deadline.limit:g} s: {exc}; raise the limit") from None


def read_where(where, deadline: Deadline, label: str = "time_limit") -> tuple[str | None, Grid | Scenario]:
    """A plan's grid or scenario, and the file it came from (None for an object)."""
    if isinstance(where, (Grid, Scenario)):
        return None, where
    if is_map(where):
        return str(where), load_map(where)
    return str(where), read_scenario(where, deadline, label)
