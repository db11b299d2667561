"""Trajectory planners benchmark (issue 5): speed of the exact planner, quality of ACO and OMPL.

Run: ``python benchmarks/bench_paths.py`` (needs ``networkx`` and ``pathfinding``, the
``benchmark`` extra). Sections:

1. Exact octile planner vs networkx A* (octile heuristic, the same CSR graph) and
   python-pathfinding A* (``DiagonalMovement.only_when_no_obstacle``) on the 5 longest
   rows of Berlin_0_512 and Boston_0_1024: lengths must agree with ``optimalLength``.
   Query times exclude every graph construction (ours is cached per grid; the A* graphs
   are built once) and our per-grid one-time work (connected-component labels, the
   numba-compiled A* kernel, cached on disk), done by one warm-up query; those times are
   printed separately.
2. Heading-aware R on Berlin_0_512 (the same 5 rows), per query; the heading graph is
   built inside each query (over the pruned corridor), only the cell graph is cached.
3. ACO (200 iterations, paper parameters) vs the exact R on 20 random ``paper`` grids,
   start and goal 20-60 cells apart.
4. OMPL (1 s, each planner) length vs the Euclidean lower bound on the same 20 grids.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from formulations.paths import euclid as paths_euclid, exact as paths_exact

from heuristics.paths import ompl as paths_ompl  # noqa: E402
from formulations.data import movingai_dir
from formulations.core.grid import Grid, load_movingai, load_movingai_scen  # noqa: E402
from formulations.paths.graph import components  # noqa: E402
from heuristics.paths import aco  # noqa: E402

MOVINGAI = movingai_dir()
N_GRIDS = 20


def timed(fn, *args, **kwargs):
    t = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t


def polyline_length(cells) -> float:
    return float(np.sum(np.hypot(*np.diff(np.asarray(cells, float), axis=0).T)))


def longest_rows(name: str, k: int = 5):
    grid = load_movingai(MOVINGAI / f"{name}.map")
    rows = sorted(load_movingai_scen(MOVINGAI / f"{name}.map.scen"), key=lambda r: -r.optimal_length)[:k]
    return grid, rows


def networkx_astar(grid: Grid):
    import networkx as nx

    graph, build = timed(nx.from_scipy_sparse_array, paths_exact.cell_graph(grid), create_using=nx.DiGraph)
    h = grid.height

    def octile(a, b):
        dx, dy = abs(a // h - b // h), abs(a % h - b % h)
        return max(dx, dy) + (np.sqrt(2) - 1) * min(dx, dy)

    def query(start, goal):
        nodes = nx.astar_path(graph, start[0] * h + start[1], goal[0] * h + goal[1], heuristic=octile, weight="weight")
        return polyline_length(np.stack(np.divmod(nodes, h), axis=1))

    return query, build


def pathfinding_astar(grid: Grid):
    from pathfinding.core import heuristic
    from pathfinding.core.diagonal_movement import DiagonalMovement
    from pathfinding.core.grid import Grid as PfGrid
    from pathfinding.finder.a_star import AStarFinder

    pf_grid, build = timed(PfGrid, matrix=(~grid.blocked.T).astype(int).tolist())
    finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle, heuristic=heuristic.octile)

    def query(start, goal):
        pf_grid.cleanup()
        path, _ = finder.find_path(pf_grid.node(*start), pf_grid.node(*goal), pf_grid)
        return polyline_length([(n.x, n.y) for n in path])

    return query, build


def exact_speed(name: str) -> list[str]:
    grid, rows = longest_rows(name)
    _, build = timed(paths_exact.cell_graph, grid)
    _, warm = timed(paths_exact.plan, grid, rows[-1].start, rows[-1].goal, settings=paths_exact.ExactSettings(octile=True))
    nx_query, nx_build = networkx_astar(grid)
    pf_query, pf_build = pathfinding_astar(grid)
    lines = [f"{name}: graph build exact {build:.2f} s (+ first query {warm:.2f} s: per-grid component labels, "
             f"A* kernel load), networkx {nx_build:.2f} s, pathfinding {pf_build:.2f} s (excluded below)"]
    lines.append(f"  {'optimal':>10} {'exact s':>8} {'nx A* s':>8} {'pf A* s':>8} {'x nx':>6} {'x pf':>6}  same length")
    ratios = []
    for r in rows:
        ours, t_ours = timed(paths_exact.plan, grid, r.start, r.goal, settings=paths_exact.ExactSettings(octile=True))
        nx_len, t_nx = timed(nx_query, r.start, r.goal)
        pf_len, t_pf = timed(pf_query, r.start, r.goal)
        same = all(abs(v - r.optimal_length) < 1e-6 for v in (ours.length, nx_len, pf_len))
        ratios.append((t_nx / t_ours, t_pf / t_ours))
        lines.append(f"  {r.optimal_length:10.3f} {t_ours:8.3f} {t_nx:8.3f} {t_pf:8.3f} {t_nx / t_ours:6.1f} {t_pf / t_ours:6.1f}  {same}")
    lo = np.min(ratios, axis=0)
    lines.append(f"  slowest speed-up: {lo[0]:.1f}x vs networkx, {lo[1]:.1f}x vs pathfinding (target >= 10x)")
    return lines


def heading_speed() -> list[str]:
    grid, rows = longest_rows("Berlin_0_512")
    paths_exact.cell_graph(grid)
    times = [timed(paths_exact.plan, grid, r.start, r.goal)[1] for r in rows]
    return [
        f"Heading-aware R on Berlin_0_512 (5 longest rows, corridor heading graph built inside each query): "
        f"median {np.median(times):.3f} s, max {np.max(times):.3f} s (target <= 0.5 s)"
    ]


def paper_instances(seed: int = 2022):
    """20 ``paper`` grids (docs/model.md section 1) with connected start/goal 20-60 cells apart."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < N_GRIDS:
        blocked = np.zeros(10_000, dtype=bool)
        blocked[rng.choice(10_000, rng.integers(2000, 3001), replace=False)] = True
        grid = Grid(blocked.reshape(100, 100), 1.0)
        labels, free = components(grid), np.argwhere(~grid.blocked)
        for _ in range(1000):
            s, g = free[rng.integers(len(free), size=2)]
            if 20 <= np.hypot(*(s - g)) <= 60 and labels[tuple(s)] == labels[tuple(g)]:
                out.append((grid, tuple(map(int, s)), tuple(map(int, g))))
                break
    return out


def aco_gap(instances) -> list[str]:
    gaps, times = [], []
    for k, (grid, s, g) in enumerate(instances):
        exact = paths_exact.plan(grid, s, g)
        res, t = timed(aco.plan, grid, s, g, rng=k)
        gaps.append(res.R / exact.R - 1)
        times.append(t)
    g = 100 * np.array(gaps)
    return [
        f"ACO (200 it., {aco.AcoSettings().n_ants} ants) vs exact R on {len(g)} paper grids: gap median {np.median(g):.2f} %, "
        f"mean {g.mean():.2f} %, max {g.max():.2f} %, optimal in {np.sum(g < 1e-9)}/{len(g)}; "
        f"time median {np.median(times):.2f} s (target median gap <= 2 %)"
    ]


def ompl_gap(instances) -> list[str]:
    bounds = [paths_euclid.plan(grid, s, g).length for grid, s, g in instances]
    lines = [f"OMPL (1 s) length vs Euclidean bound on {len(bounds)} paper grids (target within 0.5 %):"]
    for planner in sorted(paths_ompl.PLANNERS):
        settings = paths_ompl.OmplSettings(planner=planner, iterations=None, time_limit=1.0)
        gaps = []
        for k, ((grid, s, g), bound) in enumerate(zip(instances, bounds)):
            res = paths_ompl.plan(grid, s, g, settings=settings, rng=k)
            gaps.append(np.nan if res.length is None else 100 * (res.length / bound - 1))
        gaps = np.array(gaps)
        found = ~np.isnan(gaps)
        median = np.median(gaps[found]) if found.any() else np.nan
        lines.append(
            f"  {planner:16s} solved {found.sum()}/{len(gaps)}, gap median {median:.2f} %, "
            f"max {np.nanmax(gaps) if found.any() else np.nan:.2f} %, within 0.5 % in {np.sum(gaps[found] <= 0.5)}"
        )
    return lines


def main() -> None:
    lines = ["Exact octile planner vs A* (query times, graphs prebuilt)"]
    for name in ("Berlin_0_512", "Boston_0_1024"):
        lines += exact_speed(name)
    lines += heading_speed()
    instances = paper_instances()
    lines += aco_gap(instances)
    lines += ompl_gap(instances)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
