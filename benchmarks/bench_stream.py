"""Benchmark the certified hindsight optimum of a stream (docs/model.md section 11,
``formulations.stream.hindsight``).

Targets (issue "a stream of batches"):

- ``paper`` preset, H = 30 epochs: the hindsight optimum certified (gap <= 1e-3) within
  10 minutes of wall time on 2 cores, median over 5 seeds; printed per seed with the nodes
  solved against the nodes reachable and the ratio to the named peer: the exhaustive
  dynamic programme over every node, estimated as reachable nodes x this run's median
  node solve CPU time (not run: at H = 30 it is 15,000 ``best`` solves);
- H = 100: the certified gap reached at a 10-minute limit.

Seeds 100 and up (the tests use seeds below 20). Every time is printed as wall seconds and
CPU seconds (this process's, plus each node solve's own CPU time in the ``--jobs``
workers); on a shared machine the wall time mostly measures the load. The load
(``os.getloadavg``) is printed with the numbers; compare ratios and CPU, not wall seconds.

Run: ``python benchmarks/bench_stream.py [--seeds 100,101,102,103,104] [--epochs 30]
[--long-epochs 100] [--long-seeds 100] [--limit 600] [--jobs 2] [--flight-model paper]
[--part short|long|all]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from formulations.core.scenario import generate, preset_params
from formulations.core.termination import Termination
from formulations.stream import hindsight
from formulations.stream.model import Stream
from formulations.stream.nodes import Nodes

TARGET_S = 600.0


def run(seed: int, epochs: int, jobs: int, flight_model: str, time_limit: float | None) -> dict:
    """One hindsight search on the ``paper`` scenario of ``seed``: its result, wall and CPU seconds."""
    scen = generate(preset_params("paper", {"flight_model": flight_model}), seed, preset="paper")
    stream = Stream(scen, epochs)
    nodes = Nodes(stream, "best", seed=0, jobs=jobs)
    cpu, wall = time.process_time(), time.perf_counter()
    res = hindsight.solve(stream, nodes, settings=hindsight.HindsightSettings(termination=Termination(time_limit=time_limit)))
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    node_cpu = statistics.median(v.cpu_s for v in nodes.known.values())
    cpu += sum(v.cpu_s for v in nodes.known.values()) if jobs > 1 else 0.0
    return {"seed": seed, "res": res, "wall": wall, "cpu": cpu, "node_cpu": node_cpu,
            "exhaustive_cpu": res.n_reachable * node_cpu,
            "load": os.getloadavg()[0]}


def table(rows: list[dict]) -> None:
    print("| seed | status | J | lower bound | gap | nodes solved | reachable | % | wall s | CPU s | node CPU s | est. exhaustive CPU s | CPU ratio | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        res = r["res"]
        gap = "-" if res.gap is None else f"{res.gap:.2e}"
        J = "-" if res.J is None else f"{res.J:.6f}"
        print(f"| {r['seed']} | {res.status} | {J} | {res.lower_bound:.6f} | {gap} | {res.n_solved} | {res.n_reachable} "
              f"| {100 * res.n_solved / res.n_reachable:.2f} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['node_cpu']:.2f} "
              f"| {r['exhaustive_cpu']:.0f} | {r['exhaustive_cpu'] / r['cpu']:.0f} | {r['load']:.1f} |", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="100,101,102,103,104")
    ap.add_argument("--epochs", type=int, default=30)
    ap.add_argument("--long-epochs", type=int, default=100)
    ap.add_argument("--long-seeds", default="100")
    ap.add_argument("--limit", type=float, default=TARGET_S, help="time limit of the long streams (s)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--flight-model", default="paper")
    ap.add_argument("--part", default="all", choices=("short", "long", "all"))
    args = ap.parse_args(argv)
    if args.part in ("short", "all"):
        print(f"paper preset, H = {args.epochs}, {args.flight_model} flight, best at every node, {args.jobs} workers "
              f"(load {os.getloadavg()[0]:.1f})")
        rows = [run(int(s), args.epochs, args.jobs, args.flight_model, None) for s in args.seeds.split(",")]
        table(rows)
        certified = sum(r["res"].gap is not None and r["res"].status == "optimal" for r in rows)
        median = statistics.median(r["wall"] for r in rows)
        cpu = statistics.median(r["cpu"] for r in rows)
        print(f"\nmedian {median:.1f} s wall (target <= {TARGET_S:.0f} s: {median / TARGET_S:.2f} of it), {cpu:.1f} s CPU "
              f"(main and workers; {cpu / 2 / TARGET_S:.2f} of the target on 2 idle cores), certified gap <= 1e-3 on "
              f"{certified}/{len(rows)}, median CPU ratio to the exhaustive DP "
              f"{statistics.median(r['exhaustive_cpu'] / r['cpu'] for r in rows):.0f}x, load now {os.getloadavg()[0]:.1f}\n")
    if args.part in ("long", "all"):
        print(f"paper preset, H = {args.long_epochs}, {args.flight_model} flight, limit {args.limit:g} s, "
              f"{args.jobs} workers (load {os.getloadavg()[0]:.1f})")
        table([run(int(s), args.long_epochs, args.jobs, args.flight_model, args.limit) for s in args.long_seeds.split(",")])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
