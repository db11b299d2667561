"""Benchmark the exact TDO search (staircase branch and bound with CA replay, docs/tdo.md)
against its named peer, the paper's every-slot scan (Algorithm 3), in the same run.

For each ``paper`` mission (seed s = 0..N-1) at the calibrated M: CA (default settings) on
the straight path, the same seed at every slot, slot length ``--slot-L`` (default 0.1 s,
the model's 1 m slots at v_max = 10 m/s).

Phase 1 runs the searches one mission at a time, each on ``--search-jobs`` worker
processes (``TdoSettings.jobs``); phase 2 runs the scans, ``--jobs`` missions at a time
(one process each: the scan is the paper's sequential loop). Prints per mission T_end,
the range pieces, t* and L of both, the assignment solves of both, the slots the search
replayed, the times, the solve ratio and the time ratio (scan / search), and the machine
load before and after each phase. ``--no-scan`` skips phase 2 (then no ratios).

Run: ``python benchmarks/bench_mission.py [--missions 6] [--slot-L 0.1] [--search-jobs 2] [--jobs 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from formulations import registry
from formulations.core.scenario import generate, preset_params
from formulations.mission import run as mission, tdo


def one(seed: int, slot_L: float, search: str, jobs: int) -> dict:
    """One mission with the given search; the mission JSON without the decision, plus wall time."""
    scen = generate(preset_params("paper", {"L": slot_L}), seed, preset="paper")
    settings = registry.get("assignment", "ca").make_settings({})
    t0 = time.perf_counter()
    res = mission.run(scen, mission.METHODS["tdo"], settings=tdo.TdoSettings(search=search, jobs=jobs),
                      assign_settings=settings, rng=seed)
    row = {k: v for k, v in res.to_json().items() if k != "decision"}
    return {**row, "time_s": time.perf_counter() - t0, "n_tasks": scen.n_tasks}


def _load() -> float:
    return os.getloadavg()[0]


def machine_reference(repeats: int = 3) -> float:
    """Seconds of one fixed piece of work, best of ``repeats``: CA (default settings, seed 0)
    on paper mission 0 at the UAV start, in this process. Printed before and after each
    run, so times measured on a machine whose speed drifts can be compared."""
    scen = generate(preset_params("paper", {"L": 0.1}), 0, preset="paper")
    solve = registry.load("assignment", "ca").solve
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        solve(scen, rng=0)
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description="exact TDO search vs the every-slot scan")
    ap.add_argument("--missions", type=int, default=6)
    ap.add_argument("--slot-L", type=float, default=0.1, help="slot length L in s (model: 0.1, 1 m per slot)")
    ap.add_argument("--search-jobs", type=int, default=2, help="worker processes of each search")
    ap.add_argument("--jobs", type=int, default=2, help="scans run at the same time")
    ap.add_argument("--no-scan", action="store_true", help="time the searches only")
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    args = ap.parse_args(argv)
    seeds = list(range(args.missions))
    reference = [machine_reference()]
    loads = [_load()]
    rows = [{"seed": s, "search": one(s, args.slot_L, "bound", args.search_jobs)} for s in seeds]
    loads.append(_load())
    if not args.no_scan:
        with ProcessPoolExecutor(args.jobs) as pool:
            for row, scan in zip(rows, pool.map(one, seeds, [args.slot_L] * len(seeds), ["scan"] * len(seeds),
                                                [1] * len(seeds))):
                row["scan"] = scan
        loads.append(_load())
    reference.append(machine_reference())
    print(f"paper missions at M = {preset_params('paper').M:g} kg, slot L = {args.slot_L} s "
          f"({10 * args.slot_L:g} m per slot), CA default settings; searches on {args.search_jobs} workers, "
          f"one mission at a time; scans {args.jobs} at a time; load " + " -> ".join(f"{x:.1f}" for x in loads) + "\n")
    print("| seed | T_end | pieces | scan t* | search t* | same t* and L | stop fraction | scan solves | "
          "search solves | replayed slots | solve ratio | scan s | search s | time ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        se, sc = r["search"], r.get("scan")
        same = "-" if sc is None else ("yes" if (sc["t_stop"], sc["L"]) == (se["t_stop"], se["L"]) else "NO")
        cols = [r["seed"], se["T_end"], se["n_pieces"], sc["t_stop"] if sc else "-", se["t_stop"], same,
                f"{se['stop_fraction']:.3f}", sc["n_assignment_solves"] if sc else "-", se["n_assignment_solves"],
                se["n_replayed"], f"{sc['n_assignment_solves'] / se['n_assignment_solves']:.0f}" if sc else "-",
                f"{sc['time_s']:.0f}" if sc else "-", f"{se['time_s']:.1f}",
                f"{sc['time_s'] / se['time_s']:.0f}" if sc else "-"]
        print("| " + " | ".join(str(c) for c in cols) + " |")
    print(f"\nmedian search time {statistics.median(r['search']['time_s'] for r in rows):.1f} s; machine reference "
          f"(one CA solve, paper mission 0 at its start) {reference[0]:.3f} s before, {reference[1]:.3f} s after")
    if not args.no_scan:
        print(f"median scan time {statistics.median(r['scan']['time_s'] for r in rows):.0f} s; same t* and L in "
              f"{sum((r['scan']['t_stop'], r['scan']['L']) == (r['search']['t_stop'], r['search']['L']) for r in rows)}"
              f"/{len(rows)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
