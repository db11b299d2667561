"""A stream of batches (docs/model.md section 11): the epochs' batches, the UAV's moves,
the flight energy of an epoch and the cost ``J`` of a trajectory.

Batches. Epoch 0's batch is the scenario's own: today's batch of its seed, bit for bit.
Epoch ``e >= 1`` draws a new batch with the scenario's parameters (``scenario.draw_tasks``:
Poisson counts, exponential sizes, in generation's order) from its own generator,
``default_rng(SeedSequence(entropy, spawn_key=(STREAM_SPAWN, e)))``; ``entropy`` is the
scenario's seed, or the SHA-256 of its file's bytes when the seed is null (a hand-made
scenario). So epoch e's batch depends on the scenario and e only, never on the horizon H,
and no two epochs share a stream (``SeedSequence`` children of distinct spawn keys are
independent). The world (grid, MDs, start, ``eps``) is the scenario's in every epoch.

Positions and moves. The UAV starts at ``q0`` (``uav_start``), a position written
``START = (-1, -1)``; every other position is a free cell, written ``(x, y)``, the UAV at
its centre. In every epoch it hovers (action ``HOVER``) or makes one of the 8 grid moves
``formulations.paths.graph.STEPS`` (actions 0-7), under today's rules (docs/model.md
section 6: on the map, into a free cell, a diagonal only with both side cells free). The
first move leaves ``q0`` through the centre ``c0`` of its cell, as the global stop and
``Stop-v0`` measure it: it flies ``|q0 - c0| + a |m|``, a later move ``a |m|``.

Time. An epoch lasts ``epoch_s`` seconds (the parameter; null: one diagonal move at
``v_max`` in whole slots of ``L``, the shortest epoch in which every move fits). Its tasks
arrive at its start; the UAV makes its move, then serves the batch where it arrived: the
epoch costs ``S_h,e(q_e) + eps E_fly(e)``, ``S_h,e`` the objective of assignment method h on
epoch e's batch. The flight flies ``T = ceil(length / (v_max L))`` slots (a partial slot
charged as a full one, ``global_stop.slots_for_length``; 0 for a hover) and hovers for the
rest of the epoch: ``formulations.core.flight.epoch_flight``.

Cost. ``J = sum_e [S_h,e(q_e) + eps E_fly(e)]``, summed epoch by epoch in epoch order
(``stream_cost``), the same floating-point operations as the hindsight search's dynamic
programme, so a trajectory's ``J`` is the same float however it is obtained.

Fleets. Trajectories are arrays ``(H, U, 2)`` of cells with a UAV axis (U = 1 today) and
positions ``(H, U, 2)`` in metres, so a fleet adds UAVs along that axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from formulations.core import flight
from formulations.core.errors import InputError
from formulations.core.model import Params, Scenario
from formulations.core.result import Result
from formulations.core.scenario import content_hash, draw_tasks
from formulations.mission.global_stop import slots_for_length
from formulations.paths.graph import STEP_LENGTHS, STEPS, move_mask

#: Spawn-key prefix of the epochs' generators ("STRM"): no other stream of a scenario uses it.
STREAM_SPAWN = 0x5354524D
#: The actions: 0-7 the grid moves of ``STEPS``, then hovering.
HOVER = len(STEPS)
N_ACTIONS = HOVER + 1
#: The position ``q0`` before the first move (not a cell centre).
START = (-1, -1)
#: Largest horizon accepted.
MAX_EPOCHS = 100_000


def stream_entropy(scenario: Scenario) -> int:
    """The entropy of the epochs' generators: the seed, or the file hash's first 64 bits."""
    return int(scenario.seed) if scenario.seed is not None else int(content_hash(scenario)[:16], 16)


def epoch_batch(scenario: Scenario, epoch: int) -> Scenario:
    """The scenario with epoch ``epoch``'s batch (module doc); epoch 0 is ``scenario`` itself."""
    if epoch == 0:
        return scenario
    rng = np.random.default_rng(np.random.SeedSequence(stream_entropy(scenario), spawn_key=(STREAM_SPAWN, int(epoch))))
    task_md, s, o, c = draw_tasks(rng, scenario.params)
    return replace(scenario, task_md=task_md, s=s, o=o, c=c)


def diagonal_slots(params: Params) -> int:
    """The slots of one diagonal move at ``v_max``: ``ceil(sqrt(2) a / (v_max L))``."""
    return int(slots_for_length(math.sqrt(2.0) * params.a, params.v_max, params.L))


def epoch_seconds(params: Params) -> float:
    """``epoch_s``, or one diagonal move in whole slots when it is null; InputError when the
    epoch is shorter than that (a diagonal move would not fit in it)."""
    shortest = diagonal_slots(params) * params.L
    if params.epoch_s is None:
        return shortest
    if params.epoch_s < shortest * (1 - 1e-12):
        raise InputError(f"params.epoch_s: {params.epoch_s:g} s is shorter than one diagonal move "
                         f"({shortest:g} s at v_max in whole slots); use at least that, or null")
    return float(params.epoch_s)


def check_epoch(epoch, name: str = "epoch") -> int:
    """``epoch`` as an int in ``[0, MAX_EPOCHS)``, else InputError naming ``name``."""
    if isinstance(epoch, bool) or not isinstance(epoch, (int, np.integer)) or not 0 <= epoch < MAX_EPOCHS:
        raise InputError(f"{name}: must be an integer in [0, {MAX_EPOCHS}), got {epoch!r}")
    return int(epoch)


def check_epochs(epochs, name: str = "epochs") -> int:
    """``epochs`` as an int in ``[1, MAX_EPOCHS]``, else InputError naming ``name``."""
    if isinstance(epochs, bool) or not isinstance(epochs, (int, np.integer)) or not 1 <= epochs <= MAX_EPOCHS:
        raise InputError(f"{name}: must be an integer in [1, {MAX_EPOCHS}], got {epochs!r}")
    return int(epochs)


class Stream:
    """The stream of ``epochs`` batches of ``scenario`` (module doc): its batches, moves and
    flight costs. ``mask[x, y, k]``: move k allowed from free cell (x, y)."""

    def __init__(self, scenario: Scenario, epochs: int):
        if scenario.n_uav > 1:
            raise InputError(f"params.n_uav: a stream flies one UAV, the scenario has a fleet of {scenario.n_uav} "
                             "(docs/model.md section 11); serve the fleet's batch with `uavfog solve`")
        self.scenario, self.epochs = scenario, check_epochs(epochs)
        p, grid = scenario.params, scenario.grid
        self.params, self.grid = p, grid
        self.epoch_s = epoch_seconds(p)
        self.start_cell = tuple(int(v) for v in grid.cell_of(scenario.uav_start))
        self.lead = float(np.hypot(*(scenario.uav_start - grid.centre(np.array(self.start_cell)))))
        self.mask = move_mask(grid)
        self.move_flight = self.flight_of_length(grid.cell * STEP_LENGTHS)
        self.start_flight = self.flight_of_length(self.lead + grid.cell * STEP_LENGTHS)
        self.hover_flight = float(flight.epoch_flight(p, 0, self.epoch_s))
        self._batches = {0: scenario}

    def flight_of_length(self, length):
        """``eps E_fly`` of epochs flying ``length`` metres (vectorized)."""
        p = self.params
        return flight.epoch_flight(p, slots_for_length(length, p.v_max, p.L), self.epoch_s)

    def batch(self, epoch: int) -> Scenario:
        """The scenario of epoch ``epoch``'s batch (``epoch_batch``), kept once drawn."""
        if epoch not in self._batches:
            self._batches[epoch] = epoch_batch(self.scenario, epoch)
        return self._batches[epoch]

    def position(self, cell) -> np.ndarray:
        """Metres: ``q0`` for ``START``, else the cell's centre."""
        return self.scenario.uav_start.copy() if tuple(cell) == START else self.grid.centre(np.asarray(cell))

    def moves_from(self, cell) -> np.ndarray:
        """The 8 grid moves allowed from ``cell`` (from ``START``: those of ``c0``)."""
        x, y = self.start_cell if tuple(cell) == START else cell
        return self.mask[x, y]

    def allowed(self, cell) -> np.ndarray:
        """The action mask at ``cell``: the allowed moves, then ``HOVER`` (always allowed)."""
        return np.append(self.moves_from(cell), True)

    def next_cell(self, cell, action: int) -> tuple[int, int]:
        """Where ``action`` leads from ``cell``; InputError if the move is not allowed."""
        cell = tuple(int(v) for v in cell)
        if action == HOVER:
            return cell
        if not self.allowed(cell)[action]:
            raise InputError(f"move {STEPS[action].tolist()} from cell {list(cell)} leaves the free cells or cuts a corner")
        x, y = self.start_cell if cell == START else cell
        return x + int(STEPS[action, 0]), y + int(STEPS[action, 1])

    def flight(self, cell, action: int) -> float:
        """``eps E_fly`` of an epoch that takes ``action`` from ``cell``."""
        if action == HOVER:
            return self.hover_flight
        return float((self.start_flight if tuple(cell) == START else self.move_flight)[action])

    def action_between(self, cell, nxt) -> int:
        """The action leading from ``cell`` to ``nxt``; InputError if none does."""
        cell, nxt = tuple(int(v) for v in cell), tuple(int(v) for v in nxt)
        if nxt == cell:
            return HOVER
        if nxt != START:
            x, y = self.start_cell if cell == START else cell
            step = np.array([nxt[0] - x, nxt[1] - y])
            hits = np.flatnonzero((STEPS == step).all(axis=1))
            if len(hits) and self.allowed(cell)[hits[0]]:
                return int(hits[0])
        return -1

    def actions(self, cells) -> np.ndarray:
        """The actions of a trajectory (``cells``: one position per epoch, module doc),
        InputError naming the first epoch whose position one action cannot reach."""
        cells = trajectory_array(cells, self.epochs)
        out = np.empty(self.epochs, dtype=np.int64)
        prev = START
        for e, cell in enumerate(map(tuple, cells[:, 0].tolist())):
            if cell != START and not self._free(cell):
                raise InputError(f"trajectory[{e}]: cell {list(cell)} is off the map or blocked")
            out[e] = self.action_between(prev, cell)
            if out[e] < 0:
                where = "the start" if prev == START else f"cell {list(prev)}"
                raise InputError(f"trajectory[{e}]: cell {list(cell)} is not one allowed move (or a hover) from {where}")
            prev = cell
        return out

    def _free(self, cell) -> bool:
        x, y = cell
        return 0 <= x < self.grid.width and 0 <= y < self.grid.height and not self.grid.blocked[x, y]


def trajectory_array(cells, epochs: int) -> np.ndarray:
    """Positions ``(H, U, 2)`` (U = 1) as int64 from a list of H cells (``(x, y)``, or
    None / ``START`` for ``q0``), an ``(H, 2)`` or an ``(H, 1, 2)`` array; InputError otherwise."""
    if isinstance(cells, np.ndarray):
        arr = cells
    else:
        if not isinstance(cells, (list, tuple)):
            raise InputError("trajectory: must be a list of one cell [x, y] (or null for the start) per epoch")
        arr = [START if c is None else c for c in cells]
        for e, c in enumerate(arr):
            if not (isinstance(c, (list, tuple)) and len(c) == 2 and all(_is_int(v) for v in c)):
                raise InputError(f"trajectory[{e}]: must be a cell [x, y] of two integers, or null for the start")
    arr = np.asarray(arr, dtype=np.int64)
    arr = arr.reshape(len(arr), 1, 2) if arr.ndim == 2 else arr
    if arr.ndim != 3 or arr.shape[1:] != (1, 2):
        raise InputError(f"trajectory: expected one cell per epoch, got shape {arr.shape}")
    if len(arr) != epochs:
        raise InputError(f"trajectory: {len(arr)} cells for {epochs} epochs")
    return arr


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def stream_cost(S, flights) -> float:
    """``J = sum_e (S_e + f_e)``, summed in epoch order (module doc)."""
    total = 0.0
    for s, f in zip(S, flights):
        total = total + (float(s) + float(f))
    return total


@dataclass(frozen=True, kw_only=True, eq=False)
class StreamResult(Result):
    """A trajectory of a stream and its cost (docs/interface.md ``stream``): ``cells`` and
    ``positions`` ``(H, U, 2)``, per epoch ``S`` (the method's objective, re-evaluated by
    the model), ``flight`` (``eps E_fly``), ``n_tasks`` and the node ``statuses``; ``J`` their
    sum (None when a time limit cut the trajectory). ``lower_bound``: proven, no trajectory
    costs less (hindsight only); ``exact``: ``J`` is the least sum of the method's objectives
    over every trajectory (hindsight only). ``n_solved``: nodes known (solved or loaded),
    ``n_loaded``: of them, read from a results store; ``n_reachable``: (epoch, position) nodes
    of the time-expanded grid (hindsight only)."""

    policy: str
    J: float | None
    lower_bound: float | None
    cells: np.ndarray
    positions: np.ndarray
    S: np.ndarray
    flight: np.ndarray
    n_tasks: np.ndarray
    statuses: tuple
    assign: str
    seed: int
    epoch_s: float
    flight_model: str
    n_solved: int
    n_loaded: int
    solve_time_s: float
    n_reachable: int | None = None
    exact: bool | None = None

    JSON_FIELDS: ClassVar[tuple] = ("policy", "J", "status", "message", "lower_bound", "gap", "exact", "n_epochs",
                                    "epochs", "assign", "seed", "flight_model", "epoch_s", "n_solved", "n_loaded",
                                    "n_reachable", "solve_time_s")

    @property
    def n_epochs(self) -> int:
        return len(self.cells)

    @property
    def gap(self) -> float | None:
        """``J / lower_bound - 1``, the certified relative gap (None without both)."""
        if self.J is None or self.lower_bound is None or not self.lower_bound > 0:
            return None
        return self.J / self.lower_bound - 1.0

    @property
    def cost(self) -> np.ndarray:
        """Each epoch's ``S + flight``."""
        return self.S + self.flight

    @property
    def epochs(self) -> list[dict]:
        """Per epoch: ``epoch``, ``cell`` (None at the start), ``position`` (m), ``n_tasks``,
        ``S``, ``flight``, ``cost``, ``status``."""
        cost = self.cost
        return [{"epoch": e, "cell": None if tuple(self.cells[e, 0]) == START else self.cells[e, 0].tolist(),
                 "position": self.positions[e, 0].tolist(), "n_tasks": int(self.n_tasks[e]), "S": float(self.S[e]),
                 "flight": float(self.flight[e]), "cost": float(cost[e]), "status": self.statuses[e]}
                for e in range(self.n_epochs)]

    def regret(self, other: "StreamResult") -> dict:
        """``regret = J / J* - 1`` and ``certified_regret = J / lower_bound - 1`` against a
        hindsight result ``other`` (None where a number is missing)."""
        def ratio(top, bottom):
            return None if top is None or bottom is None or not bottom > 0 else top / bottom - 1.0
        return {"regret": ratio(self.J, other.J), "certified_regret": ratio(self.J, other.lower_bound)}


def trajectory_result(stream: Stream, cells, values, *, nodes, policy: str, solve_time_s: float,
                      status: str = "feasible", message: str = "", lower_bound=None, n_reachable=None,
                      exact=None) -> StreamResult:
    """The ``StreamResult`` of trajectory ``cells`` with node ``values`` (one per epoch, each
    with ``objective`` and ``status``; None when the nodes are not all known: ``J`` None),
    priced by ``nodes`` (``formulations.stream.nodes.Nodes``: its method, seed and counts)."""
    cells = trajectory_array(cells, stream.epochs)
    flights, prev = [], START
    for cell, action in zip(map(tuple, cells[:, 0].tolist()), stream.actions(cells)):
        flights.append(stream.flight(prev, int(action)))
        prev = cell
    S = np.array([v.objective for v in values]) if values is not None else np.full(stream.epochs, np.nan)
    return StreamResult(
        policy=policy, J=None if values is None else stream_cost(S, flights), lower_bound=lower_bound, cells=cells,
        positions=np.stack([stream.position(c) for c in cells[:, 0]])[:, None, :], S=S, flight=np.array(flights),
        n_tasks=np.array([stream.batch(e).n_tasks for e in range(stream.epochs)]),
        statuses=tuple(v.status for v in values) if values is not None else (None,) * stream.epochs,
        assign=nodes.assign, seed=nodes.seed, epoch_s=stream.epoch_s, flight_model=stream.params.flight_model,
        n_solved=nodes.n_solved, n_loaded=nodes.n_loaded, solve_time_s=float(solve_time_s), status=status,
        message=message, n_reachable=n_reachable, exact=exact)
