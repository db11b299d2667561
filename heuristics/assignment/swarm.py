"""What the iterative heuristics (PSO, CA, GA) share: termination, the per-iteration
record keeping (history, evaluation count, callback) and the certified result.

Iterations are counted from 1: iteration 1 scores the initial population, every later
iteration scores one updated swarm or one offspring generation. ``history[k-1]`` is the
best objective known after iteration k (non-increasing), and the callback receives one
``IterationRecord`` per iteration, so ``len(history) == iterations``.
"""

from __future__ import annotations

from dataclasses import dataclass

from formulations.core.deadline import check_time_limit
from formulations.core.errors import InputError
from formulations.core.feasibility import all_local
from formulations.core.model import Decision, Links, Scenario, evaluate
from formulations.core.result import Callback, IterationRecord, SolveResult, Stopwatch, certified


#: Scoring (decoding, repairing, evaluating) a population of P costs up to about this
#: times P model calls on one decision (measured 1.5-4.5 in CPU time, up to 7 in wall time
#: on a busy machine, 5,000-100,000 MDs, 40 particles): the safety factor of ``too_slow``.
POPULATION_COST = 8.0


@dataclass(frozen=True, kw_only=True)
class Termination:
    """When a run stops (pymoo style: a separate object, inspected after every iteration).

    The paper (Algorithm 1, Table III) stops "when the difference between results in two
    consecutive iterations is smaller than a threshold xi = 0.01"; its pseudo-code
    ``do ... while |gBest(n+1) - gBest(n)| < xi`` states the inverted condition. We
    implement the prose: after iteration n >= patience + 1, stop when each of the last
    ``patience`` improvements ``gBest(k-1) - gBest(k)`` (k = n - patience + 1 .. n) is below
    ``xi`` (absolute, in the units of S). ``patience = 1`` is the literal reading. The
    budgets are the method's own settings: every run also stops after its settings'
    ``max_iterations`` iterations or once their ``time_limit`` seconds have passed
    (``Progress``).

    ``xi_relative`` (ours, off by default): the threshold becomes ``xi_relative * |gBest(k-1)|``
    instead of ``xi``, so the stop does not depend on the size of S (a batch of 1000 MDs has
    an S about 20 times that of the paper's 50).
    """

    xi: float = 0.01
    patience: int = 5
    xi_relative: float | None = None

    def __post_init__(self):
        if self.patience < 1 or self.xi < 0 or (self.xi_relative or 0) < 0:
            raise InputError("Termination needs patience >= 1, xi >= 0, xi_relative >= 0")

    def threshold(self, previous: float) -> float:
        """The improvement below which an iteration counts as stalled: ``xi``, or ``xi_relative * |previous|``."""
        return self.xi if self.xi_relative is None else self.xi_relative * abs(previous)

    def converged(self, history) -> bool:
        """True when the last ``patience`` improvements in ``history`` are all below the threshold."""
        n = len(history)
        return n > self.patience and all(
            history[k - 1] - history[k] < self.threshold(history[k - 1]) for k in range(n - self.patience, n)
        )


def stop_reason(settings, history, elapsed_s: float, next_iteration_s: float = 0.0) -> str | None:
    """Why a run with ``settings`` (``termination``, ``max_iterations``, ``time_limit``)
    stops after the iterations in ``history``, or None to go on. The time limit stops
    the run when the next iteration, expected to take ``next_iteration_s`` (as long as the
    last one), would end past it, so a run ends within its limit."""
    if settings.termination.converged(history):
        return "converged"
    if len(history) >= settings.max_iterations:
        return "max_iterations"
    if settings.time_limit is not None and elapsed_s + next_iteration_s >= settings.time_limit:
        return "time_limit"
    return None


def check_budgets(name: str, max_iterations, time_limit) -> None:
    """InputError unless ``max_iterations >= 1`` and ``time_limit`` is None or > 0."""
    if not (isinstance(max_iterations, int) and max_iterations >= 1):
        raise InputError(f"{name} needs max_iterations >= 1, got {max_iterations!r}")
    check_time_limit(name, time_limit)


class Progress:
    """History, evaluation count and callback of one run; ``record`` once per iteration.
    ``settings``: the method's (``termination``, ``max_iterations``, ``time_limit``)."""

    def __init__(self, settings, callback: Callback | None):
        self.settings = settings
        self.callback = callback
        self.clock = Stopwatch()
        self.history: list[float] = []
        self.n_evaluations = 0
        self.stop_reason: str | None = None
        self._last_record_s = 0.0

    def too_slow(self, scenario: Scenario, link: Links, population: int) -> Decision | None:
        """Under a time limit, before the first population is scored: time one model call
        on the all-local decision (``feasibility.all_local``); if ``population`` such
        calls would end past the limit, that decision (the run is cut before it starts:
        ``result`` gives status ``time_limit``), else None. Without a limit: None, nothing
        is evaluated (the run's draws are the same with and without a limit)."""
        if self.settings.time_limit is None:
            return None
        fallback = all_local(scenario)
        before = self.clock.elapsed()
        evaluate(scenario, fallback, link=link)
        after = self.clock.elapsed()
        self._last_record_s = after
        if after + POPULATION_COST * population * (after - before) < self.settings.time_limit:
            return None
        self.stop_reason = "time_limit"
        self.n_evaluations = 1
        return fallback

    def record(self, best_objective: float, n_new_evaluations: int) -> bool:
        """Log one iteration; True when the run must stop."""
        self.history.append(float(best_objective))
        self.n_evaluations += int(n_new_evaluations)
        elapsed = self.clock.elapsed()
        if self.callback is not None:
            self.callback(IterationRecord(iteration=len(self.history), best_objective=self.history[-1],
                                          n_evaluations=self.n_evaluations, elapsed_s=elapsed))
        last, self._last_record_s = elapsed - self._last_record_s, elapsed
        self.stop_reason = stop_reason(self.settings, self.history, elapsed, last)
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
