"""The stop searches of the mission (docs/model.md section 7, docs/tdo.md): the paper's
every-slot scan (Algorithm 3), the end-only stop of methods without TDO, and the exact
staircase branch and bound ``search``.

Stopping at slot t costs ``L(t) = S_h(q(t)) + eps t E_u`` (``formulations.core.flight``),
``S_h(q)`` the objective of assignment method h at q, re-evaluated by the model
(``certified_objective``). ``t* = argmin_t L(t)``, the FIRST index among ties. Every slot is
solved with the same seed, so a seeded heuristic is a deterministic function of q and the
scan's answer is well defined; each slot is solved at most once.

The staircase search
--------------------
The first intervals are the pieces of ``SlotLinks.pieces``: the slots where an MD enters or
leaves range (or gains or loses line of sight) cut ``0..T_end`` into intervals on which only
the rates change. Each piece is bounded (``formulations.mission.bounds``: the optimistic
links of the piece, bounds tightened in the order of ``TdoSettings.bounds``); the two
endpoints are solved first (every result reports ``L(0)`` and ``L(T_end)``), then the pieces
are explored best-first by ``(ell, t1)``, ``ell(I) = b(I) + eps t1 E_u``. A popped interval
is discarded if ``ell > L_inc``, or ``ell >= L_inc`` and ``t1 > t_inc`` (``(L_inc, t_inc)``
the smallest key ``(L(t), t)`` solved so far); otherwise it is tightened with the next bound
kind if one is left, solved if it is one slot, or split in halves, which inherit its bound.

Why nothing better is skipped (proof)
-------------------------------------
Order slots by the key ``(L(t), t)``; the scan's answer ``t*`` is the lexicographic minimum
of this key. For t in I = [t1, t2], ``S_h(q(t)) >= S*(q(t)) >= B(I) >= b(I)`` (h returns a
feasible decision, certified by the model, so its objective is at least the optimum; an
infeasible answer counts as +inf; ``B(I)`` the optimum at the optimistic links of I) and
``eps t E_u >= eps t1 E_u`` (``E_u >= 0``); floating point addition and multiplication are
monotone, so ``ell(I) = b(I) + eps t1 E_u <= L(t)`` holds for the computed numbers too. I is
discarded only if ``ell(I) > L_inc`` or (``ell(I) >= L_inc`` and ``t1 > t_inc``); either way
every t in I has key ``(L(t), t) > (L_inc, t_inc)``. The incumbent key only decreases, so
each discarded slot's key exceeds the final incumbent's, while every slot not discarded is
solved. The pieces partition ``0..T_end`` and each split partitions its interval, so every
slot is either solved or in a discarded interval. Hence the final incumbent is the
lexicographic minimum over all slots: the same ``t*`` and the same ``L(t*)`` (the same
float: both come from ``stop_cost`` on the same deterministic solve). Ties are handled by
the index condition, and the queue is ordered by ``(ell, t1)`` so earlier slots are
explored first on equal bounds. Nothing in the proof uses how the intervals were formed:
the pieces only make the bounds tight (within a piece ``can_offload`` is constant, so the
optimistic links differ from the true ones in the gains alone).

Replay
------
For a method with a replay (PSO, CA: ``heuristics.assignment.replay``, docs/tdo.md) a popped
interval of at least 2 slots that no bound discards is not split: its midpoint r is solved
with a trace, and at every slot t where the trace is certified to repeat, the method's
answer is r's decision X, so ``L(t) = stop_cost(certified(X, links(q(t))), t)``, the float
the scan computes at t (the same function of the same decision). Such a slot is discarded
if its batched value lowered by ``REPLAY_MARGIN`` (relative; batched and single
evaluations differ by ulps) exceeds ``L_inc`` (then ``L(t) > L_inc``), and evaluated
exactly otherwise; the uncertified slots go back on the queue as maximal runs with the
interval's bound. The run is certified over a *span* around the interval: the unresolved
slots on either side with the midpoint's ``can_offload`` (``SlotLinks.offload_runs``), since
the replay needs a constant ``can_offload`` only, not constant links: under ``nlos`` a
line-of-sight change cuts a piece (its gain jumps) but a run often goes the same way across
it. Certified slots of the span outside the interval are resolved like those inside; a
queued interval whose slots were resolved so is trimmed to its unresolved runs when popped
(they keep its bound). Every slot is still solved, replayed exactly or discarded with a key
above the incumbent, so the proof above holds unchanged.
"""

from __future__ import annotations

import heapq
import math
import time
from collections import deque
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Callable, ClassVar

import numpy as np

from formulations.core import flight
from formulations.core.errors import InfeasibleError
from formulations.core.jobs import JOBS_PER_CORE, max_jobs
from formulations.core.model import Scenario, links
from formulations.core.result import ANSWER_STATUSES, Result, SolveResult, certified
from formulations.core.ranges import Range, is_int
from formulations.core.settings import Rule, Settings, setting
from formulations.mission.bounds import Bounder, bounds_setting, levels_setting
from formulations.core.deadline import NEVER, Deadline, Expired
from formulations.mission.slots import SlotLinks, count_pieces

SEARCHES = ("bound", "scan")


@dataclass(frozen=True, kw_only=True)
class TdoSettings(Settings):
    """The stop search's settings (the mission's stop kind ``search``,
    ``formulations.mission.run``): ``search``: ``bound`` (exact staircase branch and bound,
    ours) or ``scan`` (every slot, the paper's Algorithm 3); ``bounds``: which interval
    bounds the search uses, in order; ``n_levels``: frequency boxes of the cheap bound,
    ``n_dual_levels`` channel levels of the dual bound; ``replay``: replay the runs of a
    method that declares it (docs/tdo.md); ``jobs``: worker processes (at most
    ``formulations.core.jobs.max_jobs()``). The search stops at the mission's deadline."""

    search: str = setting("bound", Range(choices=SEARCHES))
    bounds: tuple[str, ...] = bounds_setting(("cheap", "dual"))
    n_levels: int = levels_setting(64, 1)
    n_dual_levels: int = levels_setting(100, 2)
    replay: bool = setting(True)
    jobs: int = setting(1, rules=(Rule(f"an integer in [1, {JOBS_PER_CORE} per usable core]",
                                       lambda s: is_int(s.jobs) and 1 <= s.jobs <= max_jobs(),
                                       detail=lambda: f"{max_jobs()} on this machine"),))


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
class StopResult(Result):
    """The stop point: ``t_stop``, ``L = S + flight_energy`` at it, ``L(0)`` and ``L(T_end)``
    (``L_start``, ``L_end``; every search solves both endpoints) and the search's work.

    ``status`` (the result protocol, ``formulations.core.result.Result``): the assignment
    status at the stop, ``time_limit`` when the time limit cut the search (``finished``
    False); ``message`` says which."""

    status: str = ""
    t_stop: int
    L: float
    S: float
    flight_energy: float
    stop: np.ndarray
    result: SolveResult
    T_end: int
    L_start: float
    L_end: float
    n_solves: int
    n_bounds: dict
    n_pieces: int | None = 1
    solved: dict = field(default_factory=dict)
    elapsed_s: float = 0.0
    n_replayed: int = 0
    finished: bool = True

    JSON_FIELDS: ClassVar[tuple] = (
        "L", "t_stop", "stop", ("S_at_stop", "S"), "flight_energy", "T_end", "stop_fraction", "L_start", "L_end",
        ("n_assignment_solves", "n_solves"), "n_bounds", "n_pieces", "n_replayed", "status", "message",
        "assign_status", ("search_time_s", "elapsed_s"))

    def __post_init__(self):
        if not self.status:
            object.__setattr__(self, "status", self.result.status if self.finished else "time_limit")
        if not self.message:
            object.__setattr__(self, "message", self.result.message if self.finished else
                               "the time limit cut the stop search: the best slot solved by then")
        super().__post_init__()

    @property
    def assign_status(self) -> str:
        """The assignment method's own status at the stop."""
        return self.result.status

    @property
    def stop_fraction(self) -> float:
        """``t* / T_end``; 0 when ``T_end = 0`` (a path of zero length: the UAV stays at its
        start, which is also the end, so it does not fly)."""
        return self.t_stop / self.T_end if self.T_end else 0.0


def stop_cost(scenario: Scenario, S: float, t: int) -> float:
    """``L(t) = S + eps t E_u`` (``formulations.core.flight.mission_cost``)."""
    return flight.mission_cost(scenario.params, S, t)


def certified_objective(scenario: Scenario, res: SolveResult, q) -> float:
    """The objective of a method's answer at q, re-evaluated by the model (+inf if it has
    none or its decision is infeasible); a result without a decision is taken as given."""
    if res.objective is None or res.status not in ANSWER_STATUSES:
        return math.inf
    if res.decision is None:
        return float(res.objective)
    objective, feasible = certified(scenario, res.decision, links(scenario, q))
    return objective if feasible else math.inf


class _SlotWork:
    """One unit of a search's work, picklable for worker processes: solve the slot ``r``
    of an interval ``[t1, t2]`` (its midpoint) and, for a replayable method, certify that
    run over the span ``[s1, s2]`` around it (default the interval itself; all slots of a
    span share ``can_offload``, module doc "Replay") with the batched objective of its
    answer at the certified slots. ``(t1, t2[, s1, s2]) -> (r, result, ok, S)``, ``ok`` and
    ``S`` over the span; None for a single slot or a run that cannot be replayed."""

    def __init__(self, scenario, slots, solve_at, replay, gains):
        self.scenario, self.slots, self.solve_at, self.replay, self.gains = scenario, slots, solve_at, replay, gains

    def __call__(self, job: tuple[int, ...]):
        t1, t2 = job[:2]
        s1, s2 = job[2:] if len(job) == 4 else (t1, t2)
        r = (t1 + t2) // 2
        if self.replay is None:
            return r, self.solve_at(self.slots[r]), None, None
        if t1 == t2:  # a single slot needs no trace
            return r, self.replay(self.slots[r]), None, None
        res, trace = self.replay.traced(self.slots[r])
        if trace is None:
            return r, res, None, None
        gains = self.gains[s1:s2 + 1]
        link = links(self.scenario, self.slots[r])
        ok = self.replay.certify(trace, self.scenario, link, gains, center=r - s1)
        S = np.full(len(ok), math.nan)
        if np.any(ok):
            S[ok] = self.replay.replayed_objectives(trace, self.scenario, link, gains[ok])
        return r, res, ok, S


_WORK: _SlotWork | None = None


def _init_worker(work: _SlotWork):
    global _WORK
    _WORK = work


def _run_in_worker(job):
    return _WORK(job)


class _Solver:
    """Solves slots once each through a ``_SlotWork``, tracking the incumbent key (L, t).

    With a ``replay`` (module doc, "Replay"), an interval's midpoint is solved with a trace
    and ``integrate`` resolves the slots where that trace is certified to repeat, each
    evaluated one after a look at ``deadline``.
    """

    def __init__(self, scenario, slots, solve_at, callback, slot_links: SlotLinks | None = None, *, replay=True,
                 deadline: Deadline = NEVER):
        self.scenario, self.slots, self.callback, self.deadline = scenario, slots, callback, deadline
        self.replay = getattr(solve_at, "replay", None) if replay and slot_links is not None else None
        self.work = _SlotWork(scenario, slots, solve_at, self.replay, slot_links.gain if self.replay is not None else None)
        self.solved: dict[int, tuple[float, SolveResult, float]] = {}
        self.replayed: dict[int, tuple[float, float]] = {}
        self.resolved = np.zeros(len(slots), dtype=bool)  # solved, replayed or discarded
        self.best = (math.inf, math.inf)
        self.clock = time.perf_counter()

    @property
    def T_end(self) -> int:
        return len(self.slots) - 1

    def _record(self, t: int, Lt: float):
        self.best = min(self.best, (Lt, t))
        if self.callback is not None:
            self.callback(TdoRecord(n_solves=len(self.solved), t=t, L=Lt,
                                    best_t=int(self.best[1]) if self.best[1] < math.inf else -1,
                                    best_L=self.best[0], T_end=self.T_end, elapsed_s=time.perf_counter() - self.clock))

    def solve(self, t: int, *, fresh: bool = False) -> float:
        """L(t), solving slot t if it was not; ``fresh``: by ``solve_at`` itself, without the
        replay's shared state (the confirmation of a replayed stop)."""
        if t not in self.solved:
            self.integrate(t, t, (t, self.work.solve_at(self.slots[t]), None, None) if fresh else self.work((t, t)))
        return self.solved[t][0]

    def integrate(self, t1: int, t2: int, out) -> list[tuple[int, int]] | None:
        """Take in a ``_SlotWork`` result whose certificate covers ``[t1, t2]`` (its span): the
        solved midpoint and, with a certificate, the replayed slots; returns the maximal runs
        of slots of the span left unresolved (None when there is no certificate).

        At a certified slot the method's answer is the midpoint's decision X, so
        ``L(t) = stop_cost(certified(X, links(q(t))), t)``: the same floats the scan computes.
        Such a slot is discarded where its batched L, lowered by ``REPLAY_MARGIN``, exceeds
        the incumbent; the others are evaluated one by one (``certified``) in increasing
        order of it.
        """
        r, res, ok, S_batch = out
        if r not in self.solved:
            S = certified_objective(self.scenario, res, self.slots[r])
            Lt = stop_cost(self.scenario, float(S), r)
            self.solved[r] = (Lt, res, S)
            self.resolved[r] = True
            self._record(r, Lt)
        if ok is None:
            return None
        ts = np.arange(t1, t2 + 1)
        known = self.resolved[t1:t2 + 1].copy()  # solved, replayed or in a discarded interval
        fresh = ok & ~known
        self.resolved[ts[fresh]] = True
        low = np.array([stop_cost(self.scenario, S_b, t) for t, S_b in zip(ts[fresh].tolist(), S_batch[fresh].tolist())])
        low -= REPLAY_MARGIN * np.abs(low)
        for k in np.lexsort((ts[fresh], low)).tolist():
            t = int(ts[fresh][k])
            if low[k] > self.best[0]:
                self.replayed[t] = (float(low[k]), math.nan)
                continue
            self.deadline.tick()
            S = certified_objective(self.scenario, res, self.slots[t])  # res.decision is X
            Lt = stop_cost(self.scenario, S, t)
            self.replayed[t] = (Lt, S)
            self._record(t, Lt)
        return _runs(ts[~ok & ~known])

    def unresolved_runs(self, t1: int, t2: int) -> list[tuple[int, int]]:
        """Maximal runs of the slots of ``[t1, t2]`` neither solved, replayed nor discarded."""
        return _runs(t1 + np.flatnonzero(~self.resolved[t1:t2 + 1]))

    def span(self, t1: int, t2: int, offload_run: np.ndarray) -> tuple[int, int]:
        """``[s1, s2] ⊇ [t1, t2]``: extended on both sides over the unresolved slots whose
        ``offload_run`` (the index of the run of constant ``can_offload`` a slot lies in) is
        that of the interval's midpoint, where a run traced at the midpoint may be certified."""
        run = offload_run[(t1 + t2) // 2]
        open_ = ~self.resolved & (offload_run == run)
        s1, s2 = t1, t2
        while s1 > 0 and open_[s1 - 1]:
            s1 -= 1
        while s2 < self.T_end and open_[s2 + 1]:
            s2 += 1
        return s1, s2

    def result(self, n_bounds: dict, *, stop: int | None = None, n_pieces: int | None = 1,
               finished: bool = True) -> StopResult:
        """The incumbent (or slot ``stop``) as a ``StopResult``; solves both endpoints.

        A replayed stop is solved at the end, and its solve must give the replayed L. A search
        cut by its deadline (``finished`` False) solves nothing more, except slot ``stop``
        (or slot 0) by ``solve_at.last`` when nothing was solved: the best answer so far."""
        if not finished:
            return self._cut(n_bounds, stop=stop, n_pieces=n_pieces)
        L_start, L_end = self.solve(0), self.solve(self.T_end)
        Lt, t = self.best if stop is None else (self.solved[stop][0], stop)
        if not math.isfinite(Lt):
            raise InfeasibleError("no feasible assignment at any slot of the path")
        t = int(t)
        if t not in self.solved:
            self.solve(t, fresh=True)
            if self.solved[t][0] != Lt:
                raise RuntimeError(f"tdo: the replay of slot {t} gave L = {Lt!r}, its solve {self.solved[t][0]!r}")
        Lt, res, S = self.solved[t]
        return StopResult(t_stop=t, L=Lt, S=S, flight_energy=flight.flight_energy(self.scenario.params, t),
                          stop=self.slots[t], result=res, T_end=self.T_end, L_start=L_start, L_end=L_end,
                          n_solves=len(self.solved), n_bounds=n_bounds, n_pieces=n_pieces,
                          solved={k: v[0] for k, v in self.solved.items()}, elapsed_s=time.perf_counter() - self.clock,
                          n_replayed=len(self.replayed))

    def _cut(self, n_bounds: dict, *, stop: int | None, n_pieces: int | None) -> StopResult:
        """``result`` of a search its deadline cut: the best slot solved (not replayed)."""
        want = 0 if stop is None else stop
        if (stop is not None and stop not in self.solved) or not self.solved:
            self.integrate(want, want, (want, self.work.solve_at.last(self.slots[want]), None, None))
        if stop is None:
            Lt, t = min((v[0], k) for k, v in self.solved.items())
        else:
            Lt, t = self.solved[stop][0], stop
        if not math.isfinite(Lt):
            raise InfeasibleError("no feasible assignment at any slot solved within the time limit")
        _, res, S = self.solved[t]
        ends = [self.solved[k][0] if k in self.solved else math.nan for k in (0, self.T_end)]
        return StopResult(t_stop=t, L=Lt, S=S, flight_energy=flight.flight_energy(self.scenario.params, t),
                          stop=self.slots[t], result=res, T_end=self.T_end, L_start=ends[0], L_end=ends[1],
                          n_solves=len(self.solved), n_bounds=n_bounds, n_pieces=n_pieces,
                          solved={k: v[0] for k, v in self.solved.items()}, elapsed_s=time.perf_counter() - self.clock,
                          n_replayed=len(self.replayed), finished=False)


#: Relative amount by which a batched replayed L is lowered before it may discard a slot.
REPLAY_MARGIN = 1e-9


def _runs(ts: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of consecutive integers in the sorted ``ts``, as ``(first, last)``."""
    if len(ts) == 0:
        return []
    cut = np.flatnonzero(np.diff(ts) > 1)
    starts = np.concatenate([[0], cut + 1])
    ends = np.concatenate([cut, [len(ts) - 1]])
    return [(int(ts[a]), int(ts[b])) for a, b in zip(starts, ends)]


def scan(scenario: Scenario, slots: np.ndarray, solve_at: Callable, *, callback=None,
         deadline: Deadline = NEVER) -> StopResult:
    """The paper's Algorithm 3: solve every slot, ``t* = argmin L(t)`` (first index on ties).
    Cut by ``deadline`` (``solve_at`` raising ``Expired``): the best slot solved."""
    s = _Solver(scenario, slots, solve_at, callback)
    n_pieces = None
    try:
        n_pieces = count_pieces(scenario, slots, deadline=deadline)
        for t in range(len(slots)):
            if deadline.expired():
                raise Expired
            s.solve(t)
    except Expired:
        return s.result({}, n_pieces=n_pieces, finished=False)
    return s.result({}, n_pieces=n_pieces)


def end_only(scenario: Scenario, slots: np.ndarray, solve_at: Callable, *, callback=None,
             deadline: Deadline = NEVER) -> StopResult:
    """Methods without TDO: stop at the path's end, ``t = T_end`` (``L(0)`` is solved too);
    ``n_pieces`` None (no search looks at the pieces)."""
    s = _Solver(scenario, slots, solve_at, callback)
    try:
        s.solve(s.T_end)
        if deadline.expired():
            raise Expired
        return s.result({}, stop=s.T_end, n_pieces=None)
    except Expired:
        return s.result({}, stop=s.T_end, n_pieces=None, finished=False)


def search(scenario: Scenario, slots: np.ndarray, solve_at: Callable, *, settings: TdoSettings | None = None,
           callback=None, slot_links: SlotLinks | None = None, deadline: Deadline = NEVER) -> StopResult:
    """The staircase branch and bound (module doc: the intervals, the bound, the proof).

    Queue entries ``(ell, t1, t2, level, b)``: ``ell`` the interval's bound on L, ``level`` the
    index in ``settings.bounds`` of the strongest bound computed for it so far, ``b`` its
    bound on S. Slot solves (one per popped interval, module doc "Replay") run in
    ``settings.jobs`` processes (``solve_at`` must then be picklable, as ``tdo.SlotSolver``
    is), up to ``jobs`` at a time: the next interval is popped as soon as the oldest
    running solve is taken in, and solves are taken in in the order they were started, so
    the intervals chosen, and with them a run's answer and work, do not depend on the
    timing of its workers. Slot 0 is solved in this process before the workers start.
    Past ``deadline`` (checked before each interval is taken; a running solve raises
    ``Expired``) it returns the best slot solved, ``finished`` False.
    """
    settings = settings or TdoSettings()
    try:
        slot_links = slot_links or SlotLinks.of(scenario, slots, deadline=deadline)
    except Expired:  # cut before the pieces were known: the best answer is slot 0's
        return _Solver(scenario, slots, solve_at, callback).result({}, n_pieces=None, finished=False)
    s = _Solver(scenario, slots, solve_at, callback, slot_links, replay=settings.replay, deadline=deadline)
    bound = Bounder(scenario, slot_links, kinds=settings.bounds, n_levels=settings.n_levels,
                    n_dual_levels=settings.n_dual_levels, deadline=deadline)
    kinds = settings.bounds

    def entry(t1, t2, level, inherited):
        b = max(inherited, bound(kinds[level], t1, t2))
        return (stop_cost(scenario, b, t1), t1, t2, level, b)

    def discard(ell, t1):
        L_inc, t_inc = s.best
        return ell > L_inc or (ell >= L_inc and t1 > t_inc)

    pieces = slot_links.pieces()
    try:
        s.solve(0)  # in this process, before the workers fork: they inherit what it loaded (compiled kernels)
    except Expired:
        return s.result(bound.counts, n_pieces=len(pieces), finished=False)
    pool = None
    if settings.jobs > 1:
        pool = ProcessPoolExecutor(settings.jobs, initializer=_init_worker, initargs=(s.work,))
    dispatch = (lambda job: pool.submit(_run_in_worker, job)) if pool else s.work
    try:
        pending = deque([(s.T_end, s.T_end, (s.T_end, s.T_end), -math.inf, dispatch((s.T_end, s.T_end)))])
        offload_run = slot_links.offload_runs()
        heap = [entry(t1, t2, 0, -math.inf) for t1, t2 in pieces]
        heapq.heapify(heap)
        while heap or pending:
            if deadline.expired():
                raise Expired
            if heap and len(pending) < settings.jobs:
                ell, t1, t2, level, b = heapq.heappop(heap)
                if discard(ell, t1):
                    s.resolved[t1:t2 + 1] = True
                    if ell > s.best[0]:
                        heap = []  # every remaining entry has a bound >= ell
                    continue
                runs = s.unresolved_runs(t1, t2)
                if runs != [(t1, t2)]:  # slots replayed from a run of a neighbouring interval
                    for a, z in runs:
                        heapq.heappush(heap, (stop_cost(scenario, b, a), a, z, level, b))
                    continue
                if level + 1 < len(kinds):
                    heapq.heappush(heap, entry(t1, t2, level + 1, b))
                elif t1 == t2 and any(job[:2] == (t1, t2) for job in pending):
                    continue  # the end slot, still running
                elif t1 == t2 or s.replay is not None:
                    job = (t1, t2) if t1 == t2 else (t1, t2, *s.span(t1, t2, offload_run))
                    pending.append((t1, t2, job[-2:], b, dispatch(job)))
                else:
                    mid = (t1 + t2) // 2
                    for a, z in ((t1, mid), (mid + 1, t2)):
                        heapq.heappush(heap, entry(a, z, 0, b))
                continue
            t1, t2, (s1, s2), b, out = pending.popleft()
            left = s.integrate(s1, s2, out.result() if pool else out)
            if left is None and t1 < t2:  # no certificate: split as without a replay
                mid = (t1 + t2) // 2
                left = [(t1, mid), (mid + 1, t2)]
            for a, z in left or ():
                a, z = max(a, t1), min(z, t2)  # the span's other slots are still queued in their own intervals
                if a <= z:
                    heapq.heappush(heap, entry(a, z, 0, b))
        return s.result(bound.counts, n_pieces=len(pieces))
    except Expired:
        return s.result(bound.counts, n_pieces=len(pieces), finished=False)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
