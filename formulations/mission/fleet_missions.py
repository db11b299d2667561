"""The heuristic missions of a fleet (docs/model.md section 13): the literature's baselines
the certified placement (``fleet_stop``) is compared against, every one scored by the model
as ``L = S(q_1, ..., q_U) + eps sum_u T_u E_u`` (``S`` the assignment method's answer at the
stops, re-evaluated by the model).

- ``stay``: every UAV serves the batch from its start (``T_u = 0``).
- ``kmeans``: U centres of the MDs weighted by their work (``sum_i c_ij``, the target MD's
  measure), by Lloyd's algorithm from ``KMEANS_RESTARTS`` k-means++ seedings drawn by the
  seed (the least weighted squared distance kept); the centres go to the UAVs by the least
  total flight (``scipy.optimize.linear_sum_assignment`` over ``T_u`` to each centre's
  snapped cell), each snapped to its UAV's nearest candidate (a reachable free cell
  centre), flown along the shortest grid path of section 9.
- ``tdo``: each UAV flies the paper's TDO (``tdo.solve``: the straight segment from its
  start to the busiest MD of its k-means cluster, the same clusters and matching as
  ``kmeans``, and its exact stop search) for its own cluster's tasks alone, as a one-UAV
  mission; the fleet is then scored at these stops over the whole batch. A UAV whose
  cluster has no task stays. U = 1 is the paper's TDO mission.

Each returns a ``fleet_stop.FleetMissionResult`` with status ``feasible`` (a placement that
proves nothing; the assignment's own status is ``assign_status``), or ``time_limit`` when
the deadline cut it (the best stops found by then).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from formulations.core.deadline import NEVER, Deadline, Expired
from formulations.core.errors import InfeasibleError
from formulations.core.result import SolveResult, Stopwatch, make_rng
from formulations.core.model import Scenario
from formulations.mission.fleet_stop import DEFAULT_ASSIGN, START, FleetMissionResult, fleet_flight_cost, placement
from formulations.mission.global_stop import FlightField, flight_field
from formulations.core.scenario import target_md
from formulations.mission import tdo as stop_search
from formulations.mission.slots import slot_positions
from formulations.mission.tdo import certified_objective, slot_solver

#: Fleet missions other than the certified ``global`` (module doc).
KINDS = ("kmeans", "tdo", "stay")
#: k-means++ seedings of the k-means placement; the least weighted squared distance is kept.
KMEANS_RESTARTS = 8
#: Lloyd iterations per seeding at most (it stops earlier when the centres no longer move).
KMEANS_ITERATIONS = 100


def md_work(scenario: Scenario) -> np.ndarray:
    """(K,) each MD's total work ``sum_i c_ij``."""
    return np.bincount(scenario.task_md, weights=scenario.c, minlength=scenario.K)


def weighted_kmeans(points: np.ndarray, weights: np.ndarray, k: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """``(centres (k, 2), labels (n,))`` of Lloyd's algorithm on ``points`` weighted by
    ``weights`` (module doc); points of weight 0 are labelled but do not pull a centre."""
    gen, _ = make_rng(rng)
    best = None
    for _ in range(KMEANS_RESTARTS):
        centres = kmeans_plus_plus(points, weights, k, gen)
        for _ in range(KMEANS_ITERATIONS):
            labels = np.argmin(squared_distances(points, centres), axis=1)
            moved = centres.copy()
            for j in range(k):
                w = weights * (labels == j)
                if w.sum() > 0:
                    moved[j] = w @ points / w.sum()
            if np.array_equal(moved, centres):
                break
            centres = moved
        d = squared_distances(points, centres)
        labels = np.argmin(d, axis=1)
        inertia = float(weights @ d[np.arange(len(points)), labels])
        if best is None or inertia < best[0]:
            best = (inertia, centres, labels)
    return best[1], best[2]


def squared_distances(points: np.ndarray, centres: np.ndarray) -> np.ndarray:
    return np.sum((points[:, None, :] - centres[None, :, :]) ** 2, axis=-1)


def kmeans_plus_plus(points: np.ndarray, weights: np.ndarray, k: int, gen: np.random.Generator) -> np.ndarray:
    """k-means++ seeding: each centre drawn with probability proportional to weight times
    the squared distance to the nearest centre so far (weight alone when all are 0)."""
    centres = [points[gen.choice(len(points), p=weights / weights.sum())]]
    for _ in range(k - 1):
        p = weights * np.min(squared_distances(points, np.array(centres)), axis=1)
        p = p if p.sum() > 0 else weights
        centres.append(points[gen.choice(len(points), p=p / p.sum())])
    return np.array(centres, dtype=float)


def nearest_candidate(scenario: Scenario, field_: FlightField, point) -> int:
    """The index ``x G + y`` of the candidate cell whose centre is nearest ``point`` (the
    least index on ties)."""
    cells = np.argwhere(field_.candidates)
    d = np.sum((scenario.grid.centre(cells) - np.asarray(point)) ** 2, axis=1)
    x, y = cells[int(np.argmin(d))]
    return int(x) * scenario.grid.height + int(y)


def clusters(scenario: Scenario, fields: list[FlightField], rng) -> tuple[list[int], list[int], np.ndarray]:
    """The k-means placement (module doc): per UAV its snapped candidate index and its
    cluster, and the MDs' cluster labels."""
    from scipy.optimize import linear_sum_assignment  # scipy only when a placement runs (uavfog --help imports this module)

    U, H = scenario.n_uav, scenario.grid.height
    centres, labels = weighted_kmeans(scenario.mds, md_work(scenario), U, rng)
    snapped = [[nearest_candidate(scenario, f, c) for c in centres] for f in fields]
    slots = np.array([[f.slots[i // H, i % H] for i in row] for f, row in zip(fields, snapped)])
    uavs, cluster_of = linear_sum_assignment(slots)
    order = np.argsort(uavs)
    cluster = [int(cluster_of[k]) for k in order]
    return [snapped[u][cluster[u]] for u in range(U)], cluster, labels


class _Scorer:
    """``L`` of fleet positions by the assignment method, one solve per distinct tuple of
    positions (the same seed everywhere, as the global searches)."""

    def __init__(self, scenario: Scenario, assign: str, assign_settings, seed: int, deadline: Deadline):
        self.scenario = scenario
        self.solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed, deadline=deadline)
        self.solved: dict[bytes, tuple[float, SolveResult]] = {}

    def S(self, at: np.ndarray, *, last: bool = False) -> tuple[float, SolveResult]:
        key = np.ascontiguousarray(at, dtype=float).tobytes()
        if key not in self.solved:
            res = self.solve_at.last(at) if last else self.solve_at(at)
            self.solved[key] = (float(certified_objective(self.scenario, res, at)), res)
        return self.solved[key]


def solve(scenario: Scenario, kind: str, *, assign: str | None = None, assign_settings=None,
          settings: stop_search.TdoSettings | None = None, seed: int, deadline: Deadline = NEVER) -> FleetMissionResult:
    """The fleet mission ``kind`` (one of ``KINDS``, module doc) with the registered
    assignment method ``assign`` (default ``DEFAULT_ASSIGN[kind]``); ``settings``: the
    ``tdo`` mission's stop search. ``seed``: the seed of the k-means seedings and of every
    assignment solve. Raises ``InfeasibleError`` if the method finds no feasible assignment
    at the stops."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    clock = Stopwatch()
    assign = assign or DEFAULT_ASSIGN[kind]
    scorer = _Scorer(scenario, assign, assign_settings, seed, deadline)
    fields = [flight_field(scenario, q0) for q0 in scenario.uav_starts]
    n_path_solves = 0
    if kind == "tdo":
        at, flown, n_path_solves, finished = tdo_stops(scenario, fields, assign, assign_settings, settings, seed, deadline)
        stops, paths = path_stops(flown, at)
    else:
        index = tuple(START for _ in fields) if kind == "stay" else tuple(clusters(scenario, fields, seed)[0])
        stops, paths = placement(scenario, fields, index)
        at, finished = np.array([s["position"] for s in stops], dtype=float), True
        try:
            scorer.S(at)
        except Expired:
            scorer.S(at, last=True)
            finished = False
    S, res = scorer.S(at, last=True)
    if not math.isfinite(S):
        raise InfeasibleError(f"no feasible assignment by {assign!r} at the {kind} stops of the fleet")
    flights = fleet_flight_cost(scenario, [s["slots"] for s in stops])
    return FleetMissionResult(
        L=S + flights, S=S, flight_energy=flights, stops=stops, paths=paths, result=res, assign=assign, kind=kind,
        n_solves=n_path_solves + len(scorer.solved), seed=seed, solve_time_s=clock.elapsed(),
        status="feasible" if finished else "time_limit",
        message="" if finished else f"the time limit cut the fleet's {kind} mission: the best stops found by then")


def tdo_stops(scenario: Scenario, fields, assign: str, assign_settings, settings, seed: int, deadline: Deadline):
    """``(at (U, 2), per UAV (its flown path, t_stop), TDO's solves, finished)``: each UAV's TDO stop
    (``tdo.solve``, the bound search) for its own cluster's tasks (module doc); cut by
    ``deadline``, the UAV being searched keeps its best slot so far and the later ones stay
    at their starts."""
    _, cluster, labels = clusters(scenario, fields, seed)
    at = np.array(scenario.uav_starts, dtype=float)
    flown = [(at[u:u + 1].copy(), 0) for u in range(scenario.n_uav)]
    n_solves = 0
    for u in range(scenario.n_uav):
        own = cluster_batch(scenario, u, labels == cluster[u])
        if own is None:
            continue
        stop = stop_search.solve(own, assign=assign, assign_settings=assign_settings, settings=settings, seed=seed,
                                 deadline=deadline)
        n_solves += stop.n_solves
        at[u] = stop.stop
        path = slot_positions(np.stack([own.uav_start, own.mds[target_md(own)]]), scenario.params.v_max, scenario.params.L)
        flown[u] = (path[:stop.t_stop + 1], stop.t_stop)
        if not stop.finished:
            return at, flown, n_solves, False
    return at, flown, n_solves, True


def cluster_batch(scenario: Scenario, u: int, mds: np.ndarray) -> Scenario | None:
    """UAV u alone with the tasks of the MDs ``mds`` (a mask (K,)): the one-UAV scenario its
    TDO flies (its target the cluster's busiest MD); None when they have no task."""
    keep = mds[scenario.task_md]
    if not np.any(keep):
        return None
    q0 = np.asarray(scenario.uav_starts[u], dtype=float)
    return replace(scenario, params=scenario.params.with_(n_uav=1), uav_start=q0, uav_starts=q0[None, :],
                   task_md=scenario.task_md[keep], s=scenario.s[keep], o=scenario.o[keep], c=scenario.c[keep])


def path_stops(flown: list, at: np.ndarray) -> tuple[list, list]:
    """Per UAV its stop on its straight path (``cell`` None: a point of the segment) and the
    flown part of the path."""
    stops = [{"uav": u, "cell": None, "position": at[u].tolist(), "slots": int(t)} for u, (_, t) in enumerate(flown)]
    return stops, [np.asarray(path, dtype=float) for path, _ in flown]
