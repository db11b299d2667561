"""Benchmark the certified global placement of a fleet (docs/model.md section 13).

Targets: U = 2 and U = 3 on the ``paper`` preset certified (relative gap ``<= 1e-3``) within
60 s of wall time on 2 cores, median over 5 seeds; U = 4 reports its certified gap when a
120 s limit cuts it. Printed per run: the batch, the wall and CPU seconds, the status and
certified gap, the tuples solved against the tuples that exist (the brute-force count, the
named peer: the scan solves every one) and their ratio, the products bounded; then the
medians per U.

The seeds start at 910000, far from those of the tests (0 to 200). One solve of the seed
before them compiles the kernels first.

Run: ``python benchmarks/bench_fleet_stop.py [--uavs 2 3] [--seeds 5] [--first 910000]
[--limit 60]``. The machine is shared: the load (``os.getloadavg``) is printed with the
numbers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from formulations.core.scenario import generate, preset_params
from formulations.core.termination import with_time_limit
from formulations.mission import fleet_stop
from formulations.mission.global_stop import GlobalSettings

#: The certified relative gap of the target.
TARGET_GAP = 1e-3


def certified_gap(res) -> float:
    return (res.L - res.lower_bound) / res.lower_bound if res.lower_bound > 0 else float("inf")


def timed(scen, limit: float):
    wall, cpu = time.perf_counter(), time.process_time()
    res = fleet_stop.solve(scen, settings=with_time_limit(GlobalSettings(), limit), seed=0)
    return res, time.perf_counter() - wall, time.process_time() - cpu


def run(uavs: int, seeds: int, first: int, limit: float) -> list[dict]:
    rows = []
    for seed in range(first, first + seeds):
        scen = generate(preset_params("paper", {"n_uav": uavs}), seed, preset="paper")
        res, wall, cpu = timed(scen, limit)
        row = {"U": uavs, "seed": seed, "tasks": scen.n_tasks, "wall": wall, "cpu": cpu, "status": res.status,
               "gap": certified_gap(res), "solves": res.n_solves, "tuples": res.n_tuples, "products": res.n_products,
               "load": os.getloadavg()[0]}
        rows.append(row)
        print(f"U={uavs} seed {seed}: {scen.n_tasks} tasks; {wall:.1f} s wall ({cpu:.1f} s CPU), {res.status}, "
              f"certified gap {row['gap']:.2e}; {res.n_solves} of {res.n_tuples:.3g} tuples solved "
              f"(share {res.n_solves / res.n_tuples:.2e}, brute-force count / solves {res.n_tuples / res.n_solves:.3g}), "
              f"{res.n_products} products; load {row['load']:.1f}", flush=True)
    return rows


def summary(rows: list[dict]) -> str:
    def median(key):
        return statistics.median(r[key] for r in rows)

    certified = sum(r["gap"] <= TARGET_GAP and r["status"] != "time_limit" for r in rows)
    loads = [r["load"] for r in rows]
    return "; ".join([
        f"U={rows[0]['U']} over {len(rows)} seeds: median wall {median('wall'):.1f} s (max {max(r['wall'] for r in rows):.1f}, target <= 60 s)",
        f"median CPU {median('cpu'):.1f} s",
        f"certified {certified}/{len(rows)}, max gap {max(r['gap'] for r in rows):.2e}",
        f"median tuples solved {median('solves'):.0f} of {median('tuples'):.3g}",
        f"load {min(loads):.1f}-{max(loads):.1f}"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--uavs", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first", type=int, default=910_000)
    ap.add_argument("--limit", type=float, default=60.0, help="time limit per run, s (120 for U = 4)")
    args = ap.parse_args()
    timed(generate(preset_params("paper", {"n_uav": 2}), args.first - 1, preset="paper"), 5.0)  # compile once
    for uavs in args.uavs:
        print(summary(run(uavs, args.seeds, args.first, args.limit)), flush=True)


if __name__ == "__main__":
    main()
