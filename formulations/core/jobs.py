"""How many worker processes a command may start (``--jobs``, docs/interface.md section 1).

One check for every command and library call that forks workers (``reproduce`` and the
figure scripts, ``mission``, the stop search): at least 1 and at most ``max_jobs()`` = 4
workers per usable core. More only oversubscribes the machine; far more (a billion) forks
until the process limit and hangs, so it is refused up front with one line.
"""

from __future__ import annotations

import os

from formulations.core.errors import InputError

#: Workers allowed per usable core.
JOBS_PER_CORE = 4


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def max_jobs() -> int:
    """The largest ``--jobs`` accepted: ``JOBS_PER_CORE`` times the usable cores."""
    return JOBS_PER_CORE * usable_cores()


def check_jobs(jobs, option: str = "--jobs") -> int:
    """``jobs`` as an int in ``[1, max_jobs()]``; InputError naming ``option`` otherwise."""
    if isinstance(jobs, bool) or not isinstance(jobs, int):
        raise InputError(f"{option}: must be an integer, got {jobs!r}")
    top = max_jobs()
    if not 1 <= jobs <= top:
        raise InputError(f"{option}: must be in [1, {top}] ({JOBS_PER_CORE} per usable core, {usable_cores()} cores), got {jobs}")
    return jobs
