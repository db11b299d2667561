"""Positions a request takes (docs/interface.md section 1): UAV positions in metres inside
``[0, S)^2`` and in a free cell, given as two numbers (a pair, an array or the text
``"x,y"``); a map's cells as two integers; the cells a plan on a scenario runs between.
``positions`` are one or more UAV positions, a ``(U, 2)`` array (one per UAV of a fleet).
"""

from __future__ import annotations

import numpy as np

from formulations.core.errors import PARAMETERS, InputError, Labels
from formulations.core.model import Scenario
from formulations.core.scenario import target_md


def positions(scenario: Scenario, value, label: str, *, free_cell: bool = True) -> np.ndarray | None:
    """UAV positions as a ``(U, 2)`` array, one per UAV of the scenario (``n_uav``; a fleet:
    docs/model.md section 12), each inside the area and (``free_cell``) in a free cell
    (docs/interface.md section 1); None stays None (the UAV starts). ``value`` is one point
    (one UAV) or a sequence of points (``position_list``); a count other than ``n_uav`` is an
    InputError naming it, a fleet's bad point is named by its UAV."""
    if value is None:
        return None
    U = scenario.n_uav
    points = position_list(value, label)
    if points is None or len(points) != U:
        if U == 1 and points is None:
            return _position(scenario, value, label, free_cell)[None, :]
        count = 1 if points is None else len(points)
        given = f"{count} position{'s' if count != 1 else ''}"
        raise InputError(f"{label}: {given} given, the scenario has n_uav = {U} UAVs: give one (x, y) position per UAV")
    names = [label] if U == 1 else [f"{label} (UAV {u})" for u in range(U)]
    return np.stack([_position(scenario, q, name, free_cell) for q, name in zip(points, names)])


def position_list(value, label: str) -> list | None:
    """``value`` as a list of points when it is a sequence of them (pairs, arrays or ``"x,y"``
    texts, as a repeated ``--at`` gives them), None when it is one point."""
    if isinstance(value, str):
        return None
    try:
        shape = np.shape(value)
    except ValueError:
        raise InputError(f"{label}: expected (x, y) positions, got {value!r}") from None
    if len(shape) == 2 or (len(shape) == 1 and shape[0] > 0 and all(isinstance(v, str) and "," in v for v in value)):
        return list(value)
    return None


def method_at(q: np.ndarray | None) -> np.ndarray | None:
    """Checked positions (``positions``) as an assignment method takes them (``at``): ``(2,)``
    for one UAV, the ``(U, 2)`` array for a fleet; None (the starts) stays None."""
    if q is None or len(q) > 1:
        return q
    return q[0]


def _position(scenario: Scenario, value, label: str, free_cell: bool) -> np.ndarray:
    """One UAV position (``point``), in a free cell when ``free_cell``."""
    q = point(scenario, value, label)
    if free_cell and not scenario.grid.is_free(scenario.grid.cell_of(q)):
        raise InputError(f"{label}: point {q.tolist()} lies in an obstacle cell")
    return q


def point(scenario: Scenario, value, label: str) -> np.ndarray:
    """Two finite numbers inside ``[0, S)^2`` (docs/interface.md section 1)."""
    q = numbers(value, label)
    S = scenario.params.S
    if not np.all((q >= 0) & (q < S)):
        raise InputError(f"{label}: point {q.tolist()} outside the area [0, {S:g})^2")
    return q


def map_cell(value, label: str) -> tuple[int, int]:
    """A map cell: two integers."""
    cell = numbers(value, label)
    if not np.all(cell == np.round(cell)):
        raise InputError(f"{label}: a map cell needs two integers 'x,y', got {value!r}")
    if not np.all(np.abs(cell) < 2**31):
        raise InputError(f"{label}: cell {value!r} outside any map")
    return int(cell[0]), int(cell[1])


def numbers(value, label: str) -> np.ndarray:
    """Two finite numbers from a pair, an array or the text ``"x,y"``."""
    try:
        q = np.array([float(v) for v in value.split(",")] if isinstance(value, str) else value, dtype=float)
    except (TypeError, ValueError):
        q = np.zeros(0)
    if q.shape != (2,) or not np.all(np.isfinite(q)):
        raise InputError(f"{label}: expected two numbers 'x,y', got {value!r}")
    return q


def endpoint_cells(scenario: Scenario, start=None, goal=None, labels: Labels = PARAMETERS):
    """The cells a plan on ``scenario`` runs between: those of ``start`` and ``goal``
    (metres), default the UAV start's and the target MD's (docs/model.md section 7)."""
    if start is None:
        points = scenario.uav_start, scenario.mds[target_md(scenario)]
    else:
        points = point(scenario, start, labels["start"]), point(scenario, goal, labels["goal"])
    return tuple(tuple(int(v) for v in scenario.grid.cell_of(p)) for p in points)


def mission_ends(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, tuple[tuple[int, int], tuple[int, int]]]:
    """Where a mission flies: the UAV start positions (``(U, 2)``), the target MD's position
    (docs/model.md section 7) and the cells a planner runs between."""
    return np.asarray(scenario.uav_starts, dtype=float), scenario.mds[target_md(scenario)], endpoint_cells(scenario)
