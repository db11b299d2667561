"""Benchmark the exact TDO search (the staircase branch and bound, docs/tdo.md) against its
named peer, the paper's every-slot scan (Algorithm 3), in the same run.

For each ``paper`` mission (seed s = 0..N-1) at the calibrated M: CA on the straight path,
the same seed at every slot, slot length ``--slot-L`` (default 0.1 s, i.e. the model's 1 m
slots at v_max = 10 m/s). Prints per mission T_end, the range pieces, t* and L of both,
solves of both, time of both, and the solve ratio and time ratio (scan / search), with the
machine load. ``--ca-particles``/``--ca-iterations`` shrink CA's budget (the scan at 1 m
is thousands of CA solves per mission).

Run: ``python benchmarks/bench_mission.py [--missions 6] [--slot-L 0.1] [--jobs 2]``.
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


def one(seed: int, slot_L: float, ca_settings: dict) -> dict:
    scen = generate(preset_params("paper", {"L": slot_L}), seed, preset="paper")
    settings = registry.get("assignment", "ca").make_settings(ca_settings)
    row = {"seed": seed, "n_tasks": scen.n_tasks, "eps": scen.params.eps}
    for search in ("bound", "scan"):
        t0 = time.perf_counter()
        res = mission.run(scen, mission.METHODS["tdo"], tdo_settings=tdo.TdoSettings(search=search),
                          assign_settings=settings, rng=seed)
        row[search] = {**{k: v for k, v in res.to_json().items() if k != "decision"}, "time_s": time.perf_counter() - t0}
    return row


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description="exact TDO search vs the every-slot scan")
    ap.add_argument("--missions", type=int, default=6)
    ap.add_argument("--slot-L", type=float, default=0.1, help="slot length L in s (model: 0.1, 1 m per slot)")
    ap.add_argument("--ca-particles", type=int, default=None)
    ap.add_argument("--ca-iterations", type=int, default=None)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    args = ap.parse_args(argv)
    ca = {}
    if args.ca_particles:
        ca["n_particles"] = args.ca_particles
    if args.ca_iterations:
        ca["termination"] = {"max_iterations": args.ca_iterations}
    seeds = list(range(args.missions))
    load0 = os.getloadavg()[0]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(one, seeds, [args.slot_L] * len(seeds), [ca] * len(seeds)))
    print(f"paper missions at M = {preset_params('paper').M:g} kg, slot L = {args.slot_L} s "
          f"({10 * args.slot_L:g} m per slot), CA {ca or 'default settings'}; load {load0:.1f} -> {os.getloadavg()[0]:.1f}\n")
    print("| seed | T_end | pieces | scan t* | search t* | same | stop fraction | scan solves | search solves | "
          "solve ratio | scan s | search s | time ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        sc, se = r["scan"], r["bound"]
        same = "yes" if (sc["t_stop"], sc["L"]) == (se["t_stop"], se["L"]) else "NO"
        cols = [r["seed"], se["T_end"], se["n_pieces"], sc["t_stop"], se["t_stop"], same, f"{se['stop_fraction']:.3f}",
                sc["n_assignment_solves"], se["n_assignment_solves"],
                f"{sc['n_assignment_solves'] / se['n_assignment_solves']:.2f}", f"{sc['time_s']:.1f}",
                f"{se['time_s']:.1f}", f"{sc['time_s'] / se['time_s']:.2f}"]
        print("| " + " | ".join(str(c) for c in cols) + " |")
    print(f"\nmedian search time {statistics.median(r['bound']['time_s'] for r in rows):.1f} s, "
          f"scan {statistics.median(r['scan']['time_s'] for r in rows):.1f} s; same t* and L in "
          f"{sum((r['scan']['t_stop'], r['scan']['L']) == (r['bound']['t_stop'], r['bound']['L']) for r in rows)}/{len(rows)}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
