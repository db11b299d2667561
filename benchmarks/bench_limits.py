"""How fast the error paths answer and how closely OMPL's time limit holds (wall clock).

These were asserts in the default tests (an error on a 1024^2 map within 1 s; OMPL within
``1.1 limit + 0.5 s``); wall time on a shared machine is no test oracle, so the tests keep
the behaviour (exit code, message, status) and this script the timing, with the load.

1. ``uavfog plan`` on Boston_0_1024 with a blocked goal, each planner: the whole command,
   map loading included (target < 1 s);
2. an unreachable goal on the same map with the exact planner (target < 1 s);
3. OMPL on Berlin_0_512 corner to corner with an unbounded iteration budget and
   ``time_limit`` 0.01 and 0.3 s: wall time of the call (target <= 1.1 limit + 0.5 s).

Run: ``python benchmarks/bench_limits.py [--repeats 3]``
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from compare.cli import main  # noqa: E402
from formulations.core.grid import load_movingai  # noqa: E402
from formulations.core.termination import Termination  # noqa: E402
from formulations.data import movingai_map  # noqa: E402
from formulations.paths.graph import components  # noqa: E402
from heuristics.paths import ompl  # noqa: E402

PLANNERS = ("exact", "euclid", "ompl", "aco")


def command_time(argv: list[str]) -> tuple[int, float]:
    """Exit code and wall time of one in-process CLI command (its output swallowed)."""
    clock = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    return code, time.perf_counter() - clock


def unreachable_pair(grid) -> tuple[str, str]:
    """A cell of the largest component and one of the smallest, as ``X,Y`` options."""
    labels = components(grid)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    small = np.argwhere(labels == np.argmin(np.where(sizes > 0, sizes, np.inf)))[0]
    big = np.argwhere(labels == np.argmax(sizes))[0]
    return "%d,%d" % tuple(big), "%d,%d" % tuple(small)


def main_bench(repeats: int) -> None:
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; best of {repeats}")
    boston = str(movingai_map("Boston_0_1024"))
    grid = load_movingai(boston)
    blocked = "%d,%d" % tuple(np.argwhere(grid.blocked)[0])
    for planner in PLANNERS:
        runs = [command_time(["plan", boston, "--planner", planner, "--from", "500,500", "--to", blocked, "--json"])
                for _ in range(repeats)]
        print(f"blocked goal, {planner}: exit {runs[0][0]}, {min(t for _, t in runs):.3f} s (target < 1 s)")
    start, goal = unreachable_pair(grid)
    runs = [command_time(["plan", boston, "--planner", "exact", "--from", start, "--to", goal]) for _ in range(repeats)]
    print(f"unreachable goal, exact: exit {runs[0][0]}, {min(t for _, t in runs):.3f} s (target < 1 s)")
    berlin = load_movingai(movingai_map("Berlin_0_512"))
    free = np.argwhere(~berlin.blocked)
    for limit in (0.01, 0.3):
        walls = []
        for _ in range(repeats):
            clock = time.perf_counter()
            res = ompl.plan(berlin, tuple(free[0]), tuple(free[-1]),
                            settings=ompl.OmplSettings(termination=Termination(max_iterations=10**9, time_limit=limit)), rng=1)
            walls.append(time.perf_counter() - clock)
        print(f"ompl time_limit {limit} s: status {res.status}, wall max {max(walls):.3f} s "
              f"(target <= {1.1 * limit + 0.5:.3f} s)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    main_bench(ap.parse_args().repeats)
