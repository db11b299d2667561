"""Ours: every method's distance to a proven lower bound on S*(q) (not in the paper).

Every scenario r at the UAV start: RAN, GA, PSO, CA, NLP (CasADi + IPOPT), exact and best
solve the batch; the lower bound LB is ``best``'s certified ``lower_bound`` (or, if best
is missing, the relaxation's, ``formulations.assignment.relax``). The gap is ``(S - LB) / LB``; a
negative gap beyond rounding would be a bug (``lb_violations`` counts them).

Outside methods join the comparison through the context (``Context.methods`` replaces
``METHODS``, ``Context.extra_methods`` adds to them; ``uavfog reproduce --methods`` and
``--extra-method``, docs/plugins.md); the bound is computed whichever methods are compared.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import (
    FigureResult,
    Plan,
    figure,
    joined,
    not_available,
    save,
    spread,
    write_csv,
)
from formulations.core.result import ANSWER_STATUSES

NAME = "gap"
TITLE = "Gap of every method to the certified lower bound"
METHODS = ("ran", "ga", "pso", "ca", "nlp", "exact", "best")
BOUNDS = ("best", "relax")
#: Relative slack of the invariant S >= LB (the bounds carry their own safety margins).
TOL = 1e-7


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for r in range(ctx.profile.runs):
        for m in dict.fromkeys(ctx.compared(METHODS) + ("relax",)):
            plan.add({"run": r}, "solve", m, ctx.spec(r))
    return plan


def gaps(plan: Plan, rows: dict) -> tuple[dict, dict, list]:
    """``(run -> method -> objective, run -> lower bound, violations)``."""
    compared = plan.ctx.compared(METHODS)
    obj: dict = {}
    for tags, o in joined(plan, rows):
        r, m = tags["run"], tags["method"]
        if m in compared and o.get("objective") is not None and o.get("status") in ANSWER_STATUSES:
            obj.setdefault(r, {})[m] = o["objective"]
    lb = {r: next(v[b] for b in BOUNDS if b in v) for r, v in _bound_rows(plan, rows).items()}
    violations = [(r, m, s, lb[r]) for r, ms in obj.items() if r in lb for m, s in ms.items() if s < lb[r] - TOL * abs(lb[r])]
    return obj, lb, violations


def _bound_rows(plan: Plan, rows: dict) -> dict:
    """``run -> bound method -> lower bound`` of the finished bound runs."""
    lbs: dict = {}
    for tags, o in joined(plan, rows):
        if tags["method"] in BOUNDS and o.get("lower_bound") is not None:
            lbs.setdefault(tags["run"], {})[tags["method"]] = o["lower_bound"]
    return lbs


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    obj, lb, violations = gaps(plan, rows)
    if not lb:
        return not_available(NAME, TITLE, plan.missing or {"no certified lower bound"})
    table = [(r, m, s, lb.get(r), (s - lb[r]) / lb[r] if r in lb else None) for r, ms in sorted(obj.items()) for m, s in ms.items()]
    csv_name = write_csv(out / "fig_gap.csv", ("run", "method", "objective", "lower_bound", "gap"), table)
    present = [m for m in plan.ctx.compared(METHODS) if any(m in ms for ms in obj.values())]
    per = {m: [(ms[m] - lb[r]) / lb[r] for r, ms in obj.items() if m in ms and r in lb] for m in present}
    fig, ax = figure()
    ax.boxplot([np.maximum(per[m], 1e-9) for m in present], tick_labels=[m.upper() for m in present])
    ax.set_yscale("log")
    ax.set_ylabel("(S - LB) / LB")
    ax.set_title(TITLE)
    png = save(fig, out / "fig_gap.png")
    bound = next(b for b in BOUNDS if any(b in v for v in _bound_rows(plan, rows).values()))
    notes = [f"lower bound from {bound}"] + [f"not available: {m}" for m in sorted(plan.missing)]
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], notes=notes,
                        tables={"gap": {m: spread(v) for m, v in per.items()}, "lb_violations": violations,
                                "lower_bound_source": bound})


if __name__ == "__main__":
    from compare.figures import main

    raise SystemExit(main(NAME))
