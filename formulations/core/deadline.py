"""The end of a time limit: a mission's (``formulations.mission.run.run(time_limit=)``),
shared by its parts: the planner, the stop search and the global search (docs/interface.md
"mission"), and a planner's own (``formulations.paths.exact``, ``euclid``), checked between
its compiled phases. What a time limit accepts is ``formulations.core.termination``'s.

A ``Deadline`` is a point on the system's monotonic clock (the same clock in the worker
processes of a parallel search). Every assignment solve of a mission gets ``Deadline.tick``
as its progress callback: a run still going when the deadline passes raises ``Expired`` at
its next iteration, and the search reports the best answer solved so far with status
``time_limit``. A method that takes a time limit and is not replayed also gets the time
left as its own limit (``tdo.SlotSolver``); a search cut before any answer solves once more
within what is left (``SlotSolver.last``), so a mission always has an answer.
"""

from __future__ import annotations

import time

from formulations.core.errors import UavfogError


class Expired(UavfogError):
    """Raised by ``Deadline.tick`` (a solve's callback) once the deadline has passed; the
    mission's searches catch it (a ``UavfogError``, so the gate around a method's call,
    ``formulations.gate``, passes it through)."""


class Deadline:
    """``limit`` seconds from now (None: no limit)."""

    def __init__(self, limit: float | None):
        self.at = None if limit is None else time.monotonic() + float(limit)

    def remaining(self) -> float | None:
        """Seconds left (at least 0), None without a limit."""
        return None if self.at is None else max(0.0, self.at - time.monotonic())

    def expired(self) -> bool:
        return self.at is not None and time.monotonic() >= self.at

    def tick(self, record=None) -> None:
        """A solve's progress callback: raises ``Expired`` past the deadline."""
        if self.expired():
            raise Expired


#: No limit.
NEVER = Deadline(None)
