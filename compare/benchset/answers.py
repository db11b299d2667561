"""The value and feasibility of an answer to an instance, re-evaluated by the model: the
judges of the kinds ``assignment`` (and ``fleet-assignment``), ``path``, ``mission`` and ``fleet-mission`` (``compare.benchset.kinds.judge``
dispatches to them and to ``compare.benchset.horizon``'s; ``bench run``, ``bench score`` and
``bench verify`` judge every answer, the certificates' included, through it, so a method's
own claim is never trusted). Answer objects (docs/bench.md "Answer format"):

- ``assignment``: ``{"decision": <decision object of docs/interface.md>}`` (a ``uavfog
  solve`` result works as is);
- ``fleet-assignment``: the same, its decision holding ``uav`` (per task the 0-based index
  of the UAV that serves it, docs/model.md section 12), valued at the instance's U positions
  (a ``uav`` outside ``[0, U)`` for an offloaded task is ``infeasible: uav[k]``);
- ``path``: ``{"path": [[x, y], ...]}``, the grid cells from the start cell to the goal
  cell, each step one of the 8 moves without corner cutting (docs/model.md section 6);
- ``mission``: ``{"stop_cell": [x, y] | null | [], "decision": {...}}``: the stop (a cell
  centre reachable from the start, or null or ``[]`` for the UAV start itself: MATLAB's
  ``jsonencode`` writes ``NaN`` as null and an empty matrix as ``[]``) and the decision
  there; the value is ``L(q) = S(q) + eps T(q) E_u`` (docs/model.md section 9);
- ``fleet-mission``: ``{"stop_cells": [[x, y] | null | [], ...], "decision": {...}}``: per
  UAV (``n_uav`` entries, in UAV order) its stop, a cell centre reachable from its own
  start (``uav_starts[u]``) or null or ``[]`` for that start, and the fleet's decision
  there (with ``uav``); the value is ``S(q_1, ..., q_U) + eps sum_u T_u(q_u) E_u``, each
  ``T_u`` the shortest-path slots from UAV u's start as the certified placement measures
  them (docs/model.md section 13). A list of another length is ``malformed:
  stop_cells``, a blocked or unreachable cell ``infeasible: stop_cells[u]``.

Cells and indices are 0-based (cell ``[x, y]`` is column x, row y); a decision is read by
``formulations.core.model.decision_from_json``, the reader of ``uavfog evaluate``.

A malformed or infeasible answer is a ``Verdict`` with ``objective`` None and a one-line
``reason`` starting ``malformed:`` (not an answer object of the instance's kind: a judge
raises ``InputError``, which ``kinds.judge`` turns into that verdict) or ``infeasible:``
(the model rejects it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from compare.benchset.instances import Instance, map_grid
from formulations.core.errors import InputError
from formulations.core.model import SITE_LETTERS, SITES, Decision, decision_from_json, evaluate, links, unit_notes
from formulations.mission.fleet_stop import fleet_flight_cost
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


def judge_decision(scen, obj, at, flight: float = 0.0) -> Verdict:
    """A decision object at position ``at`` (the gate of every assignment answer), plus
    ``flight`` (a mission's weighted flight energy)."""
    if obj is None:
        return invalid("malformed: decision: missing field")
    decision = decision_from_json(obj, scen)
    ev = evaluate(scen, decision, link=links(scen, at))
    if not bool(ev.feasible):
        return invalid("infeasible: " + violation_text(scen, decision, ev))
    return Verdict(objective=float(ev.objective) + flight, feasible=True)


def violation_text(scen, decision: Decision, ev) -> str:
    """The first five violated constraints by name, then any unit-slip note of the model."""
    names = ev.violations()
    if not names:
        return "objective not finite"
    notes = unit_notes(scen, decision, ev)
    return ", ".join(names[:5]) + (" ..." if len(names) > 5 else "") + "".join(f"; {n}" for n in notes)


def judge_mission(scen, answer: dict) -> Verdict:
    """A stop cell (or null: the start) and the decision there, valued ``S(q) + eps T E_u``."""
    if "stop_cell" not in answer:
        return invalid("malformed: stop_cell: missing field (a cell [x, y], or null or [] for the UAV start)")
    stop = _stop(scen, scen.uav_start, answer["stop_cell"], "stop_cell", "the UAV start")
    if isinstance(stop, Verdict):
        return stop
    q, slots = stop
    return judge_decision(scen, answer.get("decision"), q, flight_cost(scen, slots))


def judge_fleet_mission(scen, answer: dict) -> Verdict:
    """Per UAV a stop cell (or null: its start) and the fleet's decision there, valued
    ``S(q_1, ..., q_U) + eps sum_u T_u E_u`` (docs/model.md section 13)."""
    if "stop_cells" not in answer:
        return invalid("malformed: stop_cells: missing field (per UAV a cell [x, y], or null or [] for its start)")
    cells = answer["stop_cells"]
    if not isinstance(cells, list) or len(cells) != scen.n_uav:
        got = f"{len(cells)} entries" if isinstance(cells, list) else "not a list"
        raise InputError(f"stop_cells: expected a list of {scen.n_uav} entries, one per UAV (got {got})")
    stops = [_stop(scen, q0, cell, f"stop_cells[{u}]", f"UAV {u}'s start") for u, (q0, cell) in
             enumerate(zip(scen.uav_starts, cells))]
    refused = next((s for s in stops if isinstance(s, Verdict)), None)
    if refused is not None:
        return refused
    at = np.array([q for q, _ in stops], dtype=float)
    return judge_decision(scen, answer.get("decision"), at, fleet_flight_cost(scen, [T for _, T in stops]))


def _stop(scen, q0, cell, where: str, start: str):
    """``(position, slots)`` of a stop from ``q0``: the start itself (``cell`` null or ``[]``,
    0 slots) or a free cell's centre reachable from it with its shortest-path slots
    (``global_stop.flight_field``); an ``infeasible:`` verdict for any other cell."""
    if cell is None or cell == []:
        return np.asarray(q0, dtype=float), 0
    cell = _cell(cell, where)
    field_ = flight_field(scen, q0)
    if not (0 <= cell[0] < scen.grid.width and 0 <= cell[1] < scen.grid.height) or not field_.candidates[cell]:
        return invalid(f"infeasible: {where}: {list(cell)} is not a free cell reachable from {start}")
    return scen.grid.centre(np.array(cell)), int(field_.slots[cell])


def judge_path(inst: Instance, cells) -> Verdict:
    """A grid path of a path instance: endpoints, free cells, allowed moves; value R (phi 2)."""
    if isinstance(cells, list) and len(cells) == 2 and not any(isinstance(c, list) for c in cells):
        cells = [cells]  # a one-cell path as jsonencode writes a 1 x 2 matrix
    if not isinstance(cells, list) or len(cells) < 1:
        return invalid("malformed: path: expected a list of [x, y] cells")
    path = [_cell(c, f"path[{k}]") for k, c in enumerate(cells)]
    grid = map_grid(inst.recipe["map"])
    start, goal = tuple(inst.recipe["start"]), tuple(inst.recipe["goal"])
    if path[0] != start or path[-1] != goal:
        return invalid(f"infeasible: path: must run from the start cell {list(start)} to the goal cell {list(goal)}")
    outside = next((k for k, (x, y) in enumerate(path) if not (0 <= x < grid.width and 0 <= y < grid.height)), None)
    if outside is not None:
        return invalid(f"infeasible: path[{outside}]: outside the {grid.width}x{grid.height} map")
    path = np.array(path, dtype=np.int64)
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

def compact_decision(decision: Decision, n_uav: int = 1) -> dict:
    """A decision with its sites as one string of ``M``/``U``/``D`` (integer sites only);
    its ``uav`` list only for a fleet (``n_uav > 1``), so a one-UAV certificate is the
    decision object it always was."""
    obj = decision.to_json()
    obj["site"] = "".join(SITE_LETTERS[SITES.index(s)] for s in obj["site"])
    if n_uav == 1:
        del obj["uav"]
    return obj


def expand_decision(obj: dict) -> dict:
    """The docs/interface.md decision object of a compact one."""
    return {**obj, "site": [SITES[SITE_LETTERS.index(c)] for c in obj["site"]]}
