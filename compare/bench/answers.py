"""The value and feasibility of an answer to an instance, re-evaluated by the model.

This is where ``bench run``, ``bench score`` and ``bench verify`` judge an answer (the
certificates' answers included), so a method's own claim is never trusted. Answer objects
(docs/bench.md "Answer format"):

- ``assignment``: ``{"decision": <decision object of docs/interface.md>}`` (a ``uavfog
  solve`` result works as is);
- ``path``: ``{"path": [[x, y], ...]}``, the grid cells from the start cell to the goal
  cell, each step one of the 8 moves without corner cutting (docs/model.md section 6);
- ``mission``: ``{"stop_cell": [x, y] | null, "decision": {...}}``: the stop (a cell
  centre reachable from the start, or null for the UAV start itself) and the decision
  there; the value is ``L(q) = S(q) + eps T(q) E_u`` (docs/model.md section 9).

A malformed or infeasible answer is a ``Verdict`` with ``objective`` None and a one-line
``reason`` starting ``malformed:`` (not an answer object of the instance's kind) or
``infeasible:`` (the model rejects it), never an exception.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare.bench.instances import Instance, build_scenario, map_grid
from formulations.core.errors import InputError
from formulations.core.model import SITES, Decision, decision_from_json, evaluate, links
from formulations.mission.global_stop import flight_cost, flight_field
from formulations.paths.graph import STEPS, cell_centres, move_mask, score

#: R's turn exponent of the path instances (the ``paper`` preset's phi).
PATH_PHI = 2.0


@dataclass(frozen=True)
class Verdict:
    """``objective`` (None unless feasible), ``feasible``, ``reason`` ("" when feasible)."""

    objective: float | None
    feasible: bool
    reason: str = ""


def invalid(reason: str) -> Verdict:
    return Verdict(objective=None, feasible=False, reason=reason)


def judge(inst: Instance, answer, scenario=None) -> Verdict:
    """The verdict on ``answer`` (a parsed JSON object) for ``inst``; ``scenario``: the
    instance's scenario when the caller has it already."""
    if not isinstance(answer, dict):
        return invalid("malformed: answer: expected a JSON object")
    try:
        if inst.kind == "path":
            return judge_path(inst, answer.get("path"))
        scen = scenario if scenario is not None else build_scenario(inst.recipe)
        if inst.kind == "assignment":
            return judge_decision(scen, answer.get("decision"), inst.position())
        return judge_mission(scen, answer)
    except InputError as exc:
        return invalid("malformed: " + " ".join(str(exc).split()))


def judge_decision(scen, obj, at, flight: float = 0.0) -> Verdict:
    """A decision object at position ``at`` (the gate of every assignment answer), plus
    ``flight`` (a mission's weighted flight energy)."""
    if obj is None:
        return invalid("malformed: decision: missing field")
    decision = decision_from_json(obj, scen)
    ev = evaluate(scen, decision, link=links(scen, at))
    if not bool(ev.feasible):
        names = ev.violations()
        return invalid("infeasible: " + (", ".join(names[:5]) + (" ..." if len(names) > 5 else "") if names else "objective not finite"))
    return Verdict(objective=float(ev.objective) + flight, feasible=True)


def judge_mission(scen, answer: dict) -> Verdict:
    """A stop cell (or null: the start) and the decision there, valued ``S(q) + eps T E_u``."""
    if "stop_cell" not in answer:
        return invalid("malformed: stop_cell: missing field (a cell [x, y] or null for the UAV start)")
    cell = answer["stop_cell"]
    if cell is None:
        return judge_decision(scen, answer.get("decision"), scen.uav_start)
    cell = _cell(cell, "stop_cell")
    field_ = flight_field(scen)
    if not (0 <= cell[0] < scen.grid.width and 0 <= cell[1] < scen.grid.height) or not field_.candidates[cell]:
        return invalid(f"infeasible: stop_cell: {list(cell)} is not a free cell reachable from the UAV start")
    q = scen.grid.centre(np.array(cell))
    return judge_decision(scen, answer.get("decision"), q, flight_cost(scen, int(field_.slots[cell])))


def judge_path(inst: Instance, cells) -> Verdict:
    """A grid path of a path instance: endpoints, free cells, allowed moves; value R (phi 2)."""
    if not isinstance(cells, list) or len(cells) < 1:
        return invalid("malformed: path: expected a list of [x, y] cells")
    path = np.array([_cell(c, f"path[{k}]") for k, c in enumerate(cells)], dtype=np.int64)
    grid = map_grid(inst.recipe["map"])
    start, goal = tuple(inst.recipe["start"]), tuple(inst.recipe["goal"])
    if tuple(path[0]) != start or tuple(path[-1]) != goal:
        return invalid(f"infeasible: path: must run from the start cell {list(start)} to the goal cell {list(goal)}")
    inside = (path[:, 0] >= 0) & (path[:, 0] < grid.width) & (path[:, 1] >= 0) & (path[:, 1] < grid.height)
    if not np.all(inside):
        return invalid(f"infeasible: path[{int(np.flatnonzero(~inside)[0])}]: outside the {grid.width}x{grid.height} map")
    steps = np.diff(path, axis=0)
    heading = np.array([_heading(s) for s in steps], dtype=np.int64)
    if np.any(heading < 0):
        k = int(np.flatnonzero(heading < 0)[0])
        return invalid(f"infeasible: path[{k + 1}]: {path[k + 1].tolist()} is not one of the 8 neighbours of {path[k].tolist()}")
    if grid.blocked[tuple(path.T)].any():
        return invalid(f"infeasible: path[{int(np.flatnonzero(grid.blocked[tuple(path.T)])[0])}]: the cell is blocked")
    allowed = move_mask(grid)[path[:-1, 0], path[:-1, 1], heading] if len(steps) else np.ones(0, bool)
    if not np.all(allowed):
        k = int(np.flatnonzero(~allowed)[0])
        return invalid(f"infeasible: path[{k + 1}]: the move from {path[k].tolist()} cuts a blocked corner")
    return Verdict(objective=float(score(grid, cell_centres(grid, path), PATH_PHI).R), feasible=True)


def _heading(step) -> int:
    match = np.flatnonzero(np.all(STEPS == step, axis=1))
    return int(match[0]) if len(match) else -1


def _cell(value, where: str) -> tuple[int, int]:
    if not (isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) and not isinstance(v, bool) for v in value)):
        raise InputError(f"{where}: must be a pair of integers [x, y]")
    return int(value[0]), int(value[1])


# ---------------------------------------------------------------------------------------
# Compact decisions (the certificates' storage)
# ---------------------------------------------------------------------------------------

_LETTERS = "MUD"  # MD, UAV, DC: the site indices of formulations.core.model


def compact_decision(decision: Decision) -> dict:
    """A decision with its sites as one string of ``M``/``U``/``D`` (integer sites only)."""
    obj = decision.to_json()
    obj["site"] = "".join(_LETTERS[SITES.index(s)] for s in obj["site"])
    return obj


def expand_decision(obj: dict) -> dict:
    """The docs/interface.md decision object of a compact one."""
    return {**obj, "site": [SITES[_LETTERS.index(c)] for c in obj["site"]]}
