"""Benchmark the global stop (docs/model.md section 9, ``formulations.mission.global_stop``).

Targets (issue "certified best stop point anywhere in the city"):

- ``paper`` preset, 100 x 100 grid: median <= 30 s per mission on 2 cores, at most 5 % of
  the free cells solved; printed per mission with the regions bounded and the speed-up over
  the scan, estimated as candidates x the time of one ``best`` solve at the stop;
- the same answer as the brute-force scan of every reachable free cell with ``best``
  (``global_stop.brute_force``, the named peer) on ``paper`` missions on a coarsened grid
  (``--coarse-G``, same S, obstacle counts scaled by ``(G / 100)^2``), with the time ratio.

Run: ``python benchmarks/bench_global.py [--missions 5] [--coarse-missions 5] [--coarse-G 10]
[--M-factor 1] [--part paper|coarse|both]``. The machine is shared: the load (``os.getloadavg``)
is printed with the numbers; compare ratios, not seconds.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from formulations.core.scenario import generate, preset_params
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
    print("| seed | n tasks | candidates | cells solved | % | regions | bounds | stop cell | T | L | lower bound | time s | est. scan s | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        scen = scenario(seed, 100, M_factor)
        res = gs.solve(scen, rng=seed)
        frac = 100 * res.n_solves / res.n_candidates
        scan_s = res.n_candidates * leaf_time(scen, res.stop, seed)
        rows.append({"seed": seed, "time_s": res.solve_time_s, "frac": frac, "ratio": scan_s / res.solve_time_s})
        print(f"| {seed} | {scen.n_tasks} | {res.n_candidates} | {res.n_solves} | {frac:.2f} | {res.n_regions} | {res.n_bounds} "
              f"| {res.stop_cell or 'q0'} | {res.t_stop} | {res.L:.6g} | {res.lower_bound:.6g} | {res.solve_time_s:.1f} "
              f"| {scan_s:.0f} | {scan_s / res.solve_time_s:.0f} |", flush=True)
    times = [r["time_s"] for r in rows]
    print(f"\nmedian {statistics.median(times):.1f} s per mission (target <= 30 s), max cells solved {max(r['frac'] for r in rows):.2f} % "
          f"(target <= 5 %), median estimated speed-up over the scan {statistics.median(r['ratio'] for r in rows):.0f}x, "
          f"load now {os.getloadavg()[0]:.1f}\n")
    return rows


def coarse_part(seeds, G, M_factor) -> list[dict]:
    rows = []
    print(f"coarsened paper grid {G} x {G} (cells of {10000 / G:g} m), M x {M_factor:g}: search vs brute-force scan, both with best "
          f"(load {os.getloadavg()[0]:.1f})")
    print("| seed | candidates | search solves | search s | scan s | ratio | search L | scan L | same |")
    print("|---|---|---|---|---|---|---|---|---|")
    for seed in seeds:
        scen = scenario(seed, G, M_factor)
        res = gs.solve(scen, rng=seed)
        t0 = time.perf_counter()
        L, index, values = gs.brute_force(scen, rng=seed)
        scan_s = time.perf_counter() - t0
        got = -1 if res.stop_cell is None else res.stop_cell[0] * scen.grid.height + res.stop_cell[1]
        same = res.L == L and (got == index or values[got] == L)
        rows.append({"seed": seed, "same": same, "ratio": scan_s / res.solve_time_s})
        print(f"| {seed} | {res.n_candidates} | {res.n_solves} | {res.solve_time_s:.1f} | {scan_s:.1f} | {scan_s / res.solve_time_s:.1f} "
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
    ap.add_argument("--part", choices=("paper", "coarse", "both"), default="both")
    args = ap.parse_args(argv)
    if args.part in ("paper", "both"):
        paper_part(range(args.missions), args.M_factor)
    if args.part in ("coarse", "both"):
        coarse_part(range(args.coarse_missions), args.coarse_G, args.M_factor)


if __name__ == "__main__":
    main()
