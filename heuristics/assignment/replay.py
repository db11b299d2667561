"""Replaying a seeded run at other UAV positions instead of solving there (docs/tdo.md,
"Replaying CA along a range piece" and "Declaring replay").

What a method must provide (the ``replay`` capability of ``formulations.registry``): a
``solve(scenario, *, at, settings, rng, on_scored, memo)`` that reports every population it
scores, ``on_scored(decisions, fitness)``, and a ``comparisons(fit, settings, stop_reason)``
that lists, from the fitness matrix of one run (scored populations x candidates), every
comparison ``F[a] - F[b] < threshold`` through which the fitness steered the run, with its
outcome, and the flat index of the returned candidate (None when the run is not a
deterministic function of those outcomes, e.g. under a time limit). Its module's
``replayer(scenario, *, settings, seed, callback=None)`` returns a ``TracedReplay`` over the
two (``callback``: passed to every solve). PSO and
CA (``heuristics.assignment.pso.comparisons``) are the built-in ones.

A run with a fixed seed is a deterministic program in which the UAV position enters in two
ways only: ``can_offload`` (the repair's forbidden sites; constant on a range piece of a
path) and the gains, through the fitness of the scored candidates. Everything else (for
PSO: the channel draw, the initial swarm, r1 and r2, the repair's random choices, the Gamma
channel rule) depends on the positions of the particles alone, and the fitness values steer
the run through the recorded comparisons only (for PSO: personal bests, the leader, the
termination test).

Claim. Let a run at q record its scored candidates ``c_1..c_N`` and every comparison
``F(a) - F(b) < theta`` with its outcome. If at q' (same ``can_offload``) every recorded
comparison has the same outcome, the run at q' returns the same decision. Proof by
induction over the iterations: the state (for PSO: positions, velocities, personal bests,
leader, generator state) after iteration k is the same at q and q' if the outcomes so far
are; the next draws, moves and repairs then produce the same candidates, whose comparisons
have the same outcomes by assumption; the termination tests stop both runs at the same
iteration, and both return the same candidate's decision.

Certificate over slots. ``certify`` decides the recorded comparisons at every slot of an
interval of one piece from the model's costs, with a relative margin ``MARGIN`` for the
float rounding of the run's own arithmetic:

1. every task's cost is non-increasing in its MD's gain (docs/model.md section 4: the
   rates grow with the gain, the MD rows do not use it), so ``F(c)`` at any slot lies
   between its values at the per-MD largest and smallest gains of the interval; a
   comparison whose two ranges do not overlap is decided for every slot at once;
2. the undecided ones are bisected (narrower intervals, tighter ranges) and, once the
   work is small, evaluated at every slot's own gains.

Comparisons of a candidate with itself and of two candidates that offload nothing
(their costs do not involve a gain, so the run computes the same floats at every slot)
are decided without evaluation. A comparison seen to go the other way, or too close to
decide, leaves its slots uncertified: those are solved or replayed from another run.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable

import numpy as np

from formulations.core.model import Decision, Links, Scenario, objective, with_gains
from formulations.core.result import SolveResult
from heuristics.assignment.encoding import DecodeMemo, offloaded_mask

#: Relative margin by which a certified comparison must hold (float rounding of the run's
#: sums is about 1e-15 of S; batched and single evaluations differ by ulps).
MARGIN = 1e-9

#: Candidate-slots evaluated one by one before an interval is bisected instead.
EXACT_BUDGET = 4096


@dataclass(frozen=True, eq=False)
class Comparisons:
    """Recorded tests ``F[a] - F[b] < threshold`` (flat candidate indices) and their outcomes."""

    a: np.ndarray
    b: np.ndarray
    threshold: np.ndarray
    outcome: np.ndarray

    def __len__(self) -> int:
        return len(self.a)

    def take(self, index) -> "Comparisons":
        return Comparisons(a=self.a[index], b=self.b[index], threshold=self.threshold[index], outcome=self.outcome[index])

    @classmethod
    def of(cls, a, b, threshold, outcome) -> "Comparisons":
        """Tests from index arrays ``a``, ``b`` and ``threshold``, ``outcome`` (broadcast to them)."""
        a, b = np.asarray(a, dtype=np.int64).reshape(-1), np.asarray(b, dtype=np.int64).reshape(-1)
        threshold, outcome = np.asarray(threshold, dtype=float), np.asarray(outcome, dtype=bool)
        return cls(a=a, b=b, threshold=np.full(a.shape, threshold) if threshold.ndim == 0 else threshold.reshape(-1),
                   outcome=np.full(a.shape, outcome) if outcome.ndim == 0 else outcome.reshape(-1))

    @classmethod
    def concat(cls, parts) -> "Comparisons":
        """The tests of ``parts``, in order."""
        return cls(**{f.name: np.concatenate([getattr(c, f.name) for c in parts]) for f in fields(cls)})


@dataclass(frozen=True, eq=False)
class Trace:
    """One recorded run: its result, every scored candidate (iteration-major, N = iterations
    x particles), their fitness at the run's position, the comparisons, and the flat index
    of the returned decision."""

    result: SolveResult
    population: Decision
    fitness: np.ndarray
    comparisons: Comparisons
    best: int

    @property
    def decision(self) -> Decision:
        return self.population[self.best]


#: ``comparisons(fit, settings, stop_reason) -> (Comparisons, best) | None`` (module doc).
RecordComparisons = Callable[[np.ndarray, object, str], "tuple[Comparisons, int] | None"]


def argmin_tests(pb: np.ndarray, m: int) -> Comparisons:
    """``m = argmin F[pb]`` (first index) as tests: ``F[pb_m] < F[pb_l]`` for l < m, not
    ``F[pb_l] < F[pb_m]`` for l > m (in the order of l)."""
    pb = np.asarray(pb, dtype=np.int64)
    l = np.delete(np.arange(len(pb)), m)
    before = l < m
    return Comparisons.of(np.where(before, pb[m], pb[l]), np.where(before, pb[l], pb[m]), 0.0, before)


def as_comparisons(tests: list[tuple[int, int, float, bool]]) -> Comparisons:
    """A list of tests ``(a, b, threshold, outcome)`` as ``Comparisons``."""
    if not tests:
        return Comparisons.of([], [], [], [])
    a, b, thr, out = (np.array(col) for col in zip(*tests))
    return Comparisons.of(a, b, thr, out)


def traced(solve, scenario: Scenario, q, *, settings, seed: int, comparisons: RecordComparisons,
           memo: DecodeMemo | None = None, callback=None) -> tuple[SolveResult, Trace | None]:
    """``solve(scenario, at=q, settings=settings, rng=seed, callback=, on_scored=, memo=memo)`` and its
    trace, the comparisons from ``comparisons(fit, settings, stop_reason)`` (None when the
    run cannot be replayed, as a non-finite fitness or an answer without a decision)."""
    pops, fits = [], []

    def on_scored(decisions, fit):
        pops.append(decisions)
        fits.append(np.asarray(fit, dtype=float).copy())

    res = solve(scenario, at=q, settings=settings, rng=seed, callback=callback, on_scored=on_scored, memo=memo)
    if res.decision is None or not fits:
        return res, None
    fit = np.stack(fits)
    if not np.all(np.isfinite(fit)):
        return res, None
    recorded = comparisons(fit, settings, res.info.get("stop_reason"))
    if recorded is None:
        return res, None
    tests, best = recorded
    population = Decision(**{f.name: np.concatenate([getattr(d, f.name) for d in pops]) for f in fields(Decision)})
    return res, Trace(result=res, population=population, fitness=fit.reshape(-1), comparisons=tests, best=best)


def _gain_free(trace: Trace) -> np.ndarray:
    """(N,): candidates that offload nothing, whose cost does not involve a gain."""
    return ~np.any(offloaded_mask(trace.population.site), axis=-1)


def _decided(tests: Comparisons, fa_hi, fb_lo, fa_lo, fb_hi, margin) -> tuple[np.ndarray, np.ndarray]:
    """Which tests hold (``decided``) and which fail (``broken``) for every F in the ranges
    ``[fa_lo, fa_hi]`` and ``[fb_lo, fb_hi]``; arrays broadcast over leading (slot) axes."""
    d_max, d_min = fa_hi - fb_lo, fa_lo - fb_hi
    lo_ok, hi_ok = d_max < tests.threshold - margin, d_min >= tests.threshold + margin
    return np.where(tests.outcome, lo_ok, hi_ok), np.where(tests.outcome, hi_ok, lo_ok)


def certify(trace: Trace, scenario: Scenario, link: Links, gains: np.ndarray, *, center: int | None = None,
            exact_budget: int = EXACT_BUDGET) -> np.ndarray:
    """(T,) bool: the slots (gains (T, K), all with ``link.can_offload``) around ``center``
    (default the middle) where the run recorded in ``trace`` is certified to repeat (module
    doc: the claim and the certificate). The certified slots are the run of slots through
    ``center`` up to the first slot on either side where a comparison goes the other way or
    is too close to decide; the slots beyond it are not examined (reported False)."""
    gains = np.asarray(gains, dtype=float)
    T = len(gains)
    center = T // 2 if center is None else int(center)
    tests = trace.comparisons
    free = _gain_free(trace)
    fixed = (tests.a == tests.b) | (free[tests.a] & free[tests.b])
    tests = tests.take(~fixed)
    margin = MARGIN * (np.abs(trace.fitness[tests.a]) + np.abs(trace.fitness[tests.b]) + np.abs(tests.threshold))
    ok = np.ones(T, dtype=bool)
    frontier = [-1, T]  # the nearest failed slot left of the centre and right of it

    def values(cands, g):
        """F of candidates ``cands`` at gains g (..., K) -> (..., len(cands)); recorded for gain-free ones."""
        out = np.broadcast_to(trace.fitness[cands], g.shape[:-1] + (len(cands),)).copy()
        live = ~free[cands]
        if np.any(live):
            out[..., live] = objective(scenario, trace.population[cands[live]], with_gains(link, g[..., None, :]))
        return out

    def fail(slot: int):
        side = 0 if slot < center else 1
        frontier[side] = max(frontier[side], slot) if side == 0 else min(frontier[side], slot)

    def check(lo: int, hi: int, idx: np.ndarray):
        lo, hi = max(lo, frontier[0] + 1), min(hi, frontier[1])
        if lo >= hi or len(idx) == 0:
            return
        sub = tests.take(idx)
        cands, inv = np.unique(np.concatenate([sub.a, sub.b]), return_inverse=True)
        ia, ib = inv[:len(idx)], inv[len(idx):]
        if (hi - lo) * len(cands) <= exact_budget or hi - lo <= 2:
            f = values(cands, gains[lo:hi])  # (slots, cands)
            good, _ = _decided(sub, f[:, ia], f[:, ib], f[:, ia], f[:, ib], margin[idx])
            for slot in (lo + np.flatnonzero(~np.all(good, axis=-1))).tolist():
                fail(slot)
            return
        window = gains[lo:hi]
        f_up, f_dn = values(cands, np.stack([window.min(axis=0), window.max(axis=0)]))  # smallest gains: largest costs
        good, broken = _decided(sub, f_up[ia], f_dn[ib], f_dn[ia], f_up[ib], margin[idx])
        if np.any(broken) and not lo <= center < hi:  # a test goes the other way at every slot of the block
            fail(lo if lo > center else hi - 1)
            return
        rest = idx[~good]
        mid = (lo + hi) // 2
        for a, z in sorted([(lo, mid), (mid, hi)], key=lambda h: 0 if h[0] <= center < h[1] else abs(h[0] - center)):
            check(a, z, rest)

    check(0, T, np.arange(len(tests)))
    ok[:frontier[0] + 1] = False
    ok[frontier[1]:] = False
    return ok


def replayed_objectives(trace: Trace, scenario: Scenario, link: Links, gains: np.ndarray) -> np.ndarray:
    """The objective of the trace's answer at T slots (gains (T, K)), one batched model call;
    within a few ulps of the single-decision ``certified`` value at each slot."""
    d = trace.population[np.array([trace.best])]
    return objective(scenario, d, with_gains(link, np.asarray(gains, dtype=float)[:, None, :]))[:, 0]


class TracedReplay:
    """The replay of one method at fixed ``seed`` (module doc): what the stop search
    (``formulations.mission.search``) calls, through ``formulations.mission.tdo.SlotSolver``.
    ``solve`` and ``comparisons`` are the method's (module doc, what a method provides);
    ``callback`` goes to every solve (the mission's deadline, ``formulations.core.deadline``).

    Its solves share one ``encoding.DecodeMemo`` (per process): runs at the slots of a
    piece start from the same swarm and repeat each other's candidates until their
    comparisons part, and those candidates are decoded once."""

    certify = staticmethod(certify)
    replayed_objectives = staticmethod(replayed_objectives)

    def __init__(self, solve, scenario: Scenario, *, settings, seed: int, comparisons: RecordComparisons,
                 callback=None):
        self.solve, self.scenario, self.settings, self.seed = solve, scenario, settings, seed
        self.comparisons, self.callback = comparisons, callback
        self.memo = DecodeMemo()

    def __call__(self, q) -> SolveResult:
        """The solve at q (no trace)."""
        return self.solve(self.scenario, at=q, settings=self.settings, rng=self.seed, callback=self.callback,
                          memo=self.memo)

    def traced(self, q) -> tuple[SolveResult, Trace | None]:
        return traced(self.solve, self.scenario, q, settings=self.settings, seed=self.seed,
                      comparisons=self.comparisons, memo=self.memo, callback=self.callback)
