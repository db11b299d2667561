"""Bounds benchmark: ``python benchmarks/bench_bounds.py [--batches 20] [--seed 0]``.

On ``--batches`` paper batches, each at a random UAV position (a free cell within R_comm of
at least one MD): the time of ``relax`` and ``exact``, exact's certified gap, and the gap
``(objective - lower_bound) / lower_bound`` of RAN, GA, PSO, CA (when present) and ``best``
against the best proven lower bound of the batch. Also the docs/model.md section 10 calibration
check: the share of the offloadable tasks (MD in range) per site in the exact optimum, for
batches with eps >= 0.3 and at least one offloadable task.
Prints a table (medians and maxima) on stdout.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from formulations import registry
from formulations.assignment import best, exact, relax  # noqa: E402
from formulations.core.model import links  # noqa: E402
from formulations.core.scenario import generate, preset_params  # noqa: E402


def position(scen, rng):
    """A random free-cell position within R_comm of at least one MD."""
    p = scen.params
    while True:
        q = rng.uniform(0, p.S, 2)
        if scen.grid.is_free(scen.grid.cell_of(q)) and np.any(np.hypot(*(scen.mds - q).T) <= p.R_comm):
            return q


def heuristics():
    """Every registered paper heuristic (formulations.registry)."""
    return {name: registry.load("assignment", name) for name in registry.names("assignment", capability="paper")}


def run(batches: int, seed: int, preset: str = "paper", overrides=None) -> dict:
    rng = np.random.default_rng(seed)
    methods = heuristics()
    rows = []
    shares = []
    for b in range(batches):
        scen = generate(preset_params(preset, overrides), seed * 1000 + b, preset=preset)
        q = position(scen, rng)
        r = relax.solve(scen, at=q)
        e = exact.solve(scen, at=q)
        bs = best.solve(scen, at=q, rng=b)
        lb = max(r.lower_bound, e.lower_bound, bs.lower_bound)
        row = {"n": scen.n_tasks, "offloadable": int(links(scen, q).can_offload[scen.task_md].sum()),
               "relax_s": r.solve_time_s, "exact_s": e.solve_time_s, "best_s": bs.solve_time_s,
               "exact_status": e.status, "gap_exact": (e.objective - e.lower_bound) / e.lower_bound,
               "gap_best": (bs.objective - lb) / lb}
        for name, mod in methods.items():
            res = mod.solve(scen, at=q, rng=b)
            row[f"gap_{name}"] = (res.objective - lb) / lb
        rows.append(row)
        can = links(scen, q).can_offload[scen.task_md]
        if scen.params.eps >= 0.3 and can.any():
            shares.append(np.bincount(e.decision.site[can], minlength=3) / can.sum())
        print(f"batch {b}: n={row['n']} offloadable={row['offloadable']} exact {e.status} "
              f"gap {row['gap_exact']:.2e}", file=sys.stderr)
    return {"rows": rows, "shares": np.array(shares), "methods": list(methods)}


def table(result: dict) -> str:
    rows = result["rows"]
    cols = ["relax_s", "exact_s", "best_s", "gap_exact", "gap_best"] + [f"gap_{m}" for m in result["methods"]]
    lines = [f"{'quantity':<12} {'median':>12} {'max':>12}"]
    for c in cols:
        v = np.array([r[c] for r in rows], dtype=float)
        unit = "s" if c.endswith("_s") else "%"
        scale = 1.0 if unit == "s" else 100.0
        lines.append(f"{c:<12} {np.median(v) * scale:>11.4g}{unit} {np.max(v) * scale:>11.4g}{unit}")
    status = {s: sum(r["exact_status"] == s for r in rows) for s in {r["exact_status"] for r in rows}}
    lines.append(f"exact status: {status}; tasks per batch median {np.median([r['n'] for r in rows]):.0f}, "
                 f"offloadable median {np.median([r['offloadable'] for r in rows]):.0f}")
    sh = result["shares"]
    if len(sh):
        lines.append(f"calibration (eps >= 0.3, {len(sh)} batches with offloadable tasks): share of the "
                     f"offloadable tasks MD/UAV/DC mean "
                     f"{sh.mean(0).round(3).tolist()}, batches where each site serves >= 1 task: "
                     f"MD {int((sh[:, 0] > 0).sum())}, UAV {int((sh[:, 1] > 0).sum())}, DC {int((sh[:, 2] > 0).sum())}")
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="preset override, e.g. R_comm=8000")
    args = ap.parse_args(argv)
    from compare.commands.scenario import parse_set_option
    print(table(run(args.batches, args.seed, overrides=parse_set_option(args.set) or None)))


if __name__ == "__main__":
    main()
