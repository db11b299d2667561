"""Does a method's set-up fit its time limit? Measured on a sample of the batch, up front.

The solvers' own limits (Clarabel's, HiGHS's, IPOPT's deadline callback) bound only the
solve; the set-up before it (the per-task staircases, their cuts, the program or the
CasADi graph) grows with the number of tasks and is not interruptible. Under a time limit
a method times its set-up on the first ``SAMPLE`` tasks, extrapolates linearly to the
whole batch (times ``SAFETY``: ``estimate``) and refuses with one line (``OutOfTime``, an
``InputError``: exit 2) when that cannot end within the limit, instead of running past it.
"""

from __future__ import annotations

from dataclasses import replace

from formulations.core.deadline import OutOfTime
from formulations.core.model import Scenario
from formulations.core.result import Stopwatch

#: Tasks of the sample the set-up is timed on.
SAMPLE = 256
#: Margin on the linear extrapolation (large arrays cost more per entry than the sample's;
#: measured 1.3-2x at 70,000 tasks).
SAFETY = 2.0


def first_tasks(scenario: Scenario, m: int) -> Scenario:
    """The batch restricted to its first ``m`` tasks (every MD kept)."""
    return replace(scenario, task_md=scenario.task_md[:m], s=scenario.s[:m], o=scenario.o[:m], c=scenario.c[:m])


def estimate(scenario: Scenario, setup) -> float:
    """Seconds ``setup(scenario)`` is expected to take: ``setup(sample_scenario)`` timed on
    ``SAMPLE`` tasks and extrapolated linearly (times ``SAFETY``); 0 for a batch no larger
    than the sample (nothing is timed)."""
    n = scenario.n_tasks
    if n <= SAMPLE:
        return 0.0
    clock = Stopwatch()
    setup(first_tasks(scenario, SAMPLE))
    return SAFETY * clock.elapsed() * n / SAMPLE


def refuse_unless_fits(method: str, scenario: Scenario, time_limit: float | None, elapsed_s: float, setup, what: str) -> None:
    """``OutOfTime`` naming ``method`` and ``what`` when the ``estimate`` of ``setup`` would
    end past ``time_limit`` (``elapsed_s`` already spent, and the sample's own time).
    Nothing is timed without a limit or on a batch no larger than the sample."""
    if time_limit is None or scenario.n_tasks <= SAMPLE:
        return
    clock = Stopwatch()
    seconds = estimate(scenario, setup)
    if elapsed_s + clock.elapsed() + seconds > time_limit:
        raise OutOfTime(f"{method}: --time-limit {time_limit:.3g} s cannot hold the set-up of {scenario.n_tasks} tasks "
                        f"({what}: about {seconds:.3g} s, timed on {SAMPLE} tasks); raise the limit or use a heuristic "
                        "(ga, pso, ca)")
