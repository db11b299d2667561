"""What the iterative heuristics (PSO, CA, GA) share: the per-iteration record keeping
(history, evaluation count, callback, the stop by ``settings.termination``,
``formulations.core.termination``) and the certified result.

Iterations are counted from 1: iteration 1 scores the initial population, every later
iteration scores one updated swarm or one offspring generation. ``history[k-1]`` is the
best objective known after iteration k (non-increasing), and the callback receives one
``IterationRecord`` per iteration, so ``len(history) == iterations``.
"""

from __future__ import annotations

from formulations.core.feasibility import all_local
from formulations.core.model import Decision, Links, Scenario, evaluate
from formulations.core.result import Callback, IterationRecord, SolveResult, Stopwatch, certified


#: Scoring (decoding, repairing, evaluating) a population of P costs up to about this
#: times P model calls on one decision (measured 1.5-4.5 in CPU time, up to 7 in wall time
#: on a busy machine, 5,000-100,000 MDs, 40 particles): the safety factor of ``too_slow``.
POPULATION_COST = 8.0


class RunLog:
    """History, evaluation count and callback of one run; ``record`` once per iteration.
    ``settings``: the method's (its ``termination``)."""

    def __init__(self, settings, callback: Callback | None):
        self.termination = settings.termination
        self.callback = callback
        self.clock = Stopwatch()
        self.history: list[float] = []
        self.n_evaluations = 0
        self.stop_reason: str | None = None
        self._last_record_s = 0.0

    def too_slow(self, scenario: Scenario, link: Links, population: int) -> Decision | None:
        """Under a time limit, before the first population is scored: time one model call
        on the all-local decision (``feasibility.all_local``); if ``population`` such
        calls would end past the limit, time it once more (a call the machine preempted is
        not what a call costs) and, if the faster of the two still predicts the end past
        the limit, that decision (the run is cut before it starts: ``result`` gives status
        ``time_limit``), else None. Without a limit: None, nothing is evaluated (the run's
        draws are the same with and without a limit)."""
        if self.termination.time_limit is None:
            return None
        fallback = all_local(scenario)
        call_s = self._timed_evaluation(scenario, fallback, link)
        if not self._fits(call_s, population):
            call_s = min(call_s, self._timed_evaluation(scenario, fallback, link))
        if self._fits(call_s, population):
            return None
        self.stop_reason = "time_limit"
        self.n_evaluations = 1
        return fallback

    def _timed_evaluation(self, scenario: Scenario, decision: Decision, link: Links) -> float:
        """Seconds of one model call on ``decision``; the clock's last record is its end."""
        before = self.clock.elapsed()
        evaluate(scenario, decision, link=link)
        self._last_record_s = self.clock.elapsed()
        return self._last_record_s - before

    def _fits(self, call_s: float, population: int) -> bool:
        """Whether ``population`` calls of ``call_s`` each (times the safety factor) end
        within the time limit from now."""
        return self._last_record_s + POPULATION_COST * population * call_s < self.termination.time_limit

    def record(self, best_objective: float, n_new_evaluations: int) -> bool:
        """Log one iteration; True when the run must stop."""
        self.history.append(float(best_objective))
        self.n_evaluations += int(n_new_evaluations)
        elapsed = self.clock.elapsed()
        if self.callback is not None:
            self.callback(IterationRecord(iteration=len(self.history), best_objective=self.history[-1],
                                          n_evaluations=self.n_evaluations, elapsed_s=elapsed))
        last, self._last_record_s = elapsed - self._last_record_s, elapsed
        self.stop_reason = self.termination.reason(self.history, elapsed, last)
        return self.stop_reason is not None

    def result(self, method: str, scenario: Scenario, link: Links, decision: Decision, seed, info: dict) -> SolveResult:
        """The run's answer (its own copy: the population it came from may be shared, as a
        ``DecodeMemo``'s is), its objective re-evaluated by the model (``certified``); status
        ``time_limit`` when the time limit stopped the run, ``feasible`` when it ended otherwise."""
        objective, feasible = certified(scenario, decision, link)
        status = ("time_limit" if self.stop_reason == "time_limit" else "feasible") if feasible else "error"
        return SolveResult(
            method=method, status=status, objective=objective,
            decision=decision.copy(), iterations=len(self.history), history=tuple(self.history),
            solve_time_s=self.clock.elapsed(), seed=seed, n_evaluations=self.n_evaluations,
            at=link.at, info={"stop_reason": self.stop_reason, **info},
        )
