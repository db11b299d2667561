"""The certified best stop point anywhere in the city (ours, docs/model.md section 9).

TDO (``formulations.mission.tdo``) only stops on the path toward the target MD. Here the
UAV may serve the batch from any reachable position:

    L_glob = min over q of  L(q) = S*(q) + eps T(q) E_u,

``q`` over the start ``q0`` (``T = 0``) and the centres of the free cells reachable from
the start cell ``c0``, with

    T(q) = ceil(l(q) / (v_max L)),   l(q) = |q0 - c0| + a * octile(c0, q)

(docs/model.md section 9): the leg to the centre of the start cell, then the shortest
8-connected grid path without corner cutting. ``E_u`` is TDO's flight energy of one slot.
``S_h(q)`` is the objective of assignment method h at q (``best`` by default, certified),
re-evaluated by the model; h is called with the same seed at every position, so a seeded
heuristic is a function of q and "the brute-force answer" is well defined.

The flight-length field
-----------------------
One exact single-source search: ``formulations.paths.exact.octile_distances`` (scipy's
Dijkstra on the project's cached cell graph, the same no-corner-cutting moves as every
planner) from ``c0``; cells it cannot reach are not candidates.

Region bound
------------
A region is an axis-aligned box of cells (a quadtree node) holding at least one candidate;
let ``[lo, hi]`` be the box spanned by the centres of its candidates. For MD j let
``d-_j = dist(w_j, [lo, hi])`` (the nearest point of the box, ``clip(w_j, lo, hi)``) and
take the links at that distance under the ``distance`` link model (``model.links`` at the
nearest point): gain ``g+_j = beta0 / (h^2 + d-_j^2)``, offloading allowed iff
``d-_j <= R_comm``. For every candidate q of the region ``d_j(q) >= d-_j``, the gain falls
with distance, the ``nlos`` model only lowers gains and the ``blocked`` model only forbids
links, so these links are at least as good as the true ones at every q of the region, under
every link model (a single cell uses the exact ``model.links`` at its centre). Every delay
and energy of docs/model.md section 4 is non-increasing in the gain and more offloading only
enlarges the feasible set, so the optimum ``B(R)`` at the optimistic links satisfies
``B(R) <= S*(q) <= S_h(q)`` for every q in R; TDO's bounds are lower bounds on ``B(R)``:
``cheap`` (``tdo.cheap_bound``), ``dual`` (weak duality of
``formulations.assignment.percell.lagrangian``, valid at any multipliers ``lam, mu >= 0``:
the largest of its values at (0, 0), at the multipliers of the relaxation at the root
region's links and at those of the relaxation at the incumbent stop, the last tried first;
near the incumbent these make it almost the relaxation's bound) and ``relax``
(``formulations.assignment.relax``). ``T`` is non-decreasing in ``l``, so
``eps T(q) E_u >= eps T_min(R) E_u`` with ``T_min(R)`` the least ``T`` of R's candidates. Hence

    ell(R) = b(R) + eps T_min(R) E_u <= L(q)   for every candidate q in R,

for the computed floats too (rounding is monotone; the bounds carry relative safety margins).

Why the answer is the brute-force scan's (proof)
------------------------------------------------
Give every candidate an index: -1 for ``q0``, ``x * G + y`` for cell (x, y); the brute-force
answer is the lexicographic minimum of the key ``(L(q), index)``. ``q0`` is solved first.
A region's ``first`` is the least index of its candidates. Let ``(L_inc, i_inc)`` be the
least key solved so far. A region is discarded only if ``ell(R) > L_inc`` or
(``ell(R) >= L_inc`` and ``first(R) > i_inc``): either way every candidate of R has a key
``> (L_inc, i_inc)``. The incumbent key only decreases, so every discarded candidate's key
exceeds the final incumbent's, and every candidate not discarded is solved (a region that
is not discarded is tightened by the next bound kind, split into its quadrants, or, being
one cell, solved). So the final incumbent is the lexicographic minimum over all candidates:
the same stop and the same float ``L`` as the scan (both compute ``L`` from the same
deterministic solve). The best-first queue is ordered by ``(ell, first)``, and the search
stops as soon as the least ``ell`` left exceeds ``L_inc``.

Certified lower bound: every candidate is either in a discarded (or left) region, with
``L(q) >= ell(R)``, or solved, with ``L(q) >= lb(q) + eps T(q) E_u``, ``lb(q)`` the method's
certified ``lower_bound`` on ``S*(q)`` when it has one (``best``), else the bound of the
region that solved it. ``lower_bound`` is the minimum of these numbers, so
``lower_bound <= L_glob``; with ``best`` at the optimum it is within best's own gap of
``L_glob``. ``status`` is the assignment status at the stop (``optimal`` only from a method
that proves it, as ``best``, and only when ``L_glob`` is within
``formulations.core.result.OPTIMALITY_TOLERANCE`` of ``lower_bound``: else ``feasible``), or
``time_limit`` for a run cut by its time limit, which reports the best stop solved so far
with the same valid bound (its open regions count as left). A run that its iteration budget
(``termination.max_iterations``, ``bestfirst``) stops answers the same way, with the
status of a finished run and a message that says so: the cut depends on the work done,
not on the clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from formulations.core import flight
from formulations.assignment import fits
from formulations.core.errors import InfeasibleError
from formulations.core.grid import Grid
from formulations.core.model import Links, Scenario, links, own_links, trajectory_value
from formulations.core.result import Result, SolveResult, Stopwatch, certified_status
from formulations.mission.bestfirst import BestFirst
from formulations.mission.bounds import bounds_setting, levels_setting, relaxation_within
from formulations.core.deadline import NEVER, Deadline, Expired, OutOfTime
from formulations.core.settings import Settings, setting
from formulations.core.termination import BUDGETED, Termination

# What this search shares with TDO: the slot energy, the bounds, the seeded solver, the
# re-certification (one import block, docs/model.md section 7).
from formulations.mission.tdo import (
    certified_objective,
    cheap_bound,
    slot_solver,
)
from formulations.paths.exact import octile_distances, octile_path

METHOD = "global"


@dataclass(frozen=True, kw_only=True)
class GlobalSettings(Settings):
    """``bounds``: the region bounds, tried in this order (module doc); ``n_levels``,
    ``n_dual_levels``: as ``TdoSettings`` (the dual's refined offload price makes its bound
    the same at 32 levels as at 100 on paper batches, at a third of the cost);
    ``termination.time_limit`` (s): the whole call, setup included; a cut run has status
    ``time_limit`` and a valid ``lower_bound``; ``termination.max_iterations``: the regions
    (products of a fleet) explored (``bestfirst``), a run it stops keeps a valid
    ``lower_bound`` and is the same on every machine."""

    bounds: tuple[str, ...] = bounds_setting(("cheap", "dual"))
    n_levels: int = levels_setting(64, 1)
    n_dual_levels: int = levels_setting(32, 2)
    termination: Termination = setting(Termination(), uses=BUDGETED)


# ---------------------------------------------------------------------------------------
# The flight-length field (docs/model.md section 9)
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FlightField:
    """``length[x, y] = l(q)`` (m) and ``slots[x, y] = T(q)`` at every candidate cell centre,
    ``inf`` / -1 elsewhere (blocked or unreachable); ``start_cell = c0``."""

    start_cell: tuple[int, int]
    length: np.ndarray
    slots: np.ndarray

    @property
    def candidates(self) -> np.ndarray:
        return np.isfinite(self.length)


def slots_for_length(length, v_max: float, L: float) -> np.ndarray:
    """``T = ceil(l / (v_max L))``, with ``slot_positions``' rounding (a length a hair over a
    whole number of slots, by float error, is not charged one more slot)."""
    step = v_max * L
    return np.ceil(np.asarray(length, dtype=float) / step * (1 - 1e-12)).astype(np.int64)


def flight_field(scenario: Scenario, start=None) -> FlightField:
    """``l(q) = |q0 - c0| + a octile(c0, q)`` and ``T(q)`` for every free cell reachable from
    the start cell (one Dijkstra on the cell graph, ``octile_distances``); ``q0`` is
    ``start`` (a fleet's UAV, docs/model.md section 13), default the UAV start."""
    grid, p = scenario.grid, scenario.params
    q0 = scenario.uav_start if start is None else np.asarray(start, dtype=float)
    c0 = grid.cell_of(q0)
    lead = float(np.hypot(*(q0 - grid.centre(c0))))
    length = lead + grid.cell * octile_distances(grid, [c0])[0]
    slots = np.where(np.isfinite(length), slots_for_length(np.where(np.isfinite(length), length, 0.0), p.v_max, p.L), -1)
    return FlightField(start_cell=(int(c0[0]), int(c0[1])), length=length, slots=slots)


#: Side of the square of cells the flight field's set-up is timed on under a time limit.
FIELD_SAMPLE = 128
#: The set-up grows faster than the cells (caches): measured 1.1, 2.0 and 3.8 times the
#: linear extrapolation at 256^2, 1024^2 and 2048^2 cells, below (cells / sample)^1.25.
FIELD_GROWTH = 1.25


def refuse_unless_the_setup_fits(scenario: Scenario, deadline: Deadline, n_levels: int) -> None:
    """Under a deadline, the two set-up steps no deadline can cut (the flight field's
    Dijkstra over every cell, and the cheap bound at the start over every task) are timed
    on a sample (``FIELD_SAMPLE`` x ``FIELD_SAMPLE`` cells of the grid; ``fits.SAMPLE``
    tasks), extrapolated (cells to the power ``FIELD_GROWTH``, tasks linearly; times
    ``fits.SAFETY``) and refused with one line
    (``OutOfTime``, exit 2) when they could not end before the deadline (docs/interface.md
    "mission": ``--time-limit``)."""
    if deadline.at is None:
        return
    grid = scenario.grid
    n_cells = grid.width * grid.height
    if n_cells > FIELD_SAMPLE ** 2:
        blocked = grid.blocked[:FIELD_SAMPLE, :FIELD_SAMPLE]
        free = np.argwhere(~blocked)
        if len(free):
            octile_distances(Grid(blocked, grid.cell), free[:1])  # the first call may compile: time a second
            clock = Stopwatch()
            octile_distances(Grid(blocked.copy(), grid.cell), free[:1])  # a new grid: its cell graph is built again
            estimate = fits.SAFETY * clock.elapsed() * (n_cells / FIELD_SAMPLE ** 2) ** FIELD_GROWTH
            if estimate > deadline.remaining():
                raise OutOfTime(f"global: --time-limit cannot hold the flight field over {grid.width} x {grid.height} "
                                 f"cells (about {estimate:.3g} s, timed on {FIELD_SAMPLE} x {FIELD_SAMPLE}); "
                                 "raise the limit or use a coarser city")
    fits.refuse_unless_fits("global", scenario, deadline.remaining(), 0.0,
                            lambda sample: cheap_bound(sample, links(sample), n_levels), "the bound at the start")


def flight_cost(scenario: Scenario, slots) -> float:
    """``eps T E_u``, the weighted flight energy of ``T`` slots (docs/model.md section 7)."""
    return flight.flight_energy(scenario.params, slots)


# ---------------------------------------------------------------------------------------
# Region bounds
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Region:
    """Cells ``[x0, x1) x [y0, y1)`` tightened to its candidates; ``first`` the least candidate
    index, ``T_min`` the least T, ``bound`` the best lower bound on S* found, ``level`` the
    index in ``settings.bounds`` of the strongest bound computed."""

    x0: int
    x1: int
    y0: int
    y1: int
    first: int
    T_min: int
    bound: float
    level: int

    @property
    def is_cell(self) -> bool:
        return self.x1 - self.x0 == 1 and self.y1 - self.y0 == 1


def region_links(scenario: Scenario, free_space: Scenario, lo, hi) -> Links:
    """Links no worse than at any point of the box ``[lo, hi]`` (m), under every link model
    (module doc): per MD j the ``distance``-model links at the box's point nearest ``w_j``
    (``model.own_links``: O(K))."""
    distance, gain, can, _ = own_links(free_space, np.clip(scenario.mds, lo, hi))
    return Links(q=np.asarray(lo, dtype=float), distance=distance, gain=gain, can_offload=can,
                 los=np.ones(scenario.K, dtype=bool))


def box_corners(region: Region, a: float) -> tuple[np.ndarray, np.ndarray]:
    """The corners ``lo, hi`` (m) of the box spanned by the centres of ``region``'s cells."""
    return (np.array([region.x0, region.y0]) + 0.5) * a, (np.array([region.x1, region.y1]) - 0.5) * a


def box_links(scenario: Scenario, region: Region) -> Links:
    """``region_links`` over ``region``'s box (``box_corners``), the root prices' links."""
    free_space = replace(scenario, params=scenario.params.with_(link_model="distance"))
    return region_links(scenario, free_space, *box_corners(region, scenario.grid.cell))


class Quadtree:
    """The regions of a search over the candidate cells ``candidates`` (a bool array of the
    cells ``[x0, x0 + w) x [y0, y0 + h)`` of the grid, ``origin = (x0, y0)``; region
    coordinates are the grid's): a box shrunk to its candidates, with ``first`` (the least
    index ``x * height + y`` of its candidates) and ``T_min`` (the least of ``slots`` over
    them), and its quadrants."""

    def __init__(self, candidates: np.ndarray, slots: np.ndarray, *, height: int, origin=(0, 0)):
        self.candidates, self.slots, self.height = candidates, slots, height
        self.ox, self.oy = int(origin[0]), int(origin[1])

    def root(self) -> Region | None:
        """The region of every candidate (None when there is none), not bounded yet."""
        w, h = self.candidates.shape
        box = self.tight(self.ox, self.ox + w, self.oy, self.oy + h)
        return None if box is None else Region(*box, bound=-math.inf, level=-1)

    def tight(self, x0, x1, y0, y1):
        """The box shrunk to its candidates, with ``first`` and ``T_min``; None if it has none."""
        sub = self.candidates[x0 - self.ox:x1 - self.ox, y0 - self.oy:y1 - self.oy]
        xs, ys = np.flatnonzero(sub.any(axis=1)), np.flatnonzero(sub.any(axis=0))
        if len(xs) == 0:
            return None
        k = int(np.argmax(sub.ravel()))
        first = (x0 + k // sub.shape[1]) * self.height + y0 + k % sub.shape[1]
        T = self.slots[x0 - self.ox:x1 - self.ox, y0 - self.oy:y1 - self.oy][sub]
        return x0 + int(xs[0]), x0 + int(xs[-1]) + 1, y0 + int(ys[0]), y0 + int(ys[-1]) + 1, first, int(T.min())

    def children(self, r: Region):
        """The quadrants of ``r`` that hold candidates, shrunk; they inherit its bound."""
        for quadrant in quadrants(r.x0, r.x1, r.y0, r.y1):
            box = self.tight(*quadrant)
            if box is not None:
                yield Region(*box, bound=r.bound, level=-1)


def quadrants(x0, x1, y0, y1):
    """The quadtree children of a box: its halves along each side longer than one cell."""
    xm, ym = (x0 + x1 + 1) // 2, (y0 + y1 + 1) // 2
    xs = [(x0, xm), (xm, x1)] if x1 - x0 > 1 else [(x0, x1)]
    ys = [(y0, ym), (ym, y1)] if y1 - y0 > 1 else [(y0, y1)]
    for a, b in xs:
        for c, d in ys:
            yield a, b, c, d


class RegionBounder:
    """Lower bounds on S* over a region by kind (module doc), counted in ``counts``."""

    def __init__(self, scenario: Scenario, settings: GlobalSettings, root_link: Links, deadline: Deadline = NEVER):
        self.scenario, self.settings, self.root_link, self.deadline = scenario, settings, root_link, deadline
        self.free_space = replace(scenario, params=scenario.params.with_(link_model="distance"))
        self.counts = {k: 0 for k in settings.bounds}
        self._multipliers = None
        self.learned: list[tuple[float, float]] = []

    def link(self, region: Region) -> Links:
        """The exact links at a cell's centre; for a larger region ``region_links`` over its box."""
        if region.is_cell:
            return links(self.scenario, box_corners(region, self.scenario.grid.cell)[0])
        return region_links(self.scenario, self.free_space, *box_corners(region, self.scenario.grid.cell))

    def __call__(self, kind: str, region: Region, enough: float = math.inf) -> float:
        """A lower bound of kind ``kind`` on S* over ``region`` (``at`` its optimistic links)."""
        return self.at(kind, self.link(region), enough)

    def at(self, kind: str, link: Links, enough: float = math.inf) -> float:
        """A lower bound of kind ``kind`` on the optimum at links ``link``. ``dual`` tries the
        multipliers newest first (the incumbent's, the root's, (0, 0)) and stops at the first
        value above ``enough`` (the search discards the region then anyway); it returns the
        largest value it computed, valid at any multipliers."""
        self.counts[kind] += 1
        if kind == "cheap":
            return cheap_bound(self.scenario, link, self.settings.n_levels)
        if kind == "relax":
            return relaxation_within(self.scenario, link, self.deadline).bound.value
        from formulations.assignment import percell

        pt = percell.per_task(self.scenario, link, self.settings.n_dual_levels)
        bound = -math.inf
        for lam, mu in reversed(self.multipliers()):
            bound = max(bound, percell.lagrangian(self.scenario, pt, lam, mu).value)
            if bound > enough:
                break
        return bound

    def multipliers(self) -> list[tuple[float, float]]:
        """(0, 0), the budget prices of the relaxation at the root links (if they matter) and
        those at the incumbent stop (``learn``)."""
        if self._multipliers is None:
            root = relaxation_within(self.scenario, self.root_link, self.deadline).bound
            p = self.scenario.params
            priced = root.lam * p.N_c + root.mu * p.F_U > 1e-6 * abs(root.value)
            self._multipliers = [(0.0, 0.0)] + ([(root.lam, root.mu)] if priced else [])
        return self._multipliers + self.learned

    def learn(self, scenario: Scenario, res: SolveResult, q) -> None:
        """Price the budgets as the relaxation at the new incumbent stop q does: its
        multipliers (from ``res.info`` when the method reports them, as ``best`` does, else
        one relaxation at q). Near q they make the dual bound almost the relaxation's."""
        info = res.info or {}
        if "relax_lam" in info and "relax_mu" in info:
            lam, mu = float(info["relax_lam"]), float(info["relax_mu"])
        else:
            bound = relaxation_within(scenario, links(scenario, q), self.deadline).bound
            lam, mu = bound.lam, bound.mu
        self.learn_prices(lam, mu)

    def learn_prices(self, lam: float, mu: float) -> None:
        """Try the budget prices ``lam, mu`` first from now on (valid at any prices >= 0)."""
        self.learned = [(lam, mu)] if (lam, mu) != (0.0, 0.0) else []


# ---------------------------------------------------------------------------------------
# The search
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class GlobalRecord:
    """What a callback sees after every assignment solve."""

    n_solves: int
    cell: tuple[int, int] | None
    L: float
    best_L: float
    n_regions: int
    elapsed_s: float


class ServedAtStop:
    """A placement result's ``assign_status`` and ``decision``: those of ``result``, the
    assignment at the stop (or stops)."""

    @property
    def assign_status(self) -> str:
        return self.result.status

    @property
    def decision(self):
        return self.result.decision


@dataclass(frozen=True, kw_only=True, eq=False)
class GlobalResult(ServedAtStop, Result):
    """The global stop (docs/model.md section 9); ``to_json`` is the ``mission`` JSON of
    docs/interface.md for ``stop_kind = "global"``, with ``lower_bound`` and ``path``.
    ``status``: ``stop_status`` (the assignment status at the stop, ``optimal`` only within
    the tolerance of ``lower_bound``; ``time_limit`` for a cut search; the result protocol,
    ``formulations.core.result.Result``).

    ``stop_cell`` is None when the best stop is the start ``q0`` itself."""

    L: float
    lower_bound: float
    S: float
    flight_energy: float
    t_stop: int
    stop: np.ndarray
    stop_cell: tuple[int, int] | None
    path: np.ndarray
    path_R: float
    path_length_m: float
    result: SolveResult
    assign: str
    n_candidates: int
    n_solves: int
    n_regions: int
    n_bounds: dict
    n_iterations: int
    seed: int
    solve_time_s: float
    solved: dict = field(default_factory=dict)

    JSON_FIELDS: ClassVar[tuple] = (
        "L", "t_stop", "stop", ("S_at_stop", "S"), "flight_energy", "path_R", "method", "stop_kind", "solve_time_s",
        "lower_bound", "path", "stop_cell", "assign", "path_length_m", "n_candidates",
        ("n_assignment_solves", "n_solves"), "n_regions", "n_bounds", "n_iterations", "status", "message", "assign_status", "seed",
        "decision")

    @property
    def method(self) -> str:
        return METHOD if self.assign == "best" else f"{self.assign}+global"

    @property
    def stop_kind(self) -> str:
        return "global"


class _Search(BestFirst):
    """The best-first branch and bound of the module doc (``bestfirst.BestFirst``)."""

    def __init__(self, scenario, field_, solve_at, settings, clock, callback, deadline: Deadline = NEVER):
        super().__init__()
        self.scenario, self.field, self.solve_at, self.settings = scenario, field_, solve_at, settings
        self.clock, self.callback, self.deadline = clock, callback, deadline
        self.height = scenario.grid.height
        self.tree = Quadtree(field_.candidates, field_.slots, height=self.height)
        self.best = (math.inf, math.inf)
        self.n_regions = 0
        root = self.tree.root()
        self.bounder = None
        if root is not None:
            self.bounder = RegionBounder(scenario, settings, self._root_link(root), deadline)
            self.push_root(root)

    def _root_link(self, root: Region) -> Links:
        return box_links(self.scenario, root)

    # -- regions ------------------------------------------------------------------------

    def bounded(self, r: Region, level: int) -> Region:
        self.n_regions += level == 0
        enough = self.best[0] - flight_cost(self.scenario, r.T_min)
        b = max(r.bound, self.bounder(self.settings.bounds[level], r, enough))
        return replace(r, bound=b, level=level)

    def ell(self, r: Region) -> float:
        return r.bound + flight_cost(self.scenario, r.T_min)

    def children(self, r: Region):
        return self.tree.children(r)

    # -- candidates ---------------------------------------------------------------------

    def solve(self, index: int, q, T: int, region_bound: float, *, last: bool = False) -> None:
        res = self.solve_at.last(q) if last else self.solve_at(q)
        S = float(certified_objective(self.scenario, res, q))
        flight = flight_cost(self.scenario, T)
        Lq = S + flight
        lb = res.lower_bound if res.lower_bound is not None and math.isfinite(res.lower_bound) else -math.inf
        self.solved[index] = (Lq, res, S, max(lb, region_bound) + flight)
        improved = (Lq, index) < self.best and math.isfinite(Lq)
        self.best = min(self.best, (Lq, index))
        if self.callback is not None:
            cell = None if index < 0 else (index // self.height, index % self.height)
            self.callback(GlobalRecord(n_solves=len(self.solved), cell=cell, L=Lq, best_L=self.best[0],
                                       n_regions=self.n_regions, elapsed_s=self.clock.elapsed()))
        if improved and not last and self.bounder is not None and "dual" in self.settings.bounds:
            self.bounder.learn(self.scenario, res, q)  # may raise Expired: the solve is already taken in

    def is_leaf(self, r: Region) -> bool:
        return r.is_cell

    def solve_leaf(self, r: Region) -> None:
        self.solve(r.first, self.scenario.grid.centre(np.array([r.x0, r.y0])), r.T_min, r.bound)


def search_deadline(scenario: Scenario, settings: GlobalSettings, deadline: Deadline) -> Deadline:
    """A global search's deadline: the earlier of ``deadline`` and
    ``settings.termination.time_limit`` (from now); refused up front when its set-up cannot
    end in time (``refuse_unless_the_setup_fits``)."""
    if settings.termination.time_limit is not None:
        own = Deadline(settings.termination.time_limit)
        deadline = own if deadline.at is None or own.at < deadline.at else deadline
    refuse_unless_the_setup_fits(scenario, deadline, settings.n_levels)
    return deadline


def solve(scenario: Scenario, *, assign: str = "best", assign_settings=None, settings: GlobalSettings | None = None,
          seed: int, callback=None, deadline: Deadline = NEVER) -> GlobalResult:
    """``L_glob`` and its stop by branch and bound over quadtree regions (module doc).

    ``assign``: a registered assignment method (``best``: certified; any other gives a
    heuristic mission). ``seed``: the one seed used at every position. The search stops at the earlier of ``deadline`` and
    ``settings.termination.time_limit`` (from the call). Raises ``InfeasibleError`` if the method finds
    no feasible assignment anywhere.
    """
    clock = Stopwatch()
    settings = settings or GlobalSettings()
    deadline = search_deadline(scenario, settings, deadline)
    field_ = flight_field(scenario)
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed, deadline=deadline)
    search = _Search(scenario, field_, solve_at, settings, clock, callback, deadline)
    q0_bound = cheap_bound(scenario, links(scenario), settings.n_levels)
    try:
        search.solve(-1, scenario.uav_start, 0, q0_bound)
    except Expired:
        if -1 not in search.solved:
            search.solve(-1, scenario.uav_start, 0, q0_bound, last=True)
    stopped = search.run()
    L, index = search.best
    if not math.isfinite(L):
        raise InfeasibleError(f"no feasible assignment by {assign!r} at any reachable position")
    return _result(scenario, field_, search, int(index), assign, seed, stopped, clock)


def stop_status(res: SolveResult, L: float, lower_bound: float, stopped: str | None) -> tuple[str, str]:
    """The global stop's ``(status, message)``: ``time_limit`` for a search its time limit cut
    (``stopped``, ``BestFirst.run``), else the assignment status at the stop, where ``optimal``
    stands only when ``L`` is within ``OPTIMALITY_TOLERANCE`` of the search's ``lower_bound``
    (``within_tolerance``: the other solved positions' bounds count too), else it is
    ``feasible`` and the message says why; a search its iteration budget stopped says so."""
    if stopped == "time_limit":
        return "time_limit", "the time limit cut the global search: the best stop solved by then, lower_bound valid"
    status, why = certified_status(L, lower_bound) if res.status == "optimal" else (res.status, "")
    if stopped == "max_iterations":
        why = "; ".join(filter(None, ("the iteration budget (termination.max_iterations) stopped the global search: "
                                      "the best stop solved by then, lower_bound valid", why)))
    return status, why


def _result(scenario, field_, search: _Search, index: int, assign, seed, stopped: str | None, clock) -> GlobalResult:
    grid, p = scenario.grid, scenario.params
    Lq, res, S, _ = search.solved[index]
    lower_bound = search.lower_bound()
    status, message = stop_status(res, Lq, lower_bound, stopped)
    if index < 0:
        cell, T, path = None, 0, scenario.uav_start[None, :]
    else:
        cell = (index // grid.height, index % grid.height)
        T = int(field_.slots[cell])
        path = np.vstack([scenario.uav_start, grid.centre(octile_path(grid, field_.start_cell, cell))])
    legs = np.hypot(*np.diff(path, axis=0).T)
    R = trajectory_value(path, phi=p.phi, unit=grid.cell).R if len(path) > 1 else 0.0
    return GlobalResult(
        L=Lq, lower_bound=lower_bound, S=S, flight_energy=flight_cost(scenario, T), t_stop=T,
        stop=np.asarray(path[-1], dtype=float), stop_cell=cell, path=path, path_R=float(R), path_length_m=float(legs.sum()),
        result=res, assign=assign, status=status, message=message, n_candidates=int(field_.candidates.sum()) + 1,
        n_solves=len(search.solved), n_regions=search.n_regions, n_bounds=dict(search.bounder.counts) if search.bounder else {},
        n_iterations=search.n_iterations, seed=seed, solve_time_s=clock.elapsed(),
        solved={k: v[0] for k, v in search.solved.items()},
    )


def brute_force(scenario: Scenario, *, assign: str = "best", assign_settings=None, seed: int) -> tuple[float, int, dict]:
    """The scan the search must agree with: ``(L_glob, index, {index: L})`` over q0 (index -1)
    and every candidate cell (index ``x G + y``), the least key ``(L, index)``, with the
    assignment method at ``seed`` everywhere."""
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed)
    field_ = flight_field(scenario)
    grid = scenario.grid
    values = {-1: float(certified_objective(scenario, solve_at(scenario.uav_start), scenario.uav_start))}
    for x, y in zip(*np.nonzero(field_.candidates)):
        q = grid.centre(np.array([x, y]))
        values[int(x) * grid.height + int(y)] = float(certified_objective(scenario, solve_at(q), q)) + flight_cost(scenario, int(field_.slots[x, y]))
    L, index = min((v, k) for k, v in values.items())
    return L, index, values
