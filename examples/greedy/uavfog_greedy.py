"""A greedy assignment heuristic written outside uavfog: each task takes its cheapest site.

Every continuous variable is fixed first (the MD's locally optimal frequency
``f = (1 / (2 eps kappa))^(1/3)``, the other speeds and powers at their maximum, the
channels shared evenly); the model prices every task at every site in one call; each task
takes the cheapest site its link allows; ``repair`` fits the result into the budgets.
"""

from dataclasses import dataclass

import numpy as np

from formulations.core.feasibility import allowed_sites, repair
from formulations.core.model import Decision, evaluate, links
from formulations.core.ranges import Range
from formulations.core.result import SolveResult, Stopwatch, certified, make_rng
from formulations.core.settings import Settings, setting
from formulations.registry import MethodSpec


@dataclass(frozen=True, kw_only=True)
class GreedySettings(Settings):
    # channels per task = channel_share * N_c / n, within [C_min, C_max]
    channel_share: float = setting(1.0, Range(lo=0.0, hi=10.0, lo_open=True))


def solve(scenario, *, at=None, settings=None, rng=None, callback=None):
    settings, clock, (gen, seed) = settings or GreedySettings(), Stopwatch(), make_rng(rng)
    p, n, K, link = scenario.params, scenario.n_tasks, scenario.K, links(scenario, at)
    f_md = np.clip((1.0 / (2.0 * p.eps * p.kappa_md)) ** (1 / 3), p.f_md_min, p.f_md_max)
    share = np.clip(settings.channel_share * p.N_c / max(n, 1), p.C_min, p.C_max)
    every_site = Decision(site=np.repeat(np.arange(3)[:, None], n, axis=1), channels=np.full((3, n), share),
                          p_md=np.full((3, K), p.p_md_max), f_md=np.full((3, K), f_md),
                          p_uav=np.full((3, n), p.p_uav_max), f_uav=np.full((3, n), p.f_uav_max))
    cost = np.where(allowed_sites(scenario, link).T, evaluate(scenario, every_site, link=link).cost, np.inf)
    chosen = Decision(site=np.argmin(cost, axis=0)[None], channels=every_site.channels[:1], p_md=every_site.p_md[:1],
                      f_md=every_site.f_md[:1], p_uav=every_site.p_uav[:1], f_uav=every_site.f_uav[:1])
    decision = repair(scenario, link, chosen, gen)[0]
    objective, feasible = certified(scenario, decision, link)
    return SolveResult(method="greedy", status="feasible" if feasible else "error", objective=objective,
                       decision=decision, iterations=1, history=(objective,), solve_time_s=clock.elapsed(),
                       seed=seed, n_evaluations=3, at=tuple(link.q.tolist()))


SPEC = MethodSpec(name="greedy", kind="assignment", module="uavfog_greedy", settings="GreedySettings",
                  summary="each task at its cheapest site, continuous variables fixed (examples/greedy)")
