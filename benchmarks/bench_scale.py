"""Scale benchmark: ``python benchmarks/bench_scale.py [--quick] [--json FILE]``.

The batches of ``compare.figures.fig_scale`` (K in {50, 100, 200, 500, 1000} MDs, 5
scenarios each, ``R_comm = 8000`` m, at the UAV start; ``--quick``: K in {50, 100, 200} x 2):
RAN, GA, PSO, CA, NLP, relax, exact and best with their default settings, each run in a
fresh forked process, so its peak memory can be read: **peak memory = the rise of the
process's peak resident set size (Linux ``VmHWM``, reset through ``/proc/self/clear_refs``
before the call) over its size before the call**, i.e. everything the call touched,
including the C/C++ solvers' memory (HiGHS, IPOPT), which ``tracemalloc`` would miss.
Times are the methods' own ``solve_time_s``. The gap is ``(S - LB) / LB``, LB the largest
certified lower bound of relax, exact and best on the batch.

PSO's stop (``formulations.core.termination.Termination``: absolute xi = 0.01 over 5
iterations) is diagnosed by extra PSO runs per batch with the same seed: ``pso-100``
(xi = 0: all 100 iterations) and, with ``--long-pso``, ``pso-1000`` (xi = 0, 1000
iterations); their gaps show whether stopping later would help. ``--sizes`` and
``--scenarios`` shrink the grid (e.g. one scenario per size on a busy machine); ``--K``
replaces the profile's sizes (``--K 10000 --scenarios 1 --methods best``), and
``--cprofile N`` prints each run's N functions of largest cumulative time (where it goes). Targets: exact proves optimality at K = 1000 in
<= 10 s median with <= 1 GB; relax <= 2 s at K = 1000. Prints the table on stdout,
progress on stderr.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import multiprocessing
import os
import pstats
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from compare.figures import PROFILES, Context, fig_scale  # noqa: E402
from formulations import registry  # noqa: E402

#: Diagnostic PSO variants: name -> settings overrides.
PSO_VARIANTS = {"pso-100": {"termination": {"xi": 0.0}}}
#: With ``--long-pso`` also: 1000 iterations.
LONG_PSO = {"pso-1000": {"termination": {"xi": 0.0, "max_iterations": 1000}}}
#: ``--cprofile N``: functions of largest cumulative time printed per run (0: not profiled).
PROFILE_TOP = 0


def _status_kb(field: str) -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"{field} not in /proc/self/status")


def measure(task: tuple) -> dict:
    """Run one method on one batch in this (fresh) process; its result, time and peak memory."""
    method, spec, seed, overrides = task
    base = registry.get("assignment", method.split("-")[0])
    settings = base.make_settings(overrides or {})
    module = base.load()
    scen = spec.build()
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")  # reset VmHWM to the current RSS
    before = _status_kb("VmRSS")
    profiler = cProfile.Profile() if PROFILE_TOP else None
    if profiler:
        profiler.enable()
    res = module.solve(scen, settings=settings, rng=seed)
    peak = _status_kb("VmHWM")
    if profiler:
        profiler.disable()
        text = io.StringIO()
        pstats.Stats(profiler, stream=text).sort_stats("cumulative").print_stats(PROFILE_TOP)
        print(f"{method} on {scen.n_tasks} tasks:\n{text.getvalue()}", file=sys.stderr, flush=True)
    return {"method": method, "status": res.status, "objective": res.objective, "lower_bound": res.lower_bound,
            "solve_time_s": res.solve_time_s, "peak_mb": (peak - before) / 1024, "iterations": res.iterations,
            "stop_reason": (res.info or {}).get("stop_reason"), "n_tasks": scen.n_tasks}


def run(profile: str, methods, variants: dict, sizes=None, scenarios=None, k_values=None) -> list[dict]:
    ctx = Context(profile=PROFILES[profile])
    batches = fig_scale.batches(ctx) if k_values is None else [
        (k, r, ctx.spec(r, K=k, R_comm=fig_scale.R_COMM)) for k in k_values for r in range(scenarios or 1)]
    tasks = []
    for k, r, spec in batches:
        if (sizes and k not in sizes) or (scenarios is not None and r >= scenarios):
            continue
        for m in methods:
            tasks.append(((k, r), (m, spec, r, None)))
        if "pso" in methods:
            tasks += [((k, r), (name, spec, r, term)) for name, term in variants.items()]
    rows = []
    with multiprocessing.get_context("fork").Pool(1, maxtasksperchild=1) as pool:
        for n, ((k, r), task) in enumerate(tasks):
            out = pool.apply(measure, (task,))
            rows.append({"K": k, "run": r, **out})
            print(f"[{n + 1}/{len(tasks)}] K={k} run={r} {out['method']}: {out['status']} S={out['objective']} "
                  f"{out['solve_time_s']:.2f} s {out['peak_mb']:.0f} MB", file=sys.stderr, flush=True)
    lbs: dict = {}
    for row in rows:
        if row["method"] in fig_scale.BOUNDS and row["lower_bound"] is not None:
            key = (row["K"], row["run"])
            lbs[key] = max(lbs.get(key, -np.inf), row["lower_bound"])
    for row in rows:
        lb = lbs.get((row["K"], row["run"]))
        row["gap"] = None if lb is None or row["objective"] is None else (row["objective"] - lb) / lb
    return rows


def table(rows: list[dict]) -> str:
    methods = list(dict.fromkeys(r["method"] for r in rows))
    sizes = sorted({r["K"] for r in rows})
    lines = [f"{'method':<9} {'K':>5} {'tasks':>6} {'time med s':>10} {'time max s':>10} {'peak med MB':>11} "
             f"{'peak max MB':>11} {'gap med %':>10} {'gap max %':>10}  status / stop"]
    for m in methods:
        for k in sizes:
            sel = [r for r in rows if r["method"] == m and r["K"] == k]
            if not sel:
                continue
            t = np.array([r["solve_time_s"] for r in sel])
            mem = np.array([r["peak_mb"] for r in sel])
            g = 100 * np.array([np.nan if r["gap"] is None else r["gap"] for r in sel])
            why = {}
            for r in sel:
                label = r["stop_reason"] or r["status"]
                why[label] = why.get(label, 0) + 1
            its = "" if sel[0]["iterations"] is None else f" it {int(np.median([r['iterations'] for r in sel]))}"
            lines.append(f"{m:<9} {k:>5} {int(np.median([r['n_tasks'] for r in sel])):>6} {np.median(t):>10.3f} {t.max():>10.3f} "
                         f"{np.median(mem):>11.0f} {mem.max():>11.0f} {np.nanmedian(g):>10.3f} {np.nanmax(g):>10.3f}  {why}{its}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="K in {50, 100, 200} x 2 scenarios")
    ap.add_argument("--methods", default=",".join(fig_scale.METHODS))
    ap.add_argument("--no-pso-variants", action="store_true", help="skip the PSO stop diagnosis")
    ap.add_argument("--long-pso", action="store_true", help="also run PSO for 1000 iterations")
    ap.add_argument("--sizes", help="comma-separated subset of the profile's K values")
    ap.add_argument("--scenarios", type=int, help="at most this many scenarios per K")
    ap.add_argument("--K", help="comma-separated K values instead of the profile's (e.g. 10000)")
    ap.add_argument("--cprofile", type=int, default=0, metavar="N", help="print each run's top N functions (cumulative)")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    global PROFILE_TOP
    PROFILE_TOP = args.cprofile
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs at the start", file=sys.stderr)
    variants = {} if args.no_pso_variants else {**PSO_VARIANTS, **(LONG_PSO if args.long_pso else {})}
    sizes = None if args.sizes is None else {int(k) for k in args.sizes.split(",")}
    k_values = None if args.K is None else [int(k) for k in args.K.split(",")]
    rows = run("quick" if args.quick else "full", args.methods.split(","), variants, sizes, args.scenarios, k_values)
    print(table(rows))
    print(f"load average {os.getloadavg()[0]:.1f} at the end")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
