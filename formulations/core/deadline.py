"""The end of a time limit: a request's (``formulations.request``, a mission's
``formulations.mission.request``: it counts from the call, or the process start),
shared by its parts: the planner, the stop search and the global search (docs/interface.md
"mission"), and a planner's own (``formulations.paths.exact``, ``euclid``), checked between
its compiled phases. What a time limit accepts is ``formulations.core.termination``'s;
``OutOfTime`` is the one refusal of work a limit cannot hold.

A ``Deadline`` is a point on the system's monotonic clock (the same clock in the worker
processes of a parallel search). An assignment solve of a mission that takes a time limit
and is not replayed gets the time left as its own limit; every other one gets
``Deadline.tick`` as its progress callback: a run still going when the deadline passes
raises ``Expired`` at its next iteration (``tdo.SlotSolver``), and the search reports the
best answer solved so far with status ``time_limit``. A solve or a bound whose set-up the
time left cannot hold (``OutOfTime``) counts as ``Expired``. A search cut before any answer
solves once more within what is left (``SlotSolver.last``); when even that cannot start,
the mission is refused (``OutOfTime``, exit 2): there is nothing to answer.
"""

from __future__ import annotations

import time

from formulations.core.errors import InputError, UavfogError


class OutOfTime(InputError):
    """A time limit too short for work that cannot be cut (reading an input file, a method's
    set-up, compiling a kernel): refused before or while it runs (exit 2)."""


class Expired(UavfogError):
    """Raised by ``Deadline.tick`` (a solve's callback) once the deadline has passed; the
    mission's searches catch it (a ``UavfogError``, so the gate around a method's call,
    ``formulations.gate``, passes it through)."""


class Deadline:
    """``limit`` seconds from ``since`` (``time.monotonic``; None: now), None: no limit.
    ``limit`` is taken as checked (``termination.check_time_limit``: where it is made)."""

    def __init__(self, limit: float | None, *, since: float | None = None):
        self.limit = limit
        self.since = time.monotonic() if since is None else since
        self.at = None if limit is None else self.since + float(limit)

    def remaining(self) -> float | None:
        """Seconds left (at least 0), None without a limit."""
        return None if self.at is None else max(0.0, self.at - time.monotonic())

    def left(self, name: str = "time_limit") -> float | None:
        """What a method starting now gets: the seconds left, None without a limit;
        ``OutOfTime`` naming ``name`` when nothing is left."""
        left = self.remaining()
        if left is None or left > 0.0:
            return left
        raise OutOfTime(f"{name}: the {self.limit:g} s were spent before the method could start "
                         f"({time.monotonic() - self.since:.3g} s since the limit started: start-up, imports, "
                         "reading the input); raise the limit")

    def expired(self) -> bool:
        return self.at is not None and time.monotonic() >= self.at

    def earlier(self, seconds: float) -> "Deadline":
        """The deadline ``seconds`` before this one (no limit stays none): what a search
        gets when the work after it must also end by this one."""
        out = Deadline(None)
        out.at = None if self.at is None else self.at - seconds
        return out

    def tick(self, record=None) -> None:
        """A solve's progress callback: raises ``Expired`` past the deadline."""
        if self.expired():
            raise Expired


#: No limit.
NEVER = Deadline(None)


def earliest(*deadlines: Deadline) -> Deadline:
    """The one of ``deadlines`` that passes first (``NEVER`` when none has a limit)."""
    limited = [d for d in deadlines if d.at is not None]
    return min(limited, key=lambda d: d.at) if limited else NEVER
