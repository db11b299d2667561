"""Benchmark ``best`` on a fleet (docs/model.md section 12, docs/formulations.md section 9).

Target (issue "a fleet: several UAVs serve one batch"): on the ``paper`` preset with U = 4
UAVs at their starts, ``best`` is certified (relative gap ``<= 1e-3``) in at most U times
the time it takes on the same seed with the first UAV alone (the named peer, measured in
the same run). Printed per seed: the batch, both times (wall and this process's CPU
seconds, ``time.process_time``), their ratio, both certified gaps and objectives (the fleet's
is at most the one UAV's: more UAVs never cost more), and the medians.

The seeds start at 900000, far from those of the tests (hypothesis draws 0 to 10,000,
the parametrized tests use 0 to 200). Every solve runs once to compile the kernels first.

Run: ``python benchmarks/bench_fleet.py [--seeds 5] [--first 900000] [--uavs 4]``. The
machine is shared: the load (``os.getloadavg``) is printed with the numbers; compare
ratios, not seconds.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from formulations import registry
from formulations.core.scenario import generate, preset_params

#: The certified relative gap ``best`` must reach.
TARGET_GAP = 1e-3


def timed_best(scen):
    """``best`` at the starts: its result, wall seconds and CPU seconds."""
    spec = registry.get("assignment", "best")
    wall, cpu = time.perf_counter(), time.process_time()
    result = spec.entry(scen, at=None, settings=None, rng=0)
    return result, time.perf_counter() - wall, time.process_time() - cpu


def gap(result) -> float:
    return (result.objective - result.lower_bound) / result.lower_bound


def run(seeds: int, first: int, uavs: int) -> list[dict]:
    timed_best(generate(preset_params("paper", {"n_uav": uavs}), first - 1, preset="paper"))  # compile once
    rows = []
    for seed in range(first, first + seeds):
        one = generate(preset_params("paper"), seed, preset="paper")
        fleet = generate(preset_params("paper", {"n_uav": uavs}), seed, preset="paper")
        r1, w1, c1 = timed_best(one)
        rU, wU, cU = timed_best(fleet)
        row = {"seed": seed, "tasks": one.n_tasks, "wall_1": w1, "wall_U": wU, "cpu_1": c1, "cpu_U": cU,
               "gap_1": gap(r1), "gap_U": gap(rU), "S_1": r1.objective, "S_U": rU.objective,
               "status_U": rU.status, "load": os.getloadavg()[0]}
        rows.append(row)
        print(f"seed {seed}: {row['tasks']} tasks; U=1 {w1:.2f} s wall ({c1:.2f} s CPU), U={uavs} {wU:.2f} s wall "
              f"({cU:.2f} s CPU), CPU ratio {cU / c1:.2f} (target <= {uavs}); gap U=1 {row['gap_1']:.2e}, "
              f"U={uavs} {row['gap_U']:.2e} ({rU.status}); S U=1 {r1.objective:.6g}, U={uavs} {rU.objective:.6g}; "
              f"load {row['load']:.1f}", flush=True)
    return rows


def summary(rows: list[dict], uavs: int) -> str:
    ratio_cpu = statistics.median(r["cpu_U"] / r["cpu_1"] for r in rows)
    ratio_wall = statistics.median(r["wall_U"] / r["wall_1"] for r in rows)
    certified = sum(r["gap_U"] <= TARGET_GAP for r in rows)
    cheaper = sum(r["S_U"] <= r["S_1"] * (1 + 1e-9) for r in rows)
    return (f"U={uavs} against U=1 over {len(rows)} seeds: median CPU ratio {ratio_cpu:.2f}, wall ratio "
            f"{ratio_wall:.2f} (target <= {uavs}); median CPU s U=1 {statistics.median(r['cpu_1'] for r in rows):.2f}, "
            f"U={uavs} {statistics.median(r['cpu_U'] for r in rows):.2f}; certified (gap <= {TARGET_GAP:g}) "
            f"{certified}/{len(rows)}, max gap {max(r['gap_U'] for r in rows):.2e}; S_U <= S_1 on {cheaper}/{len(rows)}; "
            f"load {min(r['load'] for r in rows):.1f}-{max(r['load'] for r in rows):.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first", type=int, default=900_000)
    ap.add_argument("--uavs", type=int, default=4)
    args = ap.parse_args()
    print(summary(run(args.seeds, args.first, args.uavs), args.uavs))


if __name__ == "__main__":
    main()
