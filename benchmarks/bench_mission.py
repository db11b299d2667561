"""Benchmark the mission (docs/model.md section 7): the exact TDO search vs the paper's
every-slot scan (Algorithm 3) in the same run, and L of the paper's methods.

For each ``paper`` mission (seed s = 0..N-1, slot length ``--slot-L``):

- TDO vs scan: CA on the straight path, the same seed at every slot; reports assignment
  solves and wall time of both and checks that they return the same t* and L(t*);
- L of CA (straight, no TDO), TDO (straight + CA + TDO), ACO (ACO path + CA + TDO) and
  ours (exact grid path + ``best`` + TDO).

Run: ``python benchmarks/bench_mission.py [--missions 10] [--scan-missions 10] [--slot-L 1.0] [--jobs 2]``.
E_u = 0.5 M L v_max^2 scales with L and T_end with 1/L, so L(t) is (up to the rounding of
the last slot) the same physics at any slot length; the paper's 0.1 s makes the scan of
thousands of CA solves per mission very slow, hence the option.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor

from formulations.core.scenario import generate, preset_params
from formulations.mission import run as mission, tdo


def one(seed: int, slot_L: float, do_scan: bool) -> dict:
    scen = generate(preset_params("paper", {"L": slot_L}), seed, preset="paper")
    row = {"seed": seed, "n_tasks": scen.n_tasks, "eps": scen.params.eps}
    for name in ("ca", "tdo", "aco", "ours"):
        t0 = time.perf_counter()
        res = mission.run(scen, mission.METHODS[name], rng=seed)
        row[name] = {"L": res.stop.L, "t": res.stop.t_stop, "T_end": res.stop.T_end, "solves": res.stop.n_solves,
                     "time_s": time.perf_counter() - t0, "bounds": res.stop.n_bounds}
    if do_scan:
        t0 = time.perf_counter()
        res = mission.run(scen, mission.METHODS["tdo"], tdo_settings=tdo.TdoSettings(search="scan"), rng=seed)
        row["scan"] = {"L": res.stop.L, "t": res.stop.t_stop, "T_end": res.stop.T_end, "solves": res.stop.n_solves,
                       "time_s": time.perf_counter() - t0}
    return row


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description="mission benchmark: exact TDO vs every-slot scan")
    ap.add_argument("--missions", type=int, default=10)
    ap.add_argument("--scan-missions", type=int, default=10, help="missions that also run the every-slot scan")
    ap.add_argument("--slot-L", type=float, default=1.0, help="slot length L in s (paper: 0.1)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    args = ap.parse_args(argv)
    seeds = list(range(args.missions))
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(one, seeds, [args.slot_L] * len(seeds), [s < args.scan_missions for s in seeds]))
    print(f"paper missions, slot L = {args.slot_L} s ({10 * args.slot_L:g} m per slot at v_max = 10 m/s), CA per slot with the mission seed\n")
    print("| seed | T_end | scan t* | TDO t* | same | scan solves | TDO solves | fewer | scan s | TDO s | L CA | L TDO | L ACO | L ours |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        sc, td = r.get("scan"), r["tdo"]
        same = "-" if sc is None else ("yes" if (sc["t"], sc["L"]) == (td["t"], td["L"]) else "NO")
        fewer = "-" if sc is None else f"{sc['solves'] / td['solves']:.0f}x"
        cols = [r["seed"], td["T_end"], "-" if sc is None else sc["t"], td["t"], same,
                "-" if sc is None else sc["solves"], td["solves"], fewer,
                "-" if sc is None else f"{sc['time_s']:.0f}", f"{td['time_s']:.1f}",
                f"{r['ca']['L']:.4f}", f"{td['L']:.4f}", f"{r['aco']['L']:.4f}", f"{r['ours']['L']:.4f}"]
        print("| " + " | ".join(str(c) for c in cols) + " |")
    scanned = [r for r in rows if "scan" in r]
    if scanned:
        tot_scan = sum(r["scan"]["solves"] for r in scanned)
        tot_tdo = sum(r["tdo"]["solves"] for r in scanned)
        print(f"\ntotal over {len(scanned)} scanned missions: scan {tot_scan} solves / {sum(r['scan']['time_s'] for r in scanned):.0f} s, "
              f"TDO {tot_tdo} solves / {sum(r['tdo']['time_s'] for r in scanned):.0f} s ({tot_scan / tot_tdo:.0f}x fewer solves); "
              f"same t* and L in {sum((r['scan']['t'], r['scan']['L']) == (r['tdo']['t'], r['tdo']['L']) for r in scanned)}/{len(scanned)}")
    for name in ("ca", "tdo", "aco", "ours"):
        vals = sorted(r[name]["L"] for r in rows)
        print(f"median L {name}: {vals[len(vals) // 2]:.4f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return rows


if __name__ == "__main__":
    main()
