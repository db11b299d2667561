"""The certified global placement of a fleet (docs/model.md section 13): where each of U
UAVs should stop to serve one batch.

    L_glob = min over (q_1, ..., q_U) of  L(q) = S*(q_1, ..., q_U) + eps sum_u T_u(q_u) E_u,

each ``q_u`` over UAV u's start ``q0_u`` (``T_u = 0``) and the centres of the free cells
reachable from its start cell, ``T_u`` its shortest-path slots exactly as the single-UAV
global stop measures them (``global_stop.flight_field`` from ``q0_u``), ``S*`` the fleet's
batch optimum at those positions (docs/model.md section 12; ``best`` by default, re-evaluated
by the model) and ``E_u`` the flight energy of one slot. U = 1 is ``global_stop``'s problem.

Nodes and products
------------------
Each UAV has a tree of *nodes*: the root holds its start and all its candidate cells; its
children are the start alone and the tight box of the cells; a box's children are its
quadrants (``global_stop.quadrants``), down to single cells. A *product* is one node per
UAV, ``P = N_1 x ... x N_U``; splitting one of its nodes into the node's children splits P
into disjoint products, so the products of the search always partition the tuples left,
and each tuple lies in exactly one leaf (a product of single candidates).

Product bound
-------------
A node's links are optimistic for every point in it: a single candidate's are exact
(``model.link_table`` at it); a box's are, per MD j, the ``distance``-model links at the
point of the box spanned by its candidates' centres (and the start, for the root) nearest
``w_j`` (``global_stop.region_links``). The fleet's cost of a task served by UAV u depends
on u's position only through the gain ``g_uj`` and whether u's link allows MD j
(docs/model.md section 12), both at least as good at the node's links as at any point of
it, and every delay and energy is non-increasing in the gain; so the fleet optimum ``B(P)``
at the stacked node links satisfies ``B(P) <= S*(q)`` for every tuple q of P, and so does
every lower bound on ``B(P)``: ``cheap`` (per task the least, over MD and each UAV's two
sites, of ``bounds.cheap_site_costs`` at that UAV's node links: "each task's best site over
the regions", budgets dropped), ``dual`` (``percell.lagrangian`` over the (task, UAV) pairs
of the stacked pieces, weak duality at any prices ``lam_u, mu_u >= 0``: all zero, those of
the relaxation at the root product's links and those of the relaxation at the incumbent,
newest first) and ``relax`` (``relax.relaxation`` at the stacked links). Each ``T_u`` is
non-decreasing in the path length, so ``sum_u eps T_u E_u >= sum_u eps T_min(N_u) E_u``:

    ell(P) = b(P) + eps sum_u T_min(N_u) E_u <= L(q)   for every tuple q of P.

Why the answer is the brute-force scan's (proof)
------------------------------------------------
A candidate's index is -1 for the start and ``x G + y`` for cell (x, y); a tuple's key is
``(L(q), (i_1, ..., i_U))``, ordered lexicographically, and the scan's answer is the least
key. A product's ``first`` is the tuple of its nodes' least indices: every tuple of P has
each index at least ``first``'s, so its index tuple is lexicographically at least
``first``. The all-starts tuple is solved first. With ``(L_inc, i_inc)`` the least key solved
so far, a product is discarded only when ``ell(P) > L_inc``, or ``ell(P) >= L_inc`` and
``first(P) > i_inc``: either way every tuple of P has a key ``> (L_inc, i_inc)``. The
incumbent only decreases, so every discarded tuple's key exceeds the final incumbent's;
every product not discarded is bounded more tightly, split, or (a leaf) solved, so the final
incumbent is the least key over all tuples: the scan's tuple and float ``L`` (the same
deterministic solve at the same positions). The queue is ordered by ``(ell, first)``; the
search stops when the least ``ell`` left exceeds ``L_inc``.

Symmetric UAVs (proof)
----------------------
UAVs with the same start point are *symmetric*: they have the same flight field, hence the
same candidates and the same ``T``, and the same resources (docs/model.md section 12), and
a UAV's position enters the cost only through the tasks it serves. Exchanging the positions
of two symmetric UAVs u, v and the labels ``uav = u``, ``uav = v`` of a decision maps fleet
decisions onto fleet decisions of the same cost, so ``S*`` and the flight sum, hence
``L``, are unchanged. Every tuple therefore has the same ``L`` as its *canonical* form, the
tuple whose indices are sorted within each class of symmetric UAVs, and sorting the entries
of fixed positions is the lexicographically least of their arrangements: the least key over
all tuples is that of a canonical tuple. The search keeps only products that may hold a
canonical tuple (a class's nodes, in UAV order, admit non-decreasing indices between their
least and greatest: a necessary condition) and solves only canonical leaves, so a class of k
UAVs with m candidates is searched over ``C(m + k - 1, k)`` leaves, not ``m^k`` (for
k = U: not U! times each placement). The bound stays valid for every tuple: a tuple dropped
here has the ``L*`` of its canonical form, which a kept product covers. This is exact for the
true ``S*``; a method's ``S_h`` at exchanged positions may differ within its own gap (``best``)
or more (a heuristic), and the answer is the least over canonical tuples.

Certified lower bound: every tuple is in a discarded or left product (``L >= ell``), or is a
solved leaf (``L >= lb + flights``, ``lb`` the method's certified ``lower_bound`` when it has
one, else the leaf's bound), or is the exchange of one of these (symmetry); ``lower_bound``
is the least of these numbers, so ``lower_bound <= L_glob``. ``status`` is ``optimal`` only
when the method proved its answer at the chosen tuple and ``L`` is within
``formulations.core.result.OPTIMALITY_TOLERANCE`` of ``lower_bound``
(``global_stop.stop_status``), ``feasible`` otherwise, ``time_limit`` for a run cut by its limit (the best tuple
solved by then, its valid bound; open products count as left); a run its iteration budget
(``termination.max_iterations``: products explored) stops answers the same way with the status of a finished
run and a message that says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from formulations.assignment import percell
from formulations.core.deadline import NEVER, Deadline, Expired
from formulations.core.errors import InfeasibleError
from formulations.core.model import Links, Scenario, link_table, links
from formulations.core.result import Result, SolveResult, Stopwatch
from formulations.mission.bestfirst import BestFirst
from formulations.mission.bounds import SAFETY, cheap_site_costs, relaxation_within
from formulations.mission.global_stop import (
    FlightField,
    GlobalSettings,
    Quadtree,
    ServedAtStop,
    box_corners,
    flight_cost,
    flight_field,
    quadrants,
    region_links,
    search_deadline,
    stop_status,
)
from formulations.mission.tdo import certified_objective, slot_solver
from formulations.paths.exact import octile_path

METHOD = "global"
#: The index of a UAV's start among its candidates.
START = -1


@dataclass(frozen=True, eq=False)
class Node:
    """A set of one UAV's candidates: its start (``start``) and/or the candidate cells of the
    box ``[x0, x1) x [y0, y1)`` (``cells``); ``first``/``last`` the least/greatest index,
    ``T_min`` the least ``T``."""

    start: bool
    cells: bool
    x0: int
    x1: int
    y0: int
    y1: int
    first: int
    last: int
    T_min: int

    @property
    def is_single(self) -> bool:
        return not (self.start and self.cells) and (self.start or (self.x1 - self.x0 == 1 and self.y1 - self.y0 == 1))

    @property
    def size(self) -> int:
        """Cells of its box (the start counts one): the search splits the largest node first."""
        return (self.x1 - self.x0) * (self.y1 - self.y0) * self.cells + self.start


class UavTree:
    """UAV u's flight field and nodes, with each node's links and bound pieces computed once
    (``cheap``: ``cheap_site_costs``; ``priced``: ``percell.priced_site_options`` at its prices)."""

    def __init__(self, scenario: Scenario, uav: int, settings: GlobalSettings, free_space: Scenario):
        self.scenario, self.uav, self.settings, self.free_space = scenario, uav, settings, free_space
        self.q0 = np.asarray(scenario.uav_starts[uav], dtype=float)
        self.field: FlightField = flight_field(scenario, self.q0)
        self.height = scenario.grid.height
        self.tree = Quadtree(self.field.candidates, self.field.slots, height=self.height)
        self._links: dict = {}
        self._cheap: dict = {}
        self._priced: dict = {}

    @property
    def n_candidates(self) -> int:
        return int(self.field.candidates.sum()) + 1

    def box(self, x0, x1, y0, y1, *, start: bool = False) -> Node | None:
        tight = self.tree.tight(x0, x1, y0, y1)
        if tight is None:
            return None
        bx0, bx1, by0, by1, first, T_min = tight
        sub = self.field.candidates[bx0:bx1, by0:by1]
        k = int(np.flatnonzero(sub.ravel())[-1])
        last = (bx0 + k // sub.shape[1]) * self.height + by0 + k % sub.shape[1]
        if start:
            first, T_min = START, 0
        return Node(start=start, cells=True, x0=bx0, x1=bx1, y0=by0, y1=by1, first=first, last=last, T_min=T_min)

    def root(self) -> Node:
        """The start and every candidate cell (the start cell is free, so there is one)."""
        return self.box(0, self.scenario.grid.width, 0, self.height, start=True)

    def start_node(self) -> Node:
        return Node(start=True, cells=False, x0=0, x1=0, y0=0, y1=0, first=START, last=START, T_min=0)

    def children(self, node: Node):
        if node.start and node.cells:
            yield self.start_node()
            yield self.box(node.x0, node.x1, node.y0, node.y1)
            return
        for box in quadrants(node.x0, node.x1, node.y0, node.y1):
            child = self.box(*box)
            if child is not None:
                yield child

    def point(self, node: Node) -> np.ndarray:
        """The position of a single candidate."""
        return self.q0 if not node.cells else self.scenario.grid.centre(np.array([node.x0, node.y0]))

    def key(self, node: Node) -> tuple:
        return node.start, node.cells, node.x0, node.x1, node.y0, node.y1

    def link(self, node: Node) -> Links:
        """One UAV's links, optimistic over the node (module doc), exact at a single candidate."""
        key = self.key(node)
        if key not in self._links:
            self._links[key] = self._node_link(node)
        return self._links[key]

    def _node_link(self, node: Node) -> Links:
        if node.is_single:
            q = self.point(node)
            d, gain, can, los = (v[0] for v in link_table(self.scenario, q[None, :]))
            return Links(q=q, distance=d, gain=gain, can_offload=can, los=los)
        lo, hi = box_corners(node, self.scenario.grid.cell)
        if node.start:
            lo, hi = np.minimum(lo, self.q0), np.maximum(hi, self.q0)
        return region_links(self.scenario, self.free_space, lo, hi)

    def cheap(self, node: Node) -> np.ndarray:
        key = self.key(node)
        if key not in self._cheap:
            self._cheap[key] = cheap_site_costs(self.scenario, self.link(node), self.settings.n_levels)
        return self._cheap[key]

    def priced(self, node: Node, lam: float, mu: float) -> np.ndarray:
        """(n, 2): per task its MD piece and its least priced cost on or via this UAV at the
        node's links and prices ``lam``, ``mu`` (``percell.priced_site_options``)."""
        key = (*self.key(node), lam, mu)
        if key not in self._priced:
            pt = percell.per_task(self.scenario, self.link(node), self.settings.n_dual_levels)
            options = percell.priced_site_options(self.scenario, pt, np.array([lam]), np.array([mu]))
            self._priced[key] = np.stack([options[:, 0], np.min(options[:, 1:], axis=1)], axis=1)
        return self._priced[key]


def fleet_links(parts: list[Links]) -> Links:
    """U single-UAV links stacked into a fleet's (U, K) links (row u from ``parts[u]``)."""
    return Links(q=np.stack([l.q for l in parts]), distance=np.stack([l.distance for l in parts]),
                 gain=np.stack([l.gain for l in parts]), can_offload=np.stack([l.can_offload for l in parts]),
                 los=np.stack([l.los for l in parts]))


def symmetric_classes(scenario: Scenario) -> list[list[int]]:
    """The UAVs grouped by equal start points (module doc "Symmetric UAVs"), each class in
    UAV order; singletons included."""
    classes: list[list[int]] = []
    for u, q in enumerate(scenario.uav_starts):
        for c in classes:
            if np.array_equal(scenario.uav_starts[c[0]], q):
                c.append(u)
                break
        else:
            classes.append([u])
    return classes


def may_hold_canonical(nodes, classes) -> bool:
    """Whether the nodes admit indices non-decreasing within each class, judged on each
    node's least and greatest index (necessary for a canonical tuple; exact for singles)."""
    for c in classes:
        lo = -math.inf
        for u in c:
            lo = max(lo, nodes[u].first)
            if lo > nodes[u].last:
                return False
    return True


def fleet_flight_cost(scenario: Scenario, slots, per_uav=None) -> float:
    """``eps sum_u T_u E_u``, summed over the UAVs in order; ``per_uav``: ``T -> eps T E_u``
    (default ``global_stop.flight_cost``; the search passes a cached one)."""
    cost = per_uav or (lambda T: flight_cost(scenario, T))
    return float(sum(cost(int(T)) for T in slots))


@dataclass(frozen=True, eq=False)
class Product:
    """One node per UAV, its bound ``bound`` on ``S*`` and the index in ``settings.bounds``
    of the strongest bound kind computed (``level``)."""

    nodes: tuple
    bound: float
    level: int

    @property
    def first(self) -> tuple:
        return tuple(n.first for n in self.nodes)

    @property
    def is_leaf(self) -> bool:
        return all(n.is_single for n in self.nodes)


@dataclass(frozen=True, kw_only=True)
class FleetStopRecord:
    """What a callback sees after every leaf solve."""

    n_solves: int
    cells: tuple
    L: float
    best_L: float
    n_products: int
    elapsed_s: float


class ProductBounder:
    """Lower bounds on ``S*`` over a product by kind (module doc), counted in ``counts``."""

    def __init__(self, scenario: Scenario, trees: list[UavTree], settings: GlobalSettings, deadline: Deadline):
        self.scenario, self.trees, self.settings, self.deadline = scenario, trees, settings, deadline
        self.counts = {k: 0 for k in settings.bounds}
        self._root_prices = None
        self.learned: list[tuple[np.ndarray, np.ndarray]] = []

    def links(self, nodes) -> Links:
        return fleet_links([t.link(n) for t, n in zip(self.trees, nodes)])

    def __call__(self, kind: str, nodes, enough: float = math.inf) -> float:
        self.counts[kind] += 1
        if kind == "cheap":
            return self.cheap(nodes)
        if kind == "relax":
            return self.relaxation(self.links(nodes)).bound.value
        bound = -math.inf
        for lams, mus in reversed(self.prices()):
            bound = max(bound, self.dual(nodes, lams, mus))
            if bound > enough:
                break
        return bound

    def dual(self, nodes, lams: np.ndarray, mus: np.ndarray) -> float:
        """``percell.lagrangian`` of the fleet at the nodes' links and prices ``lams``, ``mus``
        (U,): each task's least priced cost over its MD and every UAV's sites, from the
        UAVs' own priced pieces (each pair depends on its own UAV only)."""
        if self.scenario.n_tasks == 0:
            return percell.dual_value(self.scenario, np.zeros(0), lams, mus)[0]
        per = [t.priced(n, float(lam), float(mu)) for t, n, lam, mu in zip(self.trees, nodes, lams, mus)]
        best = np.minimum(per[0][:, 0], np.min(np.stack([p[:, 1] for p in per]), axis=0))
        return percell.dual_value(self.scenario, best, lams, mus)[0]

    def cheap(self, nodes) -> float:
        """``sum_i min(md_i, min_u min(uav_iu, dc_iu))`` over the nodes' cheap site costs."""
        if self.scenario.n_tasks == 0:
            return 0.0
        per = [t.cheap(n) for t, n in zip(self.trees, nodes)]
        offload = np.min(np.stack([np.min(c[:, 1:], axis=1) for c in per]), axis=0)
        total = float(np.sum(np.minimum(per[0][:, 0], offload)))
        return total - SAFETY * abs(total)

    def relaxation(self, link: Links):
        return relaxation_within(self.scenario, link, self.deadline)

    def prices(self) -> list:
        """Zero prices, the relaxation's at the root product's links (if they matter) and
        those learned at the incumbent."""
        if self._root_prices is None:
            U = self.scenario.n_uav
            zero = (np.zeros(U), np.zeros(U))
            root = self.relaxation(self.links([t.root() for t in self.trees])).bound
            lam, mu = percell.uav_prices(root.lam, U), percell.uav_prices(root.mu, U)
            p = self.scenario.params
            priced = float(np.sum(lam) * p.N_c + np.sum(mu) * p.F_U) > 1e-6 * abs(root.value)
            self._root_prices = [zero] + ([(lam, mu)] if priced else [])
        return self._root_prices + self.learned

    def learn(self, res: SolveResult, q) -> None:
        """The budget prices of the relaxation at the new incumbent (from ``res.info`` when the
        method reports them, as ``best`` does, else one relaxation there)."""
        U = self.scenario.n_uav
        info = res.info or {}
        if "relax_lam" in info and "relax_mu" in info:
            lam, mu = info["relax_lam"], info["relax_mu"]
        else:
            bound = self.relaxation(links(self.scenario, q)).bound
            lam, mu = bound.lam, bound.mu
        lam, mu = percell.uav_prices(lam, U), percell.uav_prices(mu, U)
        self.learned = [(lam, mu)] if np.any(lam) or np.any(mu) else []


class _Search(BestFirst):
    """The best-first branch and bound over products (module doc, ``bestfirst.BestFirst``)."""

    def __init__(self, scenario: Scenario, settings: GlobalSettings, solve_at, clock, callback, deadline: Deadline):
        super().__init__()
        self.scenario, self.settings, self.solve_at = scenario, settings, solve_at
        self.clock, self.callback, self.deadline = clock, callback, deadline
        free_space = replace(scenario, params=scenario.params.with_(link_model="distance"))
        self.trees = [UavTree(scenario, u, settings, free_space) for u in range(scenario.n_uav)]
        self.classes = symmetric_classes(scenario)
        self.bounder = ProductBounder(scenario, self.trees, settings, deadline)
        self.best = (math.inf, ())
        self.n_products = 0
        self._flights: dict[int, float] = {}

    def flights(self, nodes) -> float:
        return fleet_flight_cost(self.scenario, [n.T_min for n in nodes], self.flight_of)

    def flight_of(self, T: int) -> float:
        if T not in self._flights:
            self._flights[T] = flight_cost(self.scenario, T)
        return self._flights[T]

    def bounded(self, prod: Product, level: int) -> Product:
        self.n_products += level == 0
        enough = self.best[0] - self.flights(prod.nodes)
        b = max(prod.bound, self.bounder(self.settings.bounds[level], prod.nodes, enough))
        return replace(prod, bound=b, level=level)

    def ell(self, prod: Product) -> float:
        return prod.bound + self.flights(prod.nodes)

    def start(self) -> None:
        """Solve the all-starts tuple, then queue the root product."""
        starts = tuple(t.start_node() for t in self.trees)
        try:
            self.solve(starts, self.bounder("cheap", starts))
        except Expired:
            self.solve(starts, self.bounder("cheap", starts), last=True)
        self.push_root(Product(nodes=tuple(t.root() for t in self.trees), bound=-math.inf, level=-1))

    def solve(self, nodes, bound: float, *, last: bool = False) -> None:
        index = tuple(n.first for n in nodes)
        if index in self.solved:
            return
        q = np.stack([t.point(n) for t, n in zip(self.trees, nodes)])
        res = self.solve_at.last(q) if last else self.solve_at(q)
        S = float(certified_objective(self.scenario, res, q))
        flights = self.flights(nodes)
        Lq = S + flights
        lb = res.lower_bound if res.lower_bound is not None and math.isfinite(res.lower_bound) else -math.inf
        self.solved[index] = (Lq, res, S, max(lb, bound) + flights)
        improved = (Lq, index) < self.best and math.isfinite(Lq)
        self.best = min(self.best, (Lq, index))
        if self.callback is not None:
            self.callback(FleetStopRecord(n_solves=len(self.solved), cells=tuple(self.cell_of(i) for i in index), L=Lq,
                                          best_L=self.best[0], n_products=self.n_products, elapsed_s=self.clock.elapsed()))
        if improved and not last and "dual" in self.settings.bounds:
            self.bounder.learn(res, q)  # may raise Expired: the solve is already taken in

    def cell_of(self, index: int):
        return None if index == START else (index // self.scenario.grid.height, index % self.scenario.grid.height)

    def children(self, prod: Product):
        """The products of ``prod`` with its largest node split into its children (those that
        may hold a canonical tuple)."""
        u = max(range(len(prod.nodes)), key=lambda k: (prod.nodes[k].size * (not prod.nodes[k].is_single), -k))
        for child in self.trees[u].children(prod.nodes[u]):
            nodes = prod.nodes[:u] + (child,) + prod.nodes[u + 1:]
            if may_hold_canonical(nodes, self.classes):
                yield Product(nodes=nodes, bound=prod.bound, level=-1)

    def is_leaf(self, prod: Product) -> bool:
        return prod.is_leaf

    def solve_leaf(self, prod: Product) -> None:
        self.solve(prod.nodes, prod.bound)


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetMissionResult(ServedAtStop, Result):
    """A fleet mission (docs/model.md section 13); ``to_json`` is the ``mission`` JSON of
    docs/interface.md for a fleet. ``stops``: per UAV ``{"uav", "cell", "position",
    "slots"}`` (``cell`` the candidate cell when the stop is a cell centre, None at the start
    or at a point of a straight path); ``paths``: each UAV's flown path to its stop; ``kind``
    the mission (``global``, ``kmeans``, ``tdo``, ``stay``); ``result`` the assignment at
    the stops."""

    L: float
    S: float
    flight_energy: float
    stops: list
    paths: list
    result: SolveResult
    assign: str
    kind: str
    n_solves: int
    seed: int
    solve_time_s: float

    JSON_FIELDS: ClassVar[tuple] = (
        "L", ("S_at_stop", "S"), "flight_energy", "stops", "method", "stop_kind", "solve_time_s", "assign", "n_uav",
        ("n_assignment_solves", "n_solves"), "status", "message", "assign_status", "seed", "paths", "decision")

    @property
    def method(self) -> str:
        return self.kind if self.assign == DEFAULT_ASSIGN.get(self.kind) else f"{self.assign}+{self.kind}"

    @property
    def stop_kind(self) -> str:
        return self.kind

    @property
    def n_uav(self) -> int:
        return len(self.stops)

    @property
    def stop_cells(self) -> list:
        return [s["cell"] for s in self.stops]

    @property
    def at(self) -> np.ndarray:
        """The stop positions (U, 2)."""
        return np.array([s["position"] for s in self.stops], dtype=float)


#: Each fleet mission's assignment method by default (the method's bare name stands for it).
DEFAULT_ASSIGN = {"global": "best", "kmeans": "best", "stay": "best", "tdo": "ca"}


@dataclass(frozen=True, kw_only=True, eq=False)
class FleetStopResult(FleetMissionResult):
    """The fleet's certified global placement: a ``FleetMissionResult`` with its proven
    ``lower_bound`` on ``L_glob``, the tuples that exist (``n_tuples``), the products
    bounded, the bounds computed and the items its loop explored (``n_iterations``,
    ``bestfirst``); ``solved``: ``L`` of every tuple solved, by its
    candidate indices."""

    lower_bound: float
    n_tuples: int
    n_products: int
    n_bounds: dict
    n_iterations: int
    solved: dict = field(default_factory=dict)
    kind: str = "global"

    JSON_FIELDS: ClassVar[tuple] = (*FleetMissionResult.JSON_FIELDS[:1], "lower_bound", *FleetMissionResult.JSON_FIELDS[1:],
                                    "n_tuples", "n_products", "n_bounds", "n_iterations")


def solve(scenario: Scenario, *, assign: str = "best", assign_settings=None, settings: GlobalSettings | None = None,
          seed: int, callback=None, deadline: Deadline = NEVER) -> FleetStopResult:
    """``L_glob`` of a fleet and its stops by branch and bound over products (module doc).

    ``assign``: a registered assignment method (``best``: certified), called with the one
    ``seed`` at every tuple. Stops at the earlier of ``deadline`` and
    ``settings.termination.time_limit``. Raises ``InfeasibleError`` if the method finds no
    feasible assignment at any tuple it solved."""
    clock = Stopwatch()
    settings = settings or GlobalSettings()
    deadline = search_deadline(scenario, settings, deadline)
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed, deadline=deadline)
    search = _Search(scenario, settings, solve_at, clock, callback, deadline)
    search.start()
    stopped = search.run()
    L, index = search.best
    if not math.isfinite(L):
        raise InfeasibleError(f"no feasible assignment by {assign!r} at any placement of the fleet")
    lower = search.lower_bound()
    _, res, S, _ = search.solved[index]
    status, message = stop_status(res, L, lower, stopped)
    stops, paths = placement(scenario, [t.field for t in search.trees], index)
    return FleetStopResult(
        L=L, lower_bound=lower, S=S, flight_energy=fleet_flight_cost(scenario, [s["slots"] for s in stops]),
        stops=stops, paths=paths, result=res, assign=assign, status=status, message=message,
        n_tuples=math.prod(t.n_candidates for t in search.trees), n_solves=len(search.solved),
        n_products=search.n_products, n_bounds=dict(search.bounder.counts), n_iterations=search.n_iterations, seed=seed,
        solve_time_s=clock.elapsed(), solved={k: v[0] for k, v in search.solved.items()})


def placement(scenario: Scenario, fields: list[FlightField], index: tuple) -> tuple[list, list]:
    """Per UAV its stop (``{"uav", "cell", "position", "slots"}``) at candidate ``index[u]``
    and its grid path there (the start, then the cell centres of ``octile_path``)."""
    grid = scenario.grid
    stops, paths = [], []
    for u, (field_, i) in enumerate(zip(fields, index)):
        q0 = np.asarray(scenario.uav_starts[u], dtype=float)
        if i == START:
            stops.append({"uav": u, "cell": None, "position": q0.tolist(), "slots": 0})
            paths.append(q0[None, :])
            continue
        cell = (i // grid.height, i % grid.height)
        path = np.vstack([q0, grid.centre(octile_path(grid, field_.start_cell, cell))])
        stops.append({"uav": u, "cell": list(cell), "position": path[-1].tolist(), "slots": int(field_.slots[cell])})
        paths.append(path)
    return stops, paths
