"""Benchmark the global stop (docs/model.md section 9, ``formulations.mission.global_stop``).

Targets (a certified best stop point anywhere in the city, fast in every regime):

- ``paper`` preset, 100 x 100 grid: median <= 5 s per mission on 2 cores, at most 5 % of
  the free cells solved; printed per mission with the regions bounded and the speed-up over
  the scan, estimated as candidates x the time of one ``best`` solve at the stop;
- the same answer as the brute-force scan of every reachable free cell with ``best``
  (``global_stop.brute_force``, the named peer) on ``paper`` missions on a coarsened grid
  (``--coarse-G``, same S, obstacle counts scaled by ``(G / 100)^2``), with the time ratio;
- ``--map NAME`` (a shipped Moving AI map, default Boston_0_256) as the city, as
  ``uavfog scenario --map`` builds it: median <= 60 s per mission.

Every time is printed as wall seconds and as this process's CPU seconds
(``time.process_time``): on a shared machine the wall time mostly measures the load.

Run: ``python benchmarks/bench_global.py [--missions 5] [--coarse-missions 5] [--coarse-G 10]
[--M-factor 1] [--map Boston_0_256] [--map-missions 3] [--part paper|coarse|map|all]``. The machine is shared: the load (``os.getloadavg``)
is printed with the numbers; compare ratios, not seconds.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from formulations.core.scenario import generate, preset_params, scenario_from_map
from formulations.data import movingai_map
from formulations.mission import global_stop as gs


def scenario(seed: int, G: int, M_factor: float):
    base = preset_params("paper")
    scale = (G / base.G) ** 2
    overrides = {"M": base.M * M_factor}
    if G != base.G:
        overrides.update(G=G, N_o_min=round(base.N_o_min * scale), N_o_max=round(base.N_o_max * scale))
    return generate(preset_params("paper", overrides), seed, preset="paper")


def leaf_time(scen, q, seed: int) -> float:
    """Wall time of one ``best`` solve at q: the scan of the 100 x 100 grid (about 7,000 such
    solves, over an hour) is estimated as candidates x this, not run."""
    from formulations.assignment import best

    t0 = time.perf_counter()
    best.solve(scen, at=q, rng=seed)
    return time.perf_counter() - t0


def paper_part(seeds, M_factor) -> list[dict]:
    rows = []
    print(f"paper preset, 100 x 100, M x {M_factor:g}, leaf solver best (load {os.getloadavg()[0]:.1f})")
    print("| seed | n tasks | candidates | cells solved | % | regions | bounds | stop cell | T | L | lower bound | time s | CPU s | est. scan s | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        scen = scenario(seed, 100, M_factor)
        res, cpu = timed_solve(scen, seed)
        frac = 100 * res.n_solves / res.n_candidates
        scan_s = res.n_candidates * leaf_time(scen, res.stop, seed)
        rows.append({"seed": seed, "time_s": res.solve_time_s, "cpu_s": cpu, "frac": frac, "ratio": scan_s / res.solve_time_s})
        print(f"| {seed} | {scen.n_tasks} | {res.n_candidates} | {res.n_solves} | {frac:.2f} | {res.n_regions} | {res.n_bounds} "
              f"| {res.stop_cell or 'q0'} | {res.t_stop} | {res.L:.6g} | {res.lower_bound:.6g} | {res.solve_time_s:.1f} | {cpu:.1f} "
              f"| {scan_s:.0f} | {scan_s / res.solve_time_s:.0f} |", flush=True)
    print(f"\nmedian {statistics.median(r['time_s'] for r in rows):.1f} s wall, {statistics.median(r['cpu_s'] for r in rows):.1f} s CPU "
          f"per mission (target <= 5 s), max cells solved {max(r['frac'] for r in rows):.2f} % "
          f"(target <= 5 %), median estimated speed-up over the scan {statistics.median(r['ratio'] for r in rows):.0f}x, "
          f"load now {os.getloadavg()[0]:.1f}\n")
    return rows


def timed_solve(scen, seed: int):
    """``global_stop.solve`` and the CPU seconds it took in this process."""
    cpu = time.process_time()
    res = gs.solve(scen, seed=seed)
    return res, time.process_time() - cpu


def map_part(name: str, seeds, M_factor) -> list[dict]:
    rows = []
    print(f"Moving AI map {name} as the city (scenario --map), M x {M_factor:g}, leaf solver best (load {os.getloadavg()[0]:.1f})")
    print("| seed | n tasks | candidates | cells solved | regions | bounds | stop cell | T | L | time s | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        scen = scenario_from_map(movingai_map(name), preset_params("paper", {"M": preset_params("paper").M * M_factor}), seed)
        res, cpu = timed_solve(scen, seed)
        rows.append({"seed": seed, "time_s": res.solve_time_s, "cpu_s": cpu})
        print(f"| {seed} | {scen.n_tasks} | {res.n_candidates} | {res.n_solves} | {res.n_regions} | {res.n_bounds} "
              f"| {res.stop_cell or 'q0'} | {res.t_stop} | {res.L:.6g} | {res.solve_time_s:.1f} | {cpu:.1f} |", flush=True)
    print(f"\nmedian {statistics.median(r['time_s'] for r in rows):.1f} s wall, {statistics.median(r['cpu_s'] for r in rows):.1f} s CPU "
          f"per mission (target <= 60 s), load now {os.getloadavg()[0]:.1f}\n")
    return rows


def coarse_part(seeds, G, M_factor) -> list[dict]:
    rows = []
    print(f"coarsened paper grid {G} x {G} (cells of {10000 / G:g} m), M x {M_factor:g}: search vs brute-force scan, both with best "
          f"(load {os.getloadavg()[0]:.1f})")
    print("| seed | candidates | search solves | search s | search CPU s | scan s | scan CPU s | ratio | CPU ratio | search L | scan L | same |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        scen = scenario(seed, G, M_factor)
        res, cpu = timed_solve(scen, seed)
        t0, cpu0 = time.perf_counter(), time.process_time()
        L, index, values = gs.brute_force(scen, seed=seed)
        scan_s, scan_cpu = time.perf_counter() - t0, time.process_time() - cpu0
        got = -1 if res.stop_cell is None else res.stop_cell[0] * scen.grid.height + res.stop_cell[1]
        same = res.L == L and (got == index or values[got] == L)
        rows.append({"seed": seed, "same": same, "ratio": scan_s / res.solve_time_s})
        print(f"| {seed} | {res.n_candidates} | {res.n_solves} | {res.solve_time_s:.1f} | {cpu:.1f} | {scan_s:.1f} | {scan_cpu:.1f} "
              f"| {scan_s / res.solve_time_s:.1f} | {scan_cpu / cpu:.1f} "
              f"| {res.L:.10g} | {L:.10g} | {'yes' if same else 'NO'} |", flush=True)
    print(f"\nsame answer on {sum(r['same'] for r in rows)}/{len(rows)}; median speed-up {statistics.median(r['ratio'] for r in rows):.1f}x; "
          f"load now {os.getloadavg()[0]:.1f}\n")
    return rows


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description="global stop benchmark: 100 x 100 search, and search vs brute force on a coarse grid")
    ap.add_argument("--missions", type=int, default=5)
    ap.add_argument("--coarse-missions", type=int, default=5)
    ap.add_argument("--coarse-G", type=int, default=10)
    ap.add_argument("--M-factor", type=float, default=1.0, help="M = preset M times this")
    ap.add_argument("--map", default="Boston_0_256", help="shipped Moving AI map used as the city")
    ap.add_argument("--map-missions", type=int, default=3)
    ap.add_argument("--part", choices=("paper", "coarse", "map", "all"), default="all")
    args = ap.parse_args(argv)
    if args.part in ("paper", "all"):
        paper_part(range(args.missions), args.M_factor)
    if args.part in ("coarse", "all"):
        coarse_part(range(args.coarse_missions), args.coarse_G, args.M_factor)
    if args.part in ("map", "all"):
        map_part(args.map, range(args.map_missions), args.M_factor)


if __name__ == "__main__":
    main()
