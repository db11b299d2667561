"""Benchmark the exact TDO search (staircase branch and bound with CA replay, docs/tdo.md)
against its named peer, the paper's every-slot scan (Algorithm 3), in the same run.

For each ``paper`` mission (seed s = F..F+N-1, ``--first-seed`` F, default 0) at the calibrated M: CA (default settings) on
the straight path, the same seed at every slot, slot length ``--slot-L`` (default 0.1 s,
the model's 1 m slots at v_max = 10 m/s).

Phase 1 runs the searches one mission at a time, each on ``--search-jobs`` worker
processes (``TdoSettings.jobs``); phase 2 runs the scans, ``--jobs`` missions at a time
(one process each: the scan is the paper's sequential loop). Prints per mission T_end,
the range pieces, t* and L of both, the assignment solves of both, the slots the search
replayed, the times, the solve ratio and the time ratio (scan / search), and the machine
load before and after each phase. ``--no-scan`` skips phase 2 (then no ratios).

``--regimes`` runs the regimes of docs/model.md instead (MD layout uniform / clustered x link
model distance / blocked / nlos x flight model paper / rotary, ``all`` or a comma list such
as ``clustered/nlos/paper``): per regime the median search solves, replayed slots, median
and maximum wall seconds, median CPU seconds (this process and its workers, ``resource.getrusage``) over ``--missions``
missions, the ratio to the uniform/distance/paper median, and, on the first
``--scan-missions`` missions only (the scan is slow: thousands of CA solves), the scan's
solves and CPU seconds and whether both give the same t* and float L.

Run: ``python benchmarks/bench_mission.py [--missions 6] [--first-seed 0] [--slot-L 0.1] [--search-jobs 2] [--jobs 2]
[--regimes all --scan-missions 1]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import resource
import statistics
import time
from concurrent.futures import ProcessPoolExecutor

from formulations import registry
from formulations.core.scenario import generate, preset_params
from formulations.mission import run as mission, tdo
from formulations.mission.request import resolve_mission


REGIMES = tuple("/".join(r) for r in itertools.product(("uniform", "clustered"), ("distance", "blocked", "nlos"),
                                                         ("paper", "rotary")))
REFERENCE = "uniform/distance/paper"


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the search's workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def one(seed: int, slot_L: float, search: str, jobs: int, regime: str = REFERENCE) -> dict:
    """One mission with the given search in a regime ``layout/link/flight``; the mission JSON
    without the decision, plus wall and CPU time."""
    layout, link, flight_model = regime.split("/")
    overrides = {"L": slot_L, "md_layout": layout, "link_model": link, "flight_model": flight_model}
    scen = generate(preset_params("paper", overrides), seed, preset="paper")
    settings = registry.get("assignment", "ca").make_settings({})
    t0, cpu0 = time.perf_counter(), _cpu()
    request = resolve_mission(scen, "tdo", stop_options=tdo.TdoSettings(search=search, jobs=jobs),
                              assign_options=settings, seed=seed)
    res = mission.run(request)
    row = {k: v for k, v in res.to_json().items() if k != "decision"}
    return {**row, "time_s": time.perf_counter() - t0, "cpu_s": _cpu() - cpu0, "n_tasks": scen.n_tasks}


def regimes(names: list[str], args) -> list[dict]:
    """The regime table (module doc): searches one mission at a time, then the scans of the
    first ``args.scan_missions`` missions of every regime, ``args.jobs`` at a time."""
    seeds = list(range(args.first_seed, args.first_seed + args.missions))
    out = []
    for name in names:
        searches = [one(s, args.slot_L, "bound", args.search_jobs, name) for s in seeds]
        out.append({"regime": name, "searches": searches, "scans": [], "load": _load()})
        print(f"{name}: " + ", ".join(f"seed {s}: {r['n_assignment_solves']} solves, {r['time_s']:.1f} s, "
                                      f"{r['cpu_s']:.1f} s CPU" for s, r in zip(seeds, searches)), flush=True)
    scans = [(row, s) for row in out for s in seeds[:args.scan_missions]]
    with ProcessPoolExecutor(max(1, args.jobs)) as pool:  # every regime's scans in one pool
        for (row, s), scan in zip(scans, pool.map(one, [s for _, s in scans], [args.slot_L] * len(scans),
                                                   ["scan"] * len(scans), [1] * len(scans),
                                                   [row["regime"] for row, _ in scans])):
            row["scans"].append(scan)
            print(f"{row['regime']} seed {s} scan: {scan['n_assignment_solves']} solves, {scan['cpu_s']:.0f} s CPU",
                  flush=True)
    med = {r["regime"]: statistics.median(x["time_s"] for x in r["searches"]) for r in out}
    med_cpu = {r["regime"]: statistics.median(x["cpu_s"] for x in r["searches"]) for r in out}
    ref, ref_cpu = med.get(REFERENCE), med_cpu.get(REFERENCE)
    print(f"\nregimes at slot L = {args.slot_L} s, {args.missions} paper missions each (seeds {seeds[0]}-{seeds[-1]}), "
          f"searches on {args.search_jobs} "
          f"workers; scans of the first {args.scan_missions} missions\n")
    print("| regime | median solves | median replayed | median search s | max search s | median search CPU s | x uniform/distance/paper (wall, CPU) | "
          "scan solves / search solves | scan CPU s / search CPU s | same t* and L | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in out:
        se, sc = r["searches"], r["scans"]
        pairs = list(zip(sc, se))
        ratio = "-" if ref is None else f"{med[r['regime']] / ref:.1f}, {med_cpu[r['regime']] / ref_cpu:.1f}"
        same = f"{sum((a['t_stop'], a['L']) == (b['t_stop'], b['L']) for a, b in pairs)}/{len(pairs)}" if pairs else "-"
        solve_ratio = ", ".join(f"{a['n_assignment_solves']}/{b['n_assignment_solves']}" for a, b in pairs) or "-"
        cpu_ratio = ", ".join(f"{a['cpu_s'] / b['cpu_s']:.0f}" for a, b in pairs) or "-"
        print(f"| {r['regime']} | {statistics.median(x['n_assignment_solves'] for x in se):.0f} | "
              f"{statistics.median(x['n_replayed'] for x in se):.0f} | {med[r['regime']]:.1f} | "
              f"{max(x['time_s'] for x in se):.1f} | "
              f"{med_cpu[r['regime']]:.1f} | {ratio} | {solve_ratio} | {cpu_ratio} | {same} | "
              f"{r['load']:.1f} |")
    return out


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
    ap.add_argument("--first-seed", type=int, default=0, help="seed of the first mission (--regimes)")
    ap.add_argument("--slot-L", type=float, default=0.1, help="slot length L in s (model: 0.1, 1 m per slot)")
    ap.add_argument("--search-jobs", type=int, default=2, help="worker processes of each search")
    ap.add_argument("--jobs", type=int, default=2, help="scans run at the same time")
    ap.add_argument("--no-scan", action="store_true", help="time the searches only")
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    ap.add_argument("--regimes", default=None, help="'all' or a comma list of layout/link/flight regimes")
    ap.add_argument("--scan-missions", type=int, default=1, help="missions per regime also scanned (--regimes)")
    args = ap.parse_args(argv)
    if args.regimes:
        names = list(REGIMES) if args.regimes == "all" else args.regimes.split(",")
        unknown = [n for n in names if n not in REGIMES]
        if unknown:
            ap.error(f"unknown regimes {unknown}; expected some of {', '.join(REGIMES)}")
        rows = regimes(names, args)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(rows, f, indent=1)
        return rows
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
