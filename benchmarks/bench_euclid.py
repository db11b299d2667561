"""The Euclidean bound's preparation and query time on the shipped Moving AI maps, next to
networkx's A* on the same visibility graph (docs/paths.md, docs/benchmarks.md).

Run: ``python benchmarks/bench_euclid.py [--maps Boston_0_1024,...] [--passes 3]
[--peer-rows 100]`` (needs ``networkx``, the ``benchmark`` extra). Per map:

- preparation, wall and CPU seconds: ``cold`` = the visibility graph built and the query
  tables (``euclid.query_tables``: landmark distances, scan tables) computed, in a fresh
  cache folder; ``warm`` = the same for a new ``Grid`` object of the same map, which a
  later process gets from the disk cache (graph and landmark table checked on load);
- query time of ``euclid.plan`` (the whole call: validation, search, re-check, result) on
  every scenario row, each row timed ``--passes`` times in passes over all rows, its
  minimum taken (the other processes of a shared machine only ever add time); median,
  mean, 95th percentile and maximum over the rows, wall and CPU;
- the peer on ``--peer-rows`` rows spread over the lengths: ``networkx.astar_path_length``
  on the same graph (corners, their edges with Euclidean weights, start and goal linked
  to the corners they see by the exact sight test, ``tests.support.corners_seen``, not
  timed), straight-line
  heuristic; every length must equal ours to 1e-9, and ours must not exceed
  ``optimalLength`` on any row (to ``OPTIMAL_ATOL`` + ``OPTIMAL_RTOL`` times the length);
- first, the euclid kernels' cold compile time: a child process with empty numba and
  uavfog cache folders plans on a 24 x 24 map (``compare.kernels._small_grid``), which
  compiles every kernel a default query uses (graph build, landmark check, query, path
  re-check); wall and CPU seconds of that call, imports not included.

The load average is printed at the start and the end of every map; timings on a shared
machine mostly measure the other processes, the minimum over passes less so.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from compare.kernels import _small_grid  # noqa: E402
from formulations.core import cache  # noqa: E402
from formulations.core.grid import Grid, load_movingai, load_movingai_scen  # noqa: E402
from formulations.data import MAPS, movingai_map, movingai_scen  # noqa: E402
from formulations.paths import euclid  # noqa: E402
from tests.support import corners_seen  # noqa: E402


#: ``optimalLength`` is printed to 8 decimals and was summed with a rounded sqrt(2): up to
#: 3e-10 of the length too short on the shipped files (5e-8 on a 198-cell diagonal).
OPTIMAL_ATOL, OPTIMAL_RTOL = 1e-8, 1e-9


def load() -> str:
    return f"load {os.getloadavg()[0]:.1f}"


def timed(fn, *args):
    """``fn(*args)`` with its wall and CPU seconds."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def preparation(name: str) -> tuple[Grid, str]:
    """Cold and warm preparation of a map in a fresh cache folder (the kernels already compiled)."""
    grid = load_movingai(movingai_map(name))
    with tempfile.TemporaryDirectory() as folder:
        previous = os.environ.get(cache.ENV_VAR)
        os.environ[cache.ENV_VAR] = folder
        try:
            _, cold_wall, cold_cpu = timed(euclid.query_tables, grid)
            again = Grid(grid.blocked.copy(), grid.cell)
            tables, warm_wall, warm_cpu = timed(euclid.query_tables, again)
        finally:
            if previous is None:
                del os.environ[cache.ENV_VAR]
            else:
                os.environ[cache.ENV_VAR] = previous
    n_edges = (len(tables.indices)) // 2
    line = (f"{name}: {len(tables.corners)} corners, {n_edges} edges, {tables.landmarks.shape[1]} landmarks; "
            f"preparation cold {cold_wall:.2f} s wall / {cold_cpu:.2f} s CPU, warm {warm_wall:.2f} s / {warm_cpu:.2f} s")
    return again, line


def query_times(grid: Grid, rows, passes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per row: the minimum over ``passes`` passes of the wall and CPU seconds of a plan, and its length."""
    wall = np.full((passes, len(rows)), np.inf)
    cpu = np.full((passes, len(rows)), np.inf)
    lengths = np.zeros(len(rows))
    for p in range(passes):
        for k, r in enumerate(rows):
            res, wall[p, k], cpu[p, k] = timed(euclid.plan, grid, r.start, r.goal)
            lengths[k] = res.length
    return wall.min(axis=0), cpu.min(axis=0), lengths


def summary(seconds: np.ndarray) -> str:
    ms = 1000 * seconds
    return (f"median {np.median(ms):.3f} ms, mean {ms.mean():.3f}, p95 {np.percentile(ms, 95):.3f}, "
            f"max {ms.max():.3f}")


def networkx_peer(grid: Grid, rows, ours: np.ndarray) -> str:
    """networkx A* on the same graph for ``rows``: its query seconds against ours, lengths compared."""
    import networkx as nx

    t = euclid.query_tables(grid)
    n = len(t.corners)
    src = np.repeat(np.arange(n), np.diff(t.indptr))
    weights = np.hypot(t.steps[:, 0].astype(float), t.steps[:, 1].astype(float))
    graph = nx.Graph()
    graph.add_weighted_edges_from(zip(src.tolist(), np.asarray(t.indices).tolist(), weights.tolist()))
    theirs, worst = [], 0.0
    for r, mine in zip(rows, ours):
        s, g = np.array(r.start) + 0.5, np.array(r.goal) + 0.5
        points = {n: s, n + 1: g}
        if euclid.segments_blocked(grid, s, g)[0]:
            for node, p in points.items():
                seen = corners_seen(grid, p)
                graph.add_weighted_edges_from((node, int(v), float(np.hypot(*(t.corners[v] - p)))) for v in seen)
        else:
            graph.add_edge(n, n + 1, weight=float(np.hypot(*(g - s))))

        def straight(u, _v, points=points):
            return float(np.hypot(*((points[u] if u >= n else t.corners[u]) - g)))

        length, wall, _ = timed(nx.astar_path_length, graph, n, n + 1, straight, "weight")
        graph.remove_nodes_from([n, n + 1])
        worst = max(worst, abs(length - mine[1]))
        theirs.append(wall)
    return (f"  networkx A* on the same graph, {len(rows)} rows: median {1000 * np.median(theirs):.3f} ms against our "
            f"{1000 * np.median(ours[:, 0]):.3f} ms on the same rows ({np.median(theirs) / np.median(ours[:, 0]):.0f}x), "
            f"largest length difference {worst:.1e}")


def bench_map(name: str, passes: int, peer_rows: int) -> None:
    print(f"[{load()}]", flush=True)
    grid, line = preparation(name)
    print(line, flush=True)
    rows = load_movingai_scen(movingai_scen(name))
    wall, cpu, lengths = query_times(grid, rows, passes)
    optimal = np.array([r.optimal_length for r in rows])
    above = lengths > optimal * (1 + OPTIMAL_RTOL) + OPTIMAL_ATOL
    print(f"  {len(rows)} scenario rows, min of {passes} passes: wall {summary(wall)}; CPU {summary(cpu)}", flush=True)
    print(f"  bound <= optimalLength on every row: {'yes' if not above.any() else f'NO ({above.sum()} rows)'} "
          f"(largest excess {np.max(lengths - optimal):.1e})", flush=True)
    pick = np.linspace(0, len(rows) - 1, min(peer_rows, len(rows))).astype(int)
    order = np.argsort([r.optimal_length for r in rows], kind="stable")[pick]
    print(networkx_peer(grid, [rows[k] for k in order], np.stack([wall[order], lengths[order]], axis=1)), flush=True)
    print(f"[{load()}]", flush=True)


COMPILE_CHILD = """
import time
from compare.kernels import _small_grid
from formulations.paths import euclid
wall, cpu = time.perf_counter(), time.process_time()
euclid.plan(_small_grid(), (0, 0), (23, 23))
print(time.perf_counter() - wall, time.process_time() - cpu)
"""


def compile_time() -> str:
    """The euclid kernels' cold compile, timed in a child process with empty cache folders."""
    with tempfile.TemporaryDirectory() as folder:
        env = {**os.environ, cache.ENV_VAR: folder, "NUMBA_CACHE_DIR": os.path.join(folder, "numba")}
        out = subprocess.run([sys.executable, "-c", COMPILE_CHILD], env=env, capture_output=True, text=True,
                             cwd=Path(__file__).resolve().parents[1], check=True).stdout.split()
    wall, cpu = map(float, out)
    return f"euclid kernels, cold compile (empty numba cache): {wall:.1f} s wall / {cpu:.1f} s CPU"


def commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).parent, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--maps", default=",".join(MAPS), help="comma-separated shipped map names")
    parser.add_argument("--passes", type=int, default=3, help="timed passes over the rows (the minimum is kept)")
    parser.add_argument("--peer-rows", type=int, default=100, help="rows for networkx's A*")
    args = parser.parse_args()
    print(f"bench_euclid {time.strftime('%Y-%m-%d %H:%M')}, commit {commit()}, {os.cpu_count()} CPUs")
    print(f"[{load()}] {compile_time()} [{load()}]", flush=True)
    euclid.plan(_small_grid(), (0, 0), (23, 23))  # the kernels compiled or loaded, outside every timing
    for name in args.maps.split(","):
        bench_map(name, args.passes, args.peer_rows)


if __name__ == "__main__":
    main()
