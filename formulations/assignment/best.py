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
5. While the certified gap exceeds ``target_gap``: single-task site changes (for a fleet
   also two tasks of one MD exchanging their UAVs), tried in order of their Lagrangian
   regret, each polished by the NLP; improvements are accepted.

``lower_bound = max(relax bound, exact MILP bound)``; ``info`` carries the relaxation's bound
and its multipliers (``relax_lam``, ``relax_mu``: valid prices for the weak-duality bound at
nearby positions, ``formulations.mission.global_stop``); status ``optimal`` when the certified
gap is at most both ``optimality_gap`` and ``OPTIMALITY_TOLERANCE``
(``formulations.core.result``), ``feasible`` otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from itertools import combinations

import numpy as np

from formulations.assignment import nlp, percell
from formulations.assignment.exact import (OPTIMALITY_GAP, ExactSettings, milp_cuts, milp_limit, polished_incumbent,
                                           relax_within, solve_milp)
from formulations.core.model import MD, Decision, Scenario, fleet_site_index, fleet_sites, links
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
    return replace(decision, site=decision.fractions)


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

    def consider(site, start=None, report=None, uav=None):
        if report is None:
            polish = Stopwatch()
            report = nlp.polish_report(scenario, site, link, start, rng=gen, extra_starts=0, deadline=deadline, uav=uav)
            best["polish_s"] = polish.elapsed()
        best["evaluations"] += 1
        if report.feasible and report.objective < best["objective"]:
            best.update(objective=report.objective, decision=report.decision)
        history.append(best["objective"])
        if callback is not None:
            callback(IterationRecord(iteration=len(history), best_objective=best["objective"],
                                     n_evaluations=best["evaluations"], elapsed_s=clock.elapsed()))
        return report.feasible and report.objective <= best["objective"]

    site, uav = fleet_sites(rel.bound.site)
    rounded = repair(scenario, link, Decision.stack(nlp.start_points(scenario, site, link, gen, 0, uav)[:1]), gen)
    consider(rounded.site[0], uav=rounded.uav[0])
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
                           solve_time_s=clock.elapsed(), seed=seed, at=link.at, info=info)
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
        n_evaluations=best["evaluations"], at=link.at, info=info,
    )


def _room_for(seconds: float, deadline: Deadline) -> bool:
    """Whether work expected to take ``seconds`` (as long as the last polish) ends before ``deadline``."""
    left = deadline.remaining()
    return left is None or seconds < left


def _local_search(scenario, link, rel, settings, gap, incumbent, consider, room) -> None:
    """Moves in order of Lagrangian regret, while the gap is too wide and ``room()`` says
    another polish fits the time limit: a single task to another of its ``2U + 1`` sites
    (``fleet_sites``), or, for a fleet, two offloaded tasks of one MD that swap their UAVs
    (``_uav_swaps``: the MD's one power is shared between two UAVs, which the per-task prices
    cannot see)."""
    pt = rel.per_task
    off, _ = percell.offload_price(pt, rel.bound.lam)
    priced = percell.site_options(pt, off, percell.pair_compute_min(scenario, pt, rel.bound.mu))
    priced = np.where(allowed_sites(scenario, link), priced, np.inf)
    moves = 0
    while gap() > settings.target_gap and moves < settings.max_moves:
        site = fleet_site_index(incumbent().site, incumbent().uav)
        regret = priced - priced[np.arange(len(site)), site][:, None]
        regret[np.arange(len(site)), site] = np.inf
        swaps, swap_regret = _uav_swaps(scenario, incumbent(), priced, site)
        order = np.argsort(np.concatenate([regret.reshape(-1), swap_regret]))
        improved = False
        for flat in order[: settings.max_moves - moves]:
            if not room():
                break
            trial = site.copy()
            if flat < regret.size:
                i, k = np.unravel_index(flat, regret.shape)
                if not np.isfinite(regret[i, k]):
                    break
                trial[i] = k
            else:
                if not np.isfinite(swap_regret[flat - regret.size]):
                    break
                i, k = swaps[flat - regret.size]
                trial[[i, k]] = _swapped(incumbent(), i, k)
            moves += 1
            trial_site, trial_uav = fleet_sites(trial)
            if consider(trial_site, incumbent(), uav=trial_uav) and not np.array_equal(
                    fleet_site_index(incumbent().site, incumbent().uav), site):
                improved = True
                break
        if not improved:
            return


def _uav_swaps(scenario, decision, priced, site) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i, k) of offloaded tasks of one MD served by different UAVs (none for
    one UAV), and the Lagrangian regret of exchanging their UAVs (sites kept)."""
    offloaded = np.flatnonzero(decision.site != MD)
    pairs = [(i, k) for j in np.unique(scenario.task_md[offloaded])
             for i, k in combinations(offloaded[scenario.task_md[offloaded] == j], 2) if decision.uav[i] != decision.uav[k]]
    pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    if not len(pairs):
        return pairs, np.zeros(0)
    i, k = pairs.T
    moved = fleet_site_index(decision.site[pairs], decision.uav[pairs][:, ::-1])
    regret = (priced[i, moved[:, 0]] - priced[i, site[i]]) + (priced[k, moved[:, 1]] - priced[k, site[k]])
    return pairs, regret


def _swapped(decision, i, k) -> np.ndarray:
    """The ``2U + 1`` sites of tasks i and k with their UAVs exchanged."""
    return fleet_site_index(decision.site[[i, k]], decision.uav[[k, i]])
