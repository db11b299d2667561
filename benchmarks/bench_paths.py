"""Trajectory planners benchmark: speed of the exact planner, quality of ACO and OMPL.

Run: ``python benchmarks/bench_paths.py [--db FILE] [--only euclid]`` (needs ``networkx``,
``pathfinding`` and ``pyvisgraph``, the ``benchmark`` extra). Sections:

0. The Euclidean bound on every shipped Moving AI map: per-map preprocessing (the cached
   visibility graph and query tables, ``euclid.query_tables``, wall and CPU time), query
   time on the longest and a median scen row (``benchmarks/bench_euclid.py`` times every row),
   the ratio to the per-query reference (``EuclidSettings(method="dense")``, the old
   implementation, run in a child process cut off after ``--old-timeout`` s) and, on the
   256^2 maps, to pyvisgraph (polygons = the shapely union of the blocked cells, see
   ``obstacle_polygons``; build and query in a child process cut off after
   ``--pyvisgraph-timeout`` s); equality with the old value to 1e-9 where both finish; and
   the check ``bound <= optimalLength`` (+1e-8: the scen files round to 8 decimals) on
   ``--check-rows`` rows per map, spread over the lengths.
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

``--db FILE`` also writes sections 3 and 4 as an OMPL benchmark database
(``benchmarks.planner_arena``: one experiment per grid; exact, euclid, ACO and every OMPL
planner with the same run fields), to be opened in Planner Arena.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.planner_arena import BenchmarkDatabase  # noqa: E402
from formulations.core.grid import Grid, load_movingai, load_movingai_scen  # noqa: E402
from formulations.core.termination import Termination  # noqa: E402
from formulations.data import MAPS, movingai_dir, movingai_map, movingai_scen  # noqa: E402
from formulations.paths import euclid as paths_euclid, exact as paths_exact  # noqa: E402
from heuristics.paths import ompl as paths_ompl  # noqa: E402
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
    _, warm = timed(paths_exact.plan, grid, rows[-1].start, rows[-1].goal, settings=paths_exact.ExactPathSettings(octile=True))
    nx_query, nx_build = networkx_astar(grid)
    pf_query, pf_build = pathfinding_astar(grid)
    lines = [f"{name}: graph build exact {build:.2f} s (+ first query {warm:.2f} s: per-grid component labels, "
             f"A* kernel load), networkx {nx_build:.2f} s, pathfinding {pf_build:.2f} s (excluded below)"]
    lines.append(f"  {'optimal':>10} {'exact s':>8} {'nx A* s':>8} {'pf A* s':>8} {'x nx':>6} {'x pf':>6}  same length")
    ratios = []
    for r in rows:
        ours, t_ours = timed(paths_exact.plan, grid, r.start, r.goal, settings=paths_exact.ExactPathSettings(octile=True))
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


DENSE = paths_euclid.EuclidSettings(method="dense")


def in_child(fn, args, timeout: float):
    """``fn(*args)`` in a forked child process; None if it has not finished after ``timeout`` s."""
    pool = multiprocessing.get_context("fork").Pool(1)
    try:
        return pool.apply_async(fn, args).get(timeout)
    except multiprocessing.TimeoutError:
        return None
    finally:
        pool.terminate()
        pool.join()


def dense_query(grid: Grid, start, goal) -> tuple[float, float]:
    """The old per-query implementation: (length, seconds)."""
    res, t = timed(paths_euclid.plan, grid, start, goal, settings=DENSE)
    return res.length, t


def obstacle_polygons(grid: Grid) -> list:
    """pyvisgraph polygons: the shapely union of the blocked cells, shrunk by 1e-7 (pyvisgraph
    fails on polygons that share points, as cells meeting at a pinch do), exteriors only
    (enclosed free pockets are unreachable anyway). No frame around the map (four strips
    touching each other make it fail too). Both changes can only shorten its paths: it
    may pass pinches and leave the map."""
    import shapely
    from shapely.ops import unary_union

    union = unary_union([shapely.box(x, y, x + 1, y + 1) for x, y in np.argwhere(grid.blocked)])
    shrunk = union.buffer(-1e-7, join_style="mitre").simplify(0)
    return [list(p.exterior.coords)[:-1] for p in getattr(shrunk, "geoms", [shrunk])]


def pyvisgraph_queries(grid: Grid, pairs) -> dict:
    """Build pyvisgraph's graph and answer the queries: build time, per-query (length, time)."""
    import pyvisgraph as pvg

    polygons = [[pvg.Point(float(x), float(y)) for x, y in poly] for poly in obstacle_polygons(grid)]
    graph = pvg.VisGraph()
    _, build = timed(graph.build, polygons, workers=1, status=False)
    out = []
    for s, g in pairs:
        path, t = timed(graph.shortest_path, pvg.Point(s[0] + 0.5, s[1] + 0.5), pvg.Point(g[0] + 0.5, g[1] + 0.5))
        out.append((polyline_length([(p.x, p.y) for p in path]), t))
    return {"build": build, "queries": out, "n_points": sum(len(p) for p in polygons)}


def check_rows(name: str, grid: Grid, rows, k: int) -> str:
    """``bound <= optimalLength`` on ``k`` rows spread over the lengths."""
    pick = [rows[i] for i in np.linspace(0, len(rows) - 1, min(k, len(rows))).astype(int)]
    excess = [paths_euclid.plan(grid, r.start, r.goal).length - r.optimal_length for r in pick]
    bad = sum(e > 1e-8 for e in excess)
    return f"  bound <= optimalLength on {len(pick)} rows: {'yes' if bad == 0 else f'NO ({bad} above)'} (max excess {max(excess):.2e})"


def euclid_maps(old_timeout: float, pyvisgraph_timeout: float, n_check: int) -> list[str]:
    lines = [f"Euclidean bound on every Moving AI map (load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs; "
             f"old = method 'dense' cut at {old_timeout:.0f} s, pyvisgraph cut at {pyvisgraph_timeout:.0f} s)"]
    paths_euclid.visibility_graph(Grid(np.eye(4, dtype=bool)))  # load the compiled kernels once
    for name in MAPS:
        grid = load_movingai(movingai_map(name))
        rows = sorted(load_movingai_scen(movingai_scen(name)), key=lambda r: r.optimal_length)
        cpu = time.process_time()
        tables, pre = timed(paths_euclid.query_tables, grid)
        cpu = time.process_time() - cpu
        picks = {"longest": rows[-1], "median": rows[len(rows) // 2]}
        pvg = None
        if grid.width == 256:
            pvg = in_child(pyvisgraph_queries, (grid, [(r.start, r.goal) for r in picks.values()]), pyvisgraph_timeout)
        pvg_build = "did not finish" if pvg is None else f"{pvg['build']:.1f} s for {pvg['n_points']} points"
        lines.append(f"{name}: preprocessing {pre:.2f} s wall / {cpu:.2f} s CPU ({len(tables.corners)} corners, "
                     f"{len(tables.indices) // 2} edges)"
                     + ("" if grid.width != 256 else f"; pyvisgraph build {pvg_build}"))
        lines.append(f"  {'row':>8} {'optimal':>10} {'bound':>10} {'new s':>8} {'old s':>8} {'x old':>7} {'same':>5}"
                     f" {'pvg s':>8} {'x pvg':>7} {'pvg len':>10}")
        for k, (label, r) in enumerate(picks.items()):
            new, t_new = timed(paths_euclid.plan, grid, r.start, r.goal)
            old = in_child(dense_query, (grid, r.start, r.goal), old_timeout)
            old_s = f"> {old_timeout:.0f}" if old is None else f"{old[1]:.3f}"
            ratio = f"> {old_timeout / t_new:.0f}" if old is None else f"{old[1] / t_new:.1f}"
            same = "-" if old is None else str(abs(old[0] - new.length) <= 1e-9)
            line = f"  {label:>8} {r.optimal_length:10.3f} {new.length:10.3f} {t_new:8.3f} {old_s:>8} {ratio:>7} {same:>5}"
            if pvg is not None:
                length, t = pvg["queries"][k]
                line += f" {t:8.3f} {t / t_new:7.1f} {length:10.3f}"
            lines.append(line)
        lines.append(check_rows(name, grid, rows, n_check))
        print("\n".join(lines), flush=True)
        lines = []
    return lines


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


class Recorder:
    """Sections 3 and 4 into an OMPL benchmark database (``--db``), one experiment per grid."""

    def __init__(self, path: Path | None, instances):
        self.db = None if path is None else BenchmarkDatabase(path)
        self.ids = []
        if self.db is not None:
            for k, (grid, s, g) in enumerate(instances):
                self.ids.append(self.db.experiment(f"paper grid {k}: {s} -> {g}", timelimit=1.0, runcount=1, seed=k,
                                                   setup={"grid": "paper", "size": list(grid.blocked.shape), "start": s, "goal": g}))

    def add(self, k: int, result, settings) -> None:
        if self.db is not None:
            self.db.add_run(self.ids[k], result, asdict(settings) if settings is not None else {})

    def close(self) -> None:
        if self.db is not None:
            self.db.close()


def aco_gap(instances, recorder: Recorder) -> list[str]:
    gaps, times = [], []
    for k, (grid, s, g) in enumerate(instances):
        exact = paths_exact.plan(grid, s, g)
        res, t = timed(aco.plan, grid, s, g, rng=k)
        recorder.add(k, exact, paths_exact.ExactPathSettings())
        recorder.add(k, res, aco.AcoSettings())
        gaps.append(res.R / exact.R - 1)
        times.append(t)
    g = 100 * np.array(gaps)
    return [
        f"ACO (200 it., {aco.AcoSettings().n_ants} ants) vs exact R on {len(g)} paper grids: gap median {np.median(g):.2f} %, "
        f"mean {g.mean():.2f} %, max {g.max():.2f} %, optimal in {np.sum(g < 1e-9)}/{len(g)}; "
        f"time median {np.median(times):.2f} s (target median gap <= 2 %)"
    ]


def ompl_gap(instances, recorder: Recorder) -> list[str]:
    bounds = []
    for k, (grid, s, g) in enumerate(instances):
        res = paths_euclid.plan(grid, s, g)
        recorder.add(k, res, paths_euclid.EuclidSettings())
        bounds.append(res.length)
    lines = [f"OMPL (1 s) length vs Euclidean bound on {len(bounds)} paper grids (target within 0.5 %):"]
    for planner in sorted(paths_ompl.PLANNERS):
        settings = paths_ompl.OmplSettings(planner=planner, termination=Termination(time_limit=1.0))
        gaps = []
        for k, ((grid, s, g), bound) in enumerate(zip(instances, bounds)):
            res = paths_ompl.plan(grid, s, g, settings=settings, rng=k)
            recorder.add(k, res, settings)
            if res.length is not None and res.length < bound - 1e-9:
                lines.append(f"  BOUND VIOLATED: {planner} on grid {k}: {res.length} < {bound}")
            gaps.append(np.nan if res.length is None else 100 * (res.length / bound - 1))
        gaps = np.array(gaps)
        found = ~np.isnan(gaps)
        median = np.median(gaps[found]) if found.any() else np.nan
        lines.append(
            f"  {planner:16s} solved {found.sum()}/{len(gaps)}, gap median {median:.2f} %, "
            f"max {np.nanmax(gaps) if found.any() else np.nan:.2f} %, within 0.5 % in {np.sum(gaps[found] <= 0.5)}"
        )
    return lines


SECTIONS = ("euclid", "exact", "heading", "aco", "ompl")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="Trajectory planners benchmark: the exact planner's speed, ACO's and OMPL's quality")
    ap.add_argument("--db", type=Path, help="write sections aco and ompl as an OMPL benchmark database")
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated sections of {', '.join(SECTIONS)}")
    ap.add_argument("--old-timeout", type=float, default=300.0)
    ap.add_argument("--pyvisgraph-timeout", type=float, default=600.0)
    ap.add_argument("--check-rows", type=int, default=200)
    args = ap.parse_args(argv)
    only = set(args.only.split(","))
    lines = []
    if "euclid" in only:
        euclid_maps(args.old_timeout, args.pyvisgraph_timeout, args.check_rows)  # prints map by map
    if "exact" in only:
        lines.append("Exact octile planner vs A* (query times, graphs prebuilt)")
        for name in ("Berlin_0_512", "Boston_0_1024"):
            lines += exact_speed(name)
    if "heading" in only:
        lines += heading_speed()
    if only & {"aco", "ompl"}:
        instances = paper_instances()
        recorder = Recorder(args.db, instances)
        if "aco" in only:
            lines += aco_gap(instances, recorder)
        if "ompl" in only:
            lines += ompl_gap(instances, recorder)
        recorder.close()
        if args.db:
            lines.append(f"OMPL benchmark database (Planner Arena): {args.db}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
