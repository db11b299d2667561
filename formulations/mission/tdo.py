"""TDO: the paper's Algorithm 3 (travel distance optimisation), with an exact fast search.

The mission (docs/model.md section 7): the UAV flies a planned polyline at ``v_max``; slot t
puts it at ``q(t)``, the point at arc length ``t v_max L`` (t = 0, 1, ..., T_end; the last
slot is the path's end, ``T_end = ceil(length / (v_max L))``, and a partial last slot is
charged as a full one). Stopping at slot t and serving the batch from ``q(t)`` costs

    L(t) = S_h(q(t)) + eps t E_u,      E_u = 0.5 M L v_max^2   (paper, docs/model.md section 7),

where ``S_h(q)`` is the objective of assignment method h at q (``S*`` for an exact
method). ``t* = argmin_t L(t)``, the FIRST index among ties. Methods without TDO stop at
``T_end``. Algorithm 3 evaluates h at every slot (``scan``; thousands of solves on a
5 km path at 1 m per slot). ``search`` returns the same ``t*`` and ``L(t*)`` for any
assignment method that is a deterministic function of q (every slot is solved with the
same seed), with far fewer solves.

Interval bound
--------------
For an interval of slots I = [t1, t2] let ``g+_j = max_{t in I} g_j(q(t))`` and
``can+_j = OR_{t in I} can_offload_j(q(t))``, from ``model.links`` at every slot (exact,
including the blocked/NLoS link models). Every delay and energy of docs/model.md section 4 is
non-increasing in the gain (rates grow with it) and allowing more offloading only enlarges
the feasible set, so the optimum with these optimistic links ``B(I)`` satisfies
``B(I) <= S*(q(t))`` for every t in I, and any lower bound on it too. Two bounds:

- ``cheap`` (no solver): per task the minimum over allowed sites of the site cost with the
  budgets and the per-MD sharing dropped and every continuous variable at its most
  favourable value: channels at ``C_max``; delay at the largest powers, energy at the
  smallest (delay falls and energy rises with p, p^U); f_j and f^U on ``n_levels`` boxes
  ``[f_k, f_k+1]`` where cost >= delay(f_k+1) + eps energy(f_k) (delay falls, energy rises
  with f). All costs come from ``model.site_costs``.
- ``dual``: the weak-duality value of ``formulations.assignment.percell.lagrangian`` (budgets priced
  by multipliers lam, mu >= 0; valid for any of them) at the optimistic links, the larger
  of its values at (0, 0) and at the multipliers of the relaxation of the whole path.
- ``relax``: the certified bound of ``formulations.assignment.relax.relaxation`` at the optimistic
  links (one convex solve per interval).

All carry a relative safety margin against float rounding. The search bounds each new
interval with the first kind of ``TdoSettings.bounds`` and moves to the next kind only for
intervals the weaker one cannot discard; a child interval inherits its parent's bound (a
bound valid on I is valid on every sub-interval).

Why nothing better is skipped (proof)
-------------------------------------
Order slots by the key ``(L(t), t)``; the brute-force answer ``t*`` is the lexicographic
minimum of this key. For t in I = [t1, t2], ``S_h(q(t)) >= S*(q(t)) >= B(I) >= b(I)``
(h returns a feasible decision, certified by the model, so its objective is at least the
optimum; an infeasible answer counts as +inf) and ``eps t E_u >= eps t1 E_u``; floating
point addition and multiplication are monotone, so ``ell(I) = b(I) + eps t1 E_u <= L(t)``
holds for the computed numbers too. Let ``(L_inc, t_inc)`` be the smallest key among the
slots solved so far (the incumbent). I is discarded only if ``ell(I) > L_inc`` or
(``ell(I) >= L_inc`` and ``t1 > t_inc``); either way every t in I has key
``(L(t), t) > (L_inc, t_inc)``. The incumbent key only decreases, so each discarded slot's
key exceeds the final incumbent's, while every slot not discarded is solved. Hence the
final incumbent is the lexicographic minimum over all slots: the same ``t*`` and the
same ``L(t*)`` (the same float: both come from ``stop_cost`` on the same deterministic
solve). Ties are handled by the index condition: an interval whose bound only equals the
incumbent is kept unless all its slots come after ``t_inc``, and the best-first queue is
ordered by ``(ell, t1)`` so earlier slots are explored first on equal bounds.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from formulations.core.model import Decision, Links, Scenario, links, site_costs
from formulations.core.errors import InfeasibleError, InputError
from formulations.core.result import ANSWER_STATUSES, SolveResult, certified, make_rng

#: Relative safety margin subtracted from the cheap bound (float rounding of ~n sums).
SAFETY = 1e-9
SEARCHES = ("bound", "scan")
#: Most slots a mission may have (``T_end``); each slot holds K links.
MAX_SLOTS = 1_000_000
BOUNDS = ("cheap", "dual", "relax")


@dataclass(frozen=True, kw_only=True)
class TdoSettings:
    """``search``: ``bound`` (exact branch and bound, ours) or ``scan`` (every slot, the
    paper's Algorithm 3); ``bounds``: which interval bounds the search uses, in order;
    ``n_levels``: frequency boxes of the cheap bound, ``n_dual_levels`` channel levels of
    the dual bound; ``tdo=False`` stops at the path's end."""

    tdo: bool = True
    search: str = "bound"
    bounds: tuple[str, ...] = ("cheap", "dual")
    n_levels: int = 64
    n_dual_levels: int = 100

    def __post_init__(self):
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {SEARCHES}, got {self.search!r}")
        if not self.bounds or any(b not in BOUNDS for b in self.bounds):
            raise ValueError(f"bounds must be a non-empty tuple of {BOUNDS}, got {self.bounds!r}")


@dataclass(frozen=True, kw_only=True)
class TdoRecord:
    """What a callback sees after every assignment solve of the stop search."""

    n_solves: int
    t: int
    L: float
    best_t: int
    best_L: float
    T_end: int
    elapsed_s: float


@dataclass(frozen=True, kw_only=True, eq=False)
class StopResult:
    """The stop point: ``t_stop``, ``L = S + flight_energy`` at it, and the search's work."""

    t_stop: int
    L: float
    S: float
    flight_energy: float
    stop: np.ndarray
    result: SolveResult
    T_end: int
    n_solves: int
    n_bounds: dict
    solved: dict = field(default_factory=dict)
    elapsed_s: float = 0.0


# ---------------------------------------------------------------------------------------
# Slots and costs (docs/model.md sections 6-7)
# ---------------------------------------------------------------------------------------


def slot_positions(path, v_max: float, L: float) -> np.ndarray:
    """``q(t)`` for t = 0..T_end: the point at arc length ``min(t v_max L, length)`` of the
    polyline ``path`` (n, 2); ``T_end = ceil(length / (v_max L))`` (0 for a single point)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    legs = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], legs > 0])
    pts = pts[keep]
    arc = np.concatenate([[0.0], np.cumsum(legs[legs > 0])])
    step = v_max * L
    slots = arc[-1] / step * (1 - 1e-12) if arc[-1] > 0 else 0.0
    if slots > MAX_SLOTS:
        raise InputError(f"mission: the {arc[-1]:.6g} m path takes {slots:.3g} slots of v_max L = {step:.3g} m, "
                         f"more than the maximum {MAX_SLOTS}; raise v_max or L")
    T_end = int(math.ceil(slots))
    s = np.minimum(np.arange(T_end + 1) * step, arc[-1])
    if len(pts) == 1:
        return np.repeat(pts, T_end + 1, axis=0)
    out = np.stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])], axis=1)
    out[-1] = pts[-1]
    return out


def movement_energy(scenario: Scenario) -> float:
    """Energy of one flying slot: ``E_u = 0.5 M L v_max^2`` (paper, docs/model.md section 7)."""
    p = scenario.params
    return 0.5 * p.M * p.L * p.v_max**2


def flight_energy(scenario: Scenario, t: int) -> float:
    """Weighted movement energy of t flying slots, ``eps t E_u``."""
    return scenario.params.eps * t * movement_energy(scenario)


def stop_cost(scenario: Scenario, S: float, t: int) -> float:
    """``L(t) = S + eps t E_u`` (the one expression both searches use)."""
    return S + flight_energy(scenario, t)


# ---------------------------------------------------------------------------------------
# Optimistic links and interval bounds
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SlotLinks:
    """``model.links`` at every slot: gain (T+1, K) and can_offload (T+1, K)."""

    q: np.ndarray
    gain: np.ndarray
    can: np.ndarray
    distance: np.ndarray

    @classmethod
    def of(cls, scenario: Scenario, slots: np.ndarray) -> "SlotLinks":
        ls = [links(scenario, q) for q in slots]
        return cls(q=slots, gain=np.array([l.gain for l in ls]).reshape(len(slots), scenario.K),
                   can=np.array([l.can_offload for l in ls]).reshape(len(slots), scenario.K),
                   distance=np.array([l.distance for l in ls]).reshape(len(slots), scenario.K))

    def optimistic(self, t1: int, t2: int) -> Links:
        """Links no worse than at any slot of [t1, t2]: max gain, offloading if ever allowed."""
        sl = slice(t1, t2 + 1)
        return Links(q=self.q[t1], distance=self.distance[sl].min(axis=0), gain=self.gain[sl].max(axis=0),
                     can_offload=self.can[sl].any(axis=0), los=np.ones(self.gain.shape[1], dtype=bool))


def cheap_bound(scenario: Scenario, link: Links, n_levels: int = 64) -> float:
    """Lower bound on S* at ``link`` without a solver (module doc, ``cheap``).

    Per task: ``min_site min_k [D(hi_k) + eps E(lo_k)]`` with decisions ``hi_k`` (C_max, p and
    p^U at their maxima, frequencies f_{k+1}) and ``lo_k`` (C_max, powers at their minima,
    frequencies f_k); sites the links forbid are excluded; summed over tasks.
    """
    p = scenario.params
    n, K = scenario.n_tasks, scenario.K
    if n == 0:
        return 0.0
    f_md = np.linspace(p.f_md_min, p.f_md_max, n_levels + 1)
    f_uav = np.linspace(p.f_uav_min, p.f_uav_max, n_levels + 1)

    def decision(k, power):
        m = len(k)
        return Decision(
            site=np.zeros((m, n), dtype=np.int64), channels=np.full((m, n), p.C_max),
            p_md=np.full((m, K), p.p_md_max if power == "max" else p.p_md_min),
            f_md=np.repeat(f_md[k][:, None], K, axis=1),
            p_uav=np.full((m, n), p.p_uav_max if power == "max" else p.p_uav_min),
            f_uav=np.repeat(f_uav[k][:, None], n, axis=1),
        )

    hi = site_costs(scenario, decision(np.arange(1, n_levels + 1), "max"), link)
    lo = site_costs(scenario, decision(np.arange(n_levels), "min"), link)
    per = np.min(hi.delay + p.eps * lo.energy, axis=0)  # (n, 3)
    can = link.can_offload[scenario.task_md]
    per[~can, 1:] = np.inf
    best = np.min(per, axis=1)
    total = float(np.sum(best))
    return total - SAFETY * abs(total)


class Bounder:
    """Interval bounds on S* (module doc) by kind, counted: ``cheap``; ``dual``: the weak-duality
    value ``formulations.assignment.percell.lagrangian`` at the optimistic links (``n_dual_levels``
    channel levels), the larger of its values at multipliers (0, 0) and at the multipliers of
    the relaxation of the whole path (one convex solve, computed on first use; skipped when
    the budgets' price there is negligible, below 1e-6 of the bound); ``relax``:
    ``formulations.assignment.relax.relaxation`` at the optimistic links."""

    def __init__(self, scenario: Scenario, slot_links: SlotLinks, settings: "TdoSettings"):
        self.scenario, self.slot_links, self.settings = scenario, slot_links, settings
        self.counts = {k: 0 for k in settings.bounds}
        self._multipliers = None

    def __call__(self, kind: str, t1: int, t2: int) -> float:
        self.counts[kind] += 1
        link = self.slot_links.optimistic(t1, t2)
        if kind == "cheap":
            return cheap_bound(self.scenario, link, self.settings.n_levels)
        if kind == "relax":
            return self._relaxation(link).bound.value
        from formulations.assignment import percell

        pt = percell.per_task(self.scenario, link, self.settings.n_dual_levels)
        return max(percell.lagrangian(self.scenario, pt, lam, mu).value for lam, mu in self.multipliers())

    def multipliers(self) -> list[tuple[float, float]]:
        if self._multipliers is None:
            sl = self.slot_links
            root = self._relaxation(sl.optimistic(0, len(sl.q) - 1)).bound
            p = self.scenario.params
            priced = root.lam * p.N_c + root.mu * p.F_U > 1e-6 * abs(root.value)
            self._multipliers = [(0.0, 0.0)] + ([(root.lam, root.mu)] if priced else [])
        return self._multipliers

    def _relaxation(self, link: Links):
        from formulations.assignment import relax

        return relax.relaxation(self.scenario, link)


# ---------------------------------------------------------------------------------------
# The searches
# ---------------------------------------------------------------------------------------


def certified_objective(scenario: Scenario, res: SolveResult, q) -> float:
    """The objective of a method's answer at q, re-evaluated by the model (+inf if it has
    none or its decision is infeasible); a result without a decision is taken as given."""
    if res.objective is None or res.status not in ANSWER_STATUSES:
        return math.inf
    if res.decision is None:
        return float(res.objective)
    objective, feasible = certified(scenario, res.decision, links(scenario, q))
    return objective if feasible else math.inf


class _Solver:
    """Solves slots through ``solve_at(q)`` once each, tracking the incumbent key (L, t)."""

    def __init__(self, scenario, slots, solve_at, callback):
        self.scenario, self.slots, self.solve_at, self.callback = scenario, slots, solve_at, callback
        self.solved: dict[int, tuple[float, SolveResult, float]] = {}
        self.best = (math.inf, math.inf)
        self.clock = time.perf_counter()

    def solve(self, t: int) -> float:
        if t not in self.solved:
            res = self.solve_at(self.slots[t])
            S = certified_objective(self.scenario, res, self.slots[t])
            Lt = stop_cost(self.scenario, float(S), t)
            self.solved[t] = (Lt, res, S)
            self.best = min(self.best, (Lt, t))
            if self.callback is not None:
                self.callback(TdoRecord(n_solves=len(self.solved), t=t, L=Lt, best_t=int(self.best[1]) if self.best[1] < math.inf else -1,
                                        best_L=self.best[0], T_end=len(self.slots) - 1, elapsed_s=time.perf_counter() - self.clock))
        return self.solved[t][0]

    def result(self, n_bounds: dict) -> StopResult:
        Lt, t = self.best
        if not math.isfinite(Lt):
            raise InfeasibleError("no feasible assignment at any slot of the path")
        t = int(t)
        Lt, res, S = self.solved[t]
        return StopResult(t_stop=t, L=Lt, S=S,
                          flight_energy=flight_energy(self.scenario, t), stop=self.slots[t], result=res,
                          T_end=len(self.slots) - 1, n_solves=len(self.solved), n_bounds=n_bounds,
                          solved={k: v[0] for k, v in self.solved.items()}, elapsed_s=time.perf_counter() - self.clock)


def scan(scenario: Scenario, slots: np.ndarray, solve_at: Callable, *, callback=None) -> StopResult:
    """The paper's Algorithm 3: solve every slot, ``t* = argmin L(t)`` (first index on ties)."""
    s = _Solver(scenario, slots, solve_at, callback)
    for t in range(len(slots)):
        s.solve(t)
    return s.result({})


def end_only(scenario: Scenario, slots: np.ndarray, solve_at: Callable, *, callback=None) -> StopResult:
    """Methods without TDO: stop at the path's end, ``t = T_end``."""
    s = _Solver(scenario, slots, solve_at, callback)
    s.solve(len(slots) - 1)
    return s.result({})


def search(scenario: Scenario, slots: np.ndarray, solve_at: Callable, *, settings: TdoSettings | None = None,
           callback=None) -> StopResult:
    """Best-first branch and bound over slot intervals (module doc: the bound and the proof).

    Queue entries ``(ell, t1, t2, level)``: ``ell`` the interval's bound on L, ``level`` the
    index in ``settings.bounds`` of the strongest bound computed for it so far. A popped
    entry is discarded by the rule of the proof, tightened with the next bound kind if one
    is left, solved if it is a single slot, and otherwise split in halves that inherit its
    bound on S.
    """
    settings = settings or TdoSettings()
    s = _Solver(scenario, slots, solve_at, callback)
    T = len(slots) - 1
    bound = Bounder(scenario, SlotLinks.of(scenario, slots), settings)

    def bounded(t1, t2, level, inherited):
        return max(inherited, bound(settings.bounds[level], t1, t2))

    def discard(ell, t1):
        L_inc, t_inc = s.best
        return ell > L_inc or (ell >= L_inc and t1 > t_inc)

    b0 = bounded(0, T, 0, -math.inf)
    heap = [(stop_cost(scenario, b0, 0), 0, T, 0, b0)]
    while heap:
        ell, t1, t2, level, b = heapq.heappop(heap)
        if discard(ell, t1):
            if ell > s.best[0]:
                break  # every remaining entry has a bound >= ell
            continue
        if level + 1 < len(settings.bounds):
            b = bounded(t1, t2, level + 1, b)
            heapq.heappush(heap, (stop_cost(scenario, b, t1), t1, t2, level + 1, b))
            continue
        if t1 == t2:
            s.solve(t1)
            continue
        mid = (t1 + t2) // 2
        for a, z in ((t1, mid), (mid + 1, t2)):
            bz = bounded(a, z, 0, b)
            heapq.heappush(heap, (stop_cost(scenario, bz, a), a, z, 0, bz))
    return s.result(bound.counts)


# ---------------------------------------------------------------------------------------
# The mission entry point
# ---------------------------------------------------------------------------------------


def slot_solver(module, scenario: Scenario, *, settings=None, seed: int) -> Callable:
    """``q -> module.solve(scenario, at=q, settings=settings, rng=seed)``: the same seed at every
    slot, so a seeded heuristic is a deterministic function of q (what ``search`` needs)."""

    def solve_at(q):
        return module.solve(scenario, at=q, settings=settings, rng=seed)

    return solve_at


def solve(scenario: Scenario, path=None, *, assign=None, assign_settings=None, settings: TdoSettings | None = None,
          rng=None, callback=None) -> StopResult:
    """The mission's stop point on ``path`` (default: the straight segment from the UAV
    start to the target MD) with assignment module ``assign`` (default ``heuristics.assignment.ca``).

    ``rng`` gives the one seed used at every slot (drawn once from ``make_rng`` when not an
    int). With ``settings.tdo`` False only the path's end is solved (methods without TDO).
    """
    from formulations.core.scenario import target_md

    if assign is None:
        from heuristics.assignment import ca as assign
    settings = settings or TdoSettings()
    gen, seed = make_rng(rng)
    if seed is None:
        seed = int(gen.integers(2**63 - 1))
    if path is None:
        path = np.stack([scenario.uav_start, scenario.mds[target_md(scenario)]])
    slots = slot_positions(path, scenario.params.v_max, scenario.params.L)
    solve_at = slot_solver(assign, scenario, settings=assign_settings, seed=seed)
    if not settings.tdo:
        return end_only(scenario, slots, solve_at, callback=callback)
    if settings.search == "scan":
        return scan(scenario, slots, solve_at, callback=callback)
    return search(scenario, slots, solve_at, settings=settings, callback=callback)
