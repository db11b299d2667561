"""A toy assignment method for tests/test_registry_toy.py: everything runs locally.

It is what docs/architecture.md's "add an assignment method" asks for, nothing more: one
module with a settings dataclass and ``solve``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from formulations.core.model import MD, Decision, links
from formulations.core.ranges import Range
from formulations.core.result import SolveResult, Stopwatch, certified, make_rng
from formulations.core.settings import Settings, setting


@dataclass(frozen=True, kw_only=True)
class ToySettings(Settings):
    """``frequency``: the CPU frequency of every MD (Hz), clipped into its bounds."""

    frequency: float = setting(1.0e9, Range(lo=1e3, hi=1e13))


def solve(scenario, *, at=None, settings: ToySettings | None = None, rng=None, callback=None) -> SolveResult:
    """Every task on its MD at ``settings.frequency``; status ``feasible`` (all-local always is)."""
    clock = Stopwatch()
    settings = settings or ToySettings()
    _, seed = make_rng(rng)
    link = links(scenario, at)
    p, n, K = scenario.params, scenario.n_tasks, scenario.K
    f = float(np.clip(settings.frequency, p.f_md_min, p.f_md_max))
    decision = Decision(site=np.full(n, MD), channels=np.zeros(n), p_md=np.zeros(K), f_md=np.full(K, f),
                        p_uav=np.zeros(n), f_uav=np.zeros(n))
    objective, feasible = certified(scenario, decision, link)
    return SolveResult(method="toy", status="feasible" if feasible else "error", objective=objective,
                       decision=decision, iterations=1, history=(objective,), solve_time_s=clock.elapsed(),
                       seed=seed, n_evaluations=1, at=tuple(link.q.tolist()))
