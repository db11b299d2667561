"""Replaying a seeded swarm run (PSO, CA) at other UAV positions instead of solving there
(docs/tdo.md, "Replaying CA along a range piece").

A run of ``heuristics.assignment.pso.run`` with a fixed seed is a deterministic program in
which the UAV position enters in two ways only: ``can_offload`` (the repair's forbidden
sites; constant on a range piece of a path) and the gains, through the fitness of the
scored candidates. Everything else (the channel draw, the initial swarm, r1 and r2, the
repair's random choices, the Gamma channel rule) depends on the positions of the
particles alone. The fitness values steer the run through comparisons only:

- personal best: ``F(X_m) < F(pBest_m)`` for every particle and iteration;
- the leader (``pso.leader``): the first particle of least personal best, and whether it
  beats the known best;
- termination (``swarm.Termination``, absolute ``xi``): ``h(k-1) - h(k) < xi`` over the last
  ``patience`` iterations, ``h`` the best objective after each iteration.

Claim. Let a run at q record its scored candidates ``c_1..c_N`` and every comparison
``F(a) - F(b) < theta`` with its outcome. If at q' (same ``can_offload``) every recorded
comparison has the same outcome, the run at q' returns the same decision. Proof by
induction over the iterations: the state (positions, velocities, personal bests, leader,
generator state) after iteration k is the same at q and q' if the outcomes so far are;
the next draws, moves and repairs then produce the same candidates, whose comparisons have
the same outcomes by assumption; the termination tests stop both runs at the same
iteration, and both return the leader's decision.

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

import numpy as np

from formulations.core.model import Decision, Links, Scenario, objective, with_gains
from formulations.core.result import SolveResult
from heuristics.assignment import pso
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


def _argmin_tests(pb: np.ndarray, m: int) -> list[tuple[int, int, float, bool]]:
    """``m = argmin F[pb]`` (first index): ``F[pb_m] < F[pb_l]`` for l < m, not ``F[pb_l] < F[pb_m]`` for l > m."""
    return [(pb[m], pb[l], 0.0, True) if l < m else (pb[l], pb[m], 0.0, False) for l in range(len(pb)) if l != m]


def _termination_tests(hist: list[int], flat: np.ndarray, settings: pso.PsoSettings, stop_reason: str):
    """The tests of ``Termination.converged`` (absolute xi) that kept the run going and stopped it.

    After n iterations (n > patience) the run goes on iff some of the last ``patience``
    drops ``h(i-1) - h(i)`` is ``>= xi``: the recorded drop with the largest margin is the
    test kept; the last iteration stopped on ``converged`` needs every drop ``< xi``.
    """
    term = settings.termination
    tests = []
    n_iter = len(hist)
    for n in range(term.patience + 1, n_iter + 1):
        window = [(hist[i - 1], hist[i]) for i in range(n - term.patience, n)]
        if n == n_iter:
            if stop_reason == "converged":
                tests += [(a, b, term.xi, True) for a, b in window]
            continue
        a, b = max(window, key=lambda ab: flat[ab[0]] - flat[ab[1]])
        tests.append((a, b, term.xi, False))
    return tests


def comparisons(fit: np.ndarray, settings: pso.PsoSettings, stop_reason: str) -> tuple[Comparisons, int]:
    """The comparisons of a PSO run from its fitness matrix ``fit`` (iterations, P), replaying
    ``pso.run``'s bookkeeping on candidate indices, and the flat index of its answer."""
    n_iter, P = fit.shape
    flat = fit.reshape(-1)
    pb = np.arange(P)
    g = int(np.argmin(flat[pb]))
    tests = _argmin_tests(pb, g)
    best = int(pb[g])
    hist = [best]
    for k in range(1, n_iter):
        cand = k * P + np.arange(P)
        pb_new, _, better = pso.personal_best(cand[:, None], flat[cand], pb[:, None], flat[pb])
        tests += list(zip(cand.tolist(), pb.tolist(), [0.0] * P, better.tolist()))
        pb = pb_new[:, 0]
        m, improved = pso.leader(flat[pb], flat[best])
        if improved:
            tests += _argmin_tests(pb, m) + [(pb[m], best, 0.0, True)]
            best = int(pb[m])
        else:
            tests += [(l_pb, best, 0.0, False) for l_pb in pb.tolist() if l_pb != best]
        hist.append(best)
    tests += _termination_tests(hist, flat, settings, stop_reason)
    a, b, thr, out = (np.array(col) for col in zip(*tests)) if tests else (np.zeros(0, int),) * 2 + (np.zeros(0),
                                                                                                    np.zeros(0, bool))
    return Comparisons(a=a.astype(np.int64), b=b.astype(np.int64), threshold=thr.astype(float),
                       outcome=out.astype(bool)), best


def replayable(settings: pso.PsoSettings) -> bool:
    """Runs whose comparisons this module can certify: no time limit (the clock is not a
    function of q) and the absolute ``xi`` of the paper (not ``xi_relative``)."""
    return settings.time_limit is None and settings.termination.xi_relative is None


def traced(solve, scenario: Scenario, q, *, settings: pso.PsoSettings, seed: int,
           memo: DecodeMemo | None = None) -> tuple[SolveResult, Trace | None]:
    """``solve(scenario, at=q, settings=settings, rng=seed, memo=memo)`` (pso.solve or
    ca.solve) and its trace (None when the run cannot be replayed: ``replayable``, or a
    non-finite fitness)."""
    pops, fits = [], []

    def on_scored(decisions, fit):
        pops.append(decisions)
        fits.append(np.asarray(fit, dtype=float).copy())

    res = solve(scenario, at=q, settings=settings, rng=seed, on_scored=on_scored, memo=memo)
    if not replayable(settings) or res.decision is None:
        return res, None
    fit = np.stack(fits)
    if not np.all(np.isfinite(fit)):
        return res, None
    tests, best = comparisons(fit, settings, res.info.get("stop_reason"))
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


class SwarmReplay:
    """The ``replay`` of a slot solver (``formulations.mission.tdo.slot_solver``): the
    seeded solves of one module at every slot, traced, with ``certify`` and
    ``replayed_objectives`` for the stop search (``formulations.mission.search``).

    Its solves share one ``encoding.DecodeMemo`` (per process): runs at the slots of a
    piece start from the same swarm and repeat each other's candidates until their
    comparisons part, and those candidates are decoded once."""

    certify = staticmethod(certify)
    replayed_objectives = staticmethod(replayed_objectives)

    def __init__(self, solve, scenario: Scenario, *, settings: pso.PsoSettings, seed: int):
        self.solve, self.scenario, self.settings, self.seed = solve, scenario, settings, seed
        self.memo = DecodeMemo()

    def __call__(self, q) -> SolveResult:
        """The solve at q (no trace)."""
        return self.solve(self.scenario, at=q, settings=self.settings, rng=self.seed, memo=self.memo)

    def traced(self, q) -> tuple[SolveResult, Trace | None]:
        return traced(self.solve, self.scenario, q, settings=self.settings, seed=self.seed, memo=self.memo)
