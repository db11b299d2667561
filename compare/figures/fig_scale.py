"""Ours: how every method's time and gap grow with the batch (not in the paper).

Batches of K MDs (``K`` in ``SIZES[profile]``, a few scenarios each, ``R_comm = 8000`` m so
that most MDs are in range and the UAV's and the DC's budgets bind) at the UAV start:
RAN, GA, PSO, CA, NLP, the relaxation, exact and best solve each batch. The gap of a
method is ``(S - LB) / LB`` with LB the largest certified ``lower_bound`` among relax,
exact and best on that batch. Times are the methods' own ``solve_time_s``; peak memory
needs a fresh process per run and is measured by ``benchmarks/bench_scale.py``, which
runs the same batches (``batches``). ``summary.json`` gets the spreads as the tables
``scale_solve_time_s`` and ``scale_gap`` (method -> K -> spread).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import FigureResult, Plan, figure, joined, not_available, save, spread, write_csv
from formulations.core.result import ANSWER_STATUSES

NAME = "scale"
TITLE = "Time and gap to the certified bound vs batch size (R_comm = 8000 m)"
METHODS = ("ran", "ga", "pso", "ca", "nlp", "relax", "exact", "best")
BOUNDS = ("relax", "exact", "best")
R_COMM = 8000.0
#: Profile -> (batch sizes K, scenarios per size).
SIZES = {"tiny": ((3, 6), 1), "quick": ((50, 100, 200), 2), "full": ((50, 100, 200, 500, 1000), 5)}


def batches(ctx) -> list[tuple[int, int, object]]:
    """``(K, r, spec)`` of every batch: scenario r of the sweep with ``K`` MDs and ``R_COMM``."""
    sizes, n = SIZES[ctx.profile.name]
    return [(k, r, ctx.spec(r, K=k, R_comm=R_COMM)) for k in sizes for r in range(n)]


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for k, r, spec in batches(ctx):
        for m in METHODS:
            plan.add({"K": k, "run": r}, "solve", m, spec)
    return plan


def lower_bounds(items) -> dict:
    """``(K, run) -> LB``: the largest certified lower bound of the bounding methods."""
    lbs: dict = {}
    for tags, o in items:
        if tags["method"] in BOUNDS and o.get("lower_bound") is not None:
            key = (tags["K"], tags["run"])
            lbs[key] = max(lbs.get(key, -np.inf), o["lower_bound"])
    return lbs


def table(items) -> list[tuple]:
    """Rows ``(K, run, method, status, objective, lower_bound, gap, solve_time_s, iterations, stop_reason)``."""
    lbs = lower_bounds(items)
    out = []
    for tags, o in items:
        key = (tags["K"], tags["run"])
        s, lb = o.get("objective"), lbs.get(key)
        ok = s is not None and o.get("status") in ANSWER_STATUSES and lb is not None
        out.append((*key, tags["method"], o.get("status"), s, lb, (s - lb) / lb if ok else None,
                    o.get("solve_time_s"), o.get("iterations"), (o.get("info") or {}).get("stop_reason")))
    return sorted(out, key=lambda row: (row[0], row[1], METHODS.index(row[2]) if row[2] in METHODS else 99))


def by_method_and_size(rows, column: int) -> dict:
    """``method -> K -> spread`` of one column of ``table``."""
    out: dict = {}
    for row in rows:
        out.setdefault(row[2], {}).setdefault(row[0], []).append(row[column])
    return {m: {k: spread(v) for k, v in sorted(ks.items())} for m, ks in out.items()}


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if all(f"formulations.assignment.{b} missing" in plan.missing for b in BOUNDS):
        return not_available(NAME, TITLE, plan.missing)
    data = table(joined(plan, rows))
    header = ("K", "run", "method", "status", "objective", "lower_bound", "gap", "solve_time_s", "iterations", "stop_reason")
    csv_name = write_csv(out / "fig_scale.csv", header, data)
    times, gaps = by_method_and_size(data, 7), by_method_and_size(data, 6)
    fig, ax = figure()
    fig.set_size_inches(10.0, 4.2)
    ax.remove()
    ax_t, ax_g = fig.subplots(1, 2)
    from matplotlib.ticker import NullLocator

    sizes = sorted({row[0] for row in data})
    for i, m in enumerate(METHODS):
        # distinct markers, and best dotted over exact: their gaps often coincide
        style = {"marker": "os^vDPX*"[i % 8], "ls": ":" if m == "best" else "-", "lw": 2.2 if m == "best" else 1.4}
        for axis, values, floor in ((ax_t, times, 1e-4), (ax_g, gaps, 1e-7)):
            ks = [k for k, sp in values.get(m, {}).items() if sp.get("n")]
            if ks:
                axis.plot(ks, [max(values[m][k]["median"], floor) for k in ks], label=m.upper(), **style)
    for axis, label in ((ax_t, "solve time, median (s)"), (ax_g, "(S - LB) / LB, median (1e-7 and below: solved)")):
        axis.set(xscale="log", yscale="log", xlabel="K (MDs)", ylabel=label)
        axis.set_xticks(sizes, [str(k) for k in sizes])
        axis.xaxis.set_minor_locator(NullLocator())
        axis.grid(alpha=0.3)
    ax_t.legend(fontsize=7, ncol=2)
    fig.suptitle(TITLE, fontsize=10)
    png = save(fig, out / "fig_scale.png", ctx.image_format)
    notes = [f"K in {SIZES[ctx.profile.name][0]}, {SIZES[ctx.profile.name][1]} scenarios each, R_comm = {R_COMM:g} m; "
             "LB = max lower_bound of relax, exact, best; peak memory: benchmarks/bench_scale.py"]
    notes += [f"not available: {m}" for m in sorted(plan.missing)]
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], notes=notes,
                        tables={"scale_solve_time_s": _keyed(times), "scale_gap": _keyed(gaps)})


def _keyed(values: dict) -> dict:
    """JSON-friendly: sizes as strings."""
    return {m: {str(k): sp for k, sp in ks.items()} for m, ks in values.items()}


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
