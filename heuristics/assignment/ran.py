"""RAN: the paper's random baseline (docs/model.md section 8).

Sites uniform among those the links allow; channels, powers and frequencies uniform within
their bounds; then repaired into both budgets (``formulations.core.feasibility.repair``), so the
decision is feasible and the pipeline runs end to end.
"""

from __future__ import annotations

from dataclasses import dataclass

from formulations.core.model import Scenario, links
from formulations.core.result import IterationRecord, SolveResult, Stopwatch, certified, make_rng
from formulations.core.feasibility import random_decisions


@dataclass(frozen=True, kw_only=True)
class RanSettings:
    """RAN has no tuning; the settings object exists so every method has the same shape."""


def solve(scenario: Scenario, *, at=None, settings: RanSettings | None = None, rng=None, callback=None) -> SolveResult:
    """One random feasible decision at UAV position ``at`` (default: the UAV start)."""
    clock = Stopwatch()
    gen, seed = make_rng(rng)
    link = links(scenario, at)
    decision = random_decisions(scenario, link, gen, 1)[0]
    objective, feasible = certified(scenario, decision, link)
    if callback is not None:
        callback(IterationRecord(iteration=1, best_objective=objective, n_evaluations=1, elapsed_s=clock.elapsed()))
    return SolveResult(
        method="ran", status="feasible" if feasible else "error", objective=objective,
        decision=decision, iterations=1, history=(objective,), solve_time_s=clock.elapsed(),
        seed=seed, n_evaluations=1, at=link.at,
    )
