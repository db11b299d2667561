"""Compiling the package's numba kernels ahead of their first use (``uavfog cache --warm``,
docs/interface.md "The user cache").

Every ``cache=True`` kernel compiles on its first call after an install (numba writes the
machine code to the user cache folder, ``formulations.core.cache``) and loads from there in
every later process. ``warm`` makes that first call happen now, on small inputs that go
through the same code as the commands, so the types, and with them the cached machine
code, are the ones the commands later ask for. The workloads run in separate processes
(numba compiles under one lock per process), ``jobs`` at a time.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np

from compare.progress import Progress
from formulations import request as requests
from formulations.core import cache
from formulations.core.grid import Grid
from formulations.core.result import Stopwatch
from formulations.core.scenario import generate, preset_params
from formulations.mission import run as mission
from formulations.mission.request import resolve_mission


def _small_grid() -> Grid:
    """A 24 x 24 map with three blocks, a wall with a gap and a diagonal pinch."""
    blocked = np.zeros((24, 24), dtype=bool)
    blocked[4:9, 4:7] = blocked[12:20, 10:12] = blocked[3:6, 15:21] = True
    blocked[14, 3], blocked[15, 4] = True, True
    return Grid(blocked, 1.0)


def _paths() -> None:
    """The planners' kernels: the visibility graph and its A* (euclid), the grid A* with and
    without the turn cost (exact)."""
    grid = _small_grid()
    for planner, options in (("euclid", None), ("exact", None), ("exact", {"octile": True})):
        requests.plan(requests.resolve_plan(grid, planner, start=(0, 0), goal=(23, 23), options=options, seed=0))


def _missions() -> None:
    """The mission's kernels: the segment's blocked cells (grid), CA's budget projection, the
    stop search and the global stop's octile distances, on the ``small`` city, with line of
    sight links and without."""
    for link_model in ("distance", "nlos"):
        scenario = generate(preset_params("small", {"K": 6, "link_model": link_model}), 0, preset="small")
        for method in ("tdo", "global"):
            mission.run(resolve_mission(scenario, method, seed=0))


def _solves() -> None:
    """The model's and the heuristics' kernels as every assignment method calls them."""
    scenario = generate(preset_params("small", {"K": 6}), 0, preset="small")
    for method in ("ran", "ga", "pso", "ca", "best"):
        requests.solve(requests.resolve_solve(scenario, method, seed=0))


WORKLOADS = {"paths": _paths, "missions": _missions, "solves": _solves}


def _timed(name: str) -> float:
    clock = Stopwatch()
    WORKLOADS[name]()
    return clock.elapsed()


def warm(jobs: int = 2) -> dict[str, float]:
    """Run every workload once, each in its own worker process, ``jobs`` at a time, under
    the cache's warm-up lock (``cache.warming``: a ``cache --clear`` meanwhile is refused);
    the seconds each took (compiling, or loading what an earlier warm-up compiled)."""
    names = sorted(WORKLOADS)
    seconds = {}
    with cache.warming(), Progress("compiling kernels", total=len(names), unit="workload") as bar, \
            ProcessPoolExecutor(max(1, min(jobs, len(names)))) as pool:
        for name, took in zip(names, pool.map(_timed, names)):
            seconds[name] = took
            bar.update(len(seconds), name)
    return seconds
