"""When a method stops: one ``Termination`` value composed into every method's settings
(``settings.termination``), after pymoo's ``Termination`` (docs/interface.md section 10).

A method's settings hold it as the field ``termination``, declared with the criteria the
method reads (``uses``; the others must keep their defaults and ``--option`` does not offer
them) and those it cannot do without (``needs``):

- ``max_iterations``: the iteration budget (what an iteration is, the method says: a
  swarm update, an ant colony, an IPOPT iteration per start, an OMPL termination check);
  at least 1: iteration 1 is the first scored population, so 0 iterations would return
  nothing. None: no iteration budget (where a method allows it, another criterion ends
  the run).
- ``time_limit``: seconds for the whole call, setup included; finite and > 0, and 0 is
  refused (a call that may not run has no answer). None: no limit. ``check_time_limit``
  is the one check of a time limit: the CLI's ``--time-limit``, the API's
  ``time_limit=`` and every settings' ``termination.time_limit`` go through it.
- ``patience``, ``xi``, ``xi_relative``: the convergence test (``converged``); None
  patience: no convergence test.

A run stops for the first of these that holds after an iteration (``reason``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from formulations.core.errors import InputError
from formulations.core.ranges import Range
from formulations.core.settings import Settings, check_value, setting

#: A time limit in seconds (None: no limit).
TIME_LIMIT = Range(lo=0.0, hi=1e9, lo_open=True)
#: An iteration count.
ITERATIONS = Range(lo=1, hi=10**9, integer=True)

#: The criteria of an iterative heuristic that tests convergence (PSO, GA, CA).
CONVERGING = ("max_iterations", "patience", "xi", "xi_relative", "time_limit")
#: The criteria of a method with an iteration budget and a time limit (ACO, NLP, OMPL).
BUDGETED = ("max_iterations", "time_limit")
#: The criterion of a method that runs to its end unless a time limit cuts it.
TIMED = ("time_limit",)


@dataclass(frozen=True, kw_only=True)
class Termination(Settings):
    """What stops a run (module doc). The convergence test is the paper's (Algorithm 1,
    Table III): it stops "when the difference between results in two consecutive
    iterations is smaller than a threshold xi = 0.01"; its pseudo-code ``do ... while
    |gBest(n+1) - gBest(n)| < xi`` states the inverted condition. We implement the prose:
    after iteration n >= patience + 1, stop when each of the last ``patience`` improvements
    ``gBest(k-1) - gBest(k)`` (k = n - patience + 1 .. n) is below ``xi`` (absolute, in the
    units of S). ``patience = 1`` is the literal reading. ``xi_relative`` (ours, off by
    default): the threshold becomes ``xi_relative * |gBest(k-1)|`` instead of ``xi``, so
    the stop does not depend on the size of S (a batch of 1000 MDs has an S about 20 times
    that of the paper's 50)."""

    max_iterations: int | None = setting(None, ITERATIONS, none="no iteration budget")
    time_limit: float | None = setting(None, TIME_LIMIT, none="no limit")
    patience: int | None = setting(None, ITERATIONS, none="no convergence test")
    xi: float = setting(0.01, Range(lo=0.0, hi=1e30))
    xi_relative: float | None = setting(None, Range(lo=0.0, hi=1.0), none="the absolute xi")

    def threshold(self, previous: float) -> float:
        """The improvement below which an iteration counts as stalled: ``xi``, or ``xi_relative * |previous|``."""
        return self.xi if self.xi_relative is None else self.xi_relative * abs(previous)

    def converged(self, history) -> bool:
        """True when the last ``patience`` improvements in ``history`` are all below the threshold."""
        n = len(history)
        return self.patience is not None and n > self.patience and all(
            history[k - 1] - history[k] < self.threshold(history[k - 1]) for k in range(n - self.patience, n)
        )

    def reason(self, history, elapsed_s: float, next_iteration_s: float = 0.0) -> str | None:
        """Why a run stops after the iterations in ``history`` (``converged``,
        ``max_iterations``, ``time_limit``), or None to go on. The time limit stops the run
        when the next iteration, expected to take ``next_iteration_s`` (as long as the last
        one), would end past it, so a run ends within its limit."""
        if self.converged(history):
            return "converged"
        if self.max_iterations is not None and len(history) >= self.max_iterations:
            return "max_iterations"
        if self.time_limit is not None and elapsed_s + next_iteration_s >= self.time_limit:
            return "time_limit"
        return None


_TIME_LIMIT_FIELD = next(f for f in fields(Termination) if f.name == "time_limit")


def check_time_limit(value, name: str = "time_limit") -> float | None:
    """``value`` as a time limit in seconds (a float, or None for none), or InputError
    naming ``name`` (module doc): the one check of a time limit."""
    return check_value(_TIME_LIMIT_FIELD, value, "", name)


def takes_time_limit(cls) -> bool:
    """Whether settings class ``cls`` (None: a method without settings) has a
    ``termination`` that reads ``time_limit``."""
    for f in fields(cls) if cls is not None else ():
        if f.name == "termination":
            used = f.metadata.get("uses")
            return used is None or "time_limit" in used
    return False


def with_time_limit(settings, seconds, *, method: str = "method"):
    """``settings`` with ``termination.time_limit = seconds`` (checked); InputError when the
    method takes no time limit."""
    if not takes_time_limit(type(settings)):
        raise InputError(f"method {method!r} takes no time limit")
    return replace(settings, termination=replace(settings.termination, time_limit=check_time_limit(seconds)))


def time_limit_of(settings) -> float | None:
    """The time limit ``settings`` hold (None: none, or a method that takes none)."""
    return settings.termination.time_limit if settings is not None and takes_time_limit(type(settings)) else None
