"""``best``: our solver (relaxation, rounding, exact MILP when small, NLP polish, local search).

1. ``relax``: the certified weak-duality bound and its multipliers ``lam``, ``mu``.
2. Rounding: each task's cheapest site under those prices (``LagrangeBound.site``),
   repaired into the UAV/offload caps.
3. When ``n_tasks <= exact_max_tasks`` (default 1000; a K = 1000 ``paper`` batch has 683
   tasks): the ``exact`` MILP optimum, polished exactly as ``exact`` polishes it
   (``exact.polished_incumbent``), so ``best`` is never worse than ``exact`` with the same
   settings. Above it ``best`` skips the MILP and may end a little above ``exact``.
4. Every candidate site vector is polished by ``nlp.polish_report`` (exact model) and
   re-evaluated; the best feasible one is kept.
5. While the certified gap exceeds ``target_gap``: single-task site changes, tried in order
   of their Lagrangian regret, each polished by the NLP; improvements are accepted.

``lower_bound = max(relax bound, exact MILP bound)``; ``info`` carries the relaxation's bound
and its multipliers (``relax_lam``, ``relax_mu``: valid prices for the weak-duality bound at
nearby positions, ``formulations.mission.global_stop``); status ``optimal`` when the certified
gap is at most both ``optimality_gap`` and ``OPTIMALITY_TOLERANCE``
(``formulations.core.result``), ``feasible`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.assignment import nlp, percell
from formulations.assignment.exact import (OPTIMALITY_GAP, ExactSettings, milp_cuts, milp_limit, polished_incumbent,
                                           relax_within, solve_milp)
from formulations.core.model import Decision, Scenario, links
from formulations.assignment.relax import RelaxSettings, relaxation
from formulations.core.result import (OPTIMALITY_TOLERANCE, IterationRecord, SolveResult, Stopwatch, certified,
                                      certified_status, make_rng, relative_gap)
from formulations.core.deadline import Deadline
from formulations.core.feasibility import allowed_sites, repair
from formulations.core.ranges import Range
from formulations.core.scenario import MAX_TASKS
from formulations.core.settings import Settings, setting
from formulations.core.termination import TIMED, Termination


@dataclass(frozen=True, kw_only=True)
class BestSettings(Settings):
    """Defaults reach a median certified gap far below 1 % on ``paper`` batches.
    ``exact_max_tasks``: the largest batch solved by the MILP (step 3; 0: never);
    ``target_gap``: the local search stops once the certified gap is at most this;
    ``optimality_gap``: status ``optimal`` needs a final certified gap at most this;
    ``max_moves``: the local search's budget of site changes; ``variant``: the shape of
    the returned decision (``integer`` sites or one-hot ``partial`` fractions);
    ``termination.time_limit``: seconds for the whole call."""

    exact_max_tasks: int = setting(1000, Range(lo=0, hi=MAX_TASKS, integer=True))
    termination: Termination = setting(Termination(), uses=TIMED)
    target_gap: float = setting(1e-3, Range(lo=0.0, hi=1.0))
    optimality_gap: float = setting(OPTIMALITY_TOLERANCE, OPTIMALITY_GAP)
    max_moves: int = setting(20, Range(lo=0, hi=100_000, integer=True))
    variant: str = setting("integer", Range(choices=("integer", "partial")))
    relax: RelaxSettings = setting(RelaxSettings())


def as_partial(decision: Decision) -> Decision:
    """The same decision in the ``partial`` variant's shape (one-hot site fractions).

    The partial optimum equals the integer one (docs/formulations.md, section 7), so an
    optimal integer decision is an optimal partial one.
    """
    return Decision(site=decision.fractions, channels=decision.channels, p_md=decision.p_md,
                    f_md=decision.f_md, p_uav=decision.p_uav, f_uav=decision.f_uav)


def solve(scenario: Scenario, *, at=None, settings: BestSettings | None = None, rng=None, callback=None) -> SolveResult:
    """Our best decision at ``at`` with its certified lower bound (see the module doc)."""
    clock = Stopwatch()
    settings = settings or BestSettings()
    gen, seed = make_rng(rng)
    time_limit = settings.termination.time_limit
    deadline = Deadline(time_limit)
    link = links(scenario, at)
    rel = relaxation(scenario, link, relax_within(settings, time_limit), method="best")
    lb = rel.bound.value
    info = {"relax_bound": lb, "relax_status": rel.solver_status, "relax_lam": rel.bound.lam, "relax_mu": rel.bound.mu}
    history = []
    best = {"objective": np.inf, "decision": None, "evaluations": 0, "polish_s": 0.0}

    def consider(site, start=None, report=None):
        if report is None:
            polish = Stopwatch()
            report = nlp.polish_report(scenario, site, link, start, rng=gen, extra_starts=0, deadline=deadline)
            best["polish_s"] = polish.elapsed()
        best["evaluations"] += 1
        if report.feasible and report.objective < best["objective"]:
            best.update(objective=report.objective, decision=report.decision)
        history.append(best["objective"])
        if callback is not None:
            callback(IterationRecord(iteration=len(history), best_objective=best["objective"],
                                     n_evaluations=best["evaluations"], elapsed_s=clock.elapsed()))
        return report.feasible and report.objective <= best["objective"]

    rounded = repair(scenario, link, Decision.stack(nlp.start_points(scenario, rel.bound.site, link, gen, 0)[:1]), gen).site[0]
    consider(rounded)
    timed_out = False
    if scenario.n_tasks <= settings.exact_max_tasks:
        sol = solve_milp(scenario, rel.per_task, milp_cuts(rel), time_limit=milp_limit(deadline),
                         mip_rel_gap=ExactSettings().mip_rel_gap)
        info["milp_status"] = sol.status
        timed_out = sol.status == "time_limit"
        if sol.bound is not None and sol.status != "error":
            lb = max(lb, sol.bound)
        if sol.site is not None:  # exactly exact's candidate, so best is never worse than exact
            consider(sol.site, report=polished_incumbent(scenario, sol, link, deadline))
    _local_search(scenario, link, rel, settings, lambda: relative_gap(best["objective"], lb),
                  lambda: best["decision"], consider, lambda: _room_for(best["polish_s"], deadline))
    decision, objective = best["decision"], best["objective"]
    if decision is None:
        return SolveResult(method="best", status="time_limit" if timed_out else "error", objective=None, lower_bound=lb,
                           solve_time_s=clock.elapsed(), seed=seed, at=tuple(link.q.tolist()), info=info)
    objective, feasible = certified(scenario, decision, link)
    gap = relative_gap(objective, lb)
    info["gap"] = gap
    status, message = certified_status(objective, lb, settings.optimality_gap) if feasible else ("error", "")
    if status == "feasible" and deadline.expired():
        status, message = "time_limit", ""
    if settings.variant == "partial":
        decision = as_partial(decision)
    return SolveResult(
        method="best", status=status, message=message, objective=objective, lower_bound=lb, decision=decision,
        iterations=len(history), history=tuple(history), solve_time_s=clock.elapsed(), seed=seed,
        n_evaluations=best["evaluations"], at=tuple(link.q.tolist()), info=info,
    )


def _room_for(seconds: float, deadline: Deadline) -> bool:
    """Whether work expected to take ``seconds`` (as long as the last polish) ends before ``deadline``."""
    left = deadline.remaining()
    return left is None or seconds < left


def _local_search(scenario, link, rel, settings, gap, incumbent, consider, room) -> None:
    """Single-task site moves in order of Lagrangian regret, while the gap is too wide and
    ``room()`` says another polish fits the time limit."""
    pt = rel.per_task
    off, _ = percell.offload_price(pt, rel.bound.lam)
    uav, _ = percell.uav_compute_min(scenario, rel.bound.mu)
    priced = np.stack([pt.md, off + uav, off + pt.dc], axis=-1)
    priced = np.where(allowed_sites(scenario, link), priced, np.inf)
    moves = 0
    while gap() > settings.target_gap and moves < settings.max_moves:
        site = incumbent().site
        regret = priced - priced[np.arange(len(site)), site][:, None]
        regret[np.arange(len(site)), site] = np.inf
        order = np.argsort(regret, axis=None)
        improved = False
        for flat in order[: settings.max_moves - moves]:
            i, k = np.unravel_index(flat, regret.shape)
            if not np.isfinite(regret[i, k]) or not room():
                break
            moves += 1
            trial = site.copy()
            trial[i] = k
            if consider(trial, incumbent()) and not np.array_equal(incumbent().site, site):
                improved = True
                break
        if not improved:
            return
