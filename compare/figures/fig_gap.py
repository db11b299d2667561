"""Ours: every method's distance to a proven lower bound on S*(q) (not in the paper).

Every scenario r at the UAV start: RAN, GA, PSO, CA, NLP (CasADi + IPOPT), exact and best
solve the batch; the lower bound LB is ``best``'s certified ``lower_bound`` (or, if best
is missing, the relaxation's, ``formulations.assignment.relax``). The gap is ``(S - LB) / LB``; a
negative gap beyond rounding would be a bug (``lb_violations`` counts them). The figure
draws the gaps from ``SOLVED`` up on a log axis and counts the runs below it as solved.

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
#: ``--methods`` replaces ``METHODS`` here (``Context.compared``) instead of filtering this figure.
COMPARES_CHOSEN_METHODS = True
#: Relative slack of the invariant S >= LB (the bounds carry their own safety margins).
TOL = 1e-7
#: A gap below this is "solved": the objective meets the bound within the solvers'
#: tolerance (10 x the MILP's relative gap ``mip_rel_gap = 1e-7`` of ``exact``); the figure
#: counts these instead of drawing them as values on its log axis.
SOLVED = 1e-6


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
    bounds = _bound_rows(plan, rows)
    source = {r: next(b for b in BOUNDS if b in v) for r, v in bounds.items()}
    table = [(r, m, s, lb.get(r), source.get(r), (s - lb[r]) / lb[r] if r in lb else None,
              r in lb and (s - lb[r]) / lb[r] < SOLVED) for r, ms in sorted(obj.items()) for m, s in ms.items()]
    csv_name = write_csv(out / "fig_gap.csv", ("run", "method", "objective", "lower_bound", "bound", "gap", "solved"), table)
    present = [m for m in plan.ctx.compared(METHODS) if any(m in ms for ms in obj.values())]
    per = {m: [(ms[m] - lb[r]) / lb[r] for r, ms in obj.items() if m in ms and r in lb] for m in present}
    bound = next(b for b in BOUNDS if b in source.values())
    png = _plot(per, present, bound, len(lb), out / "fig_gap.png", ctx.image_format)
    notes = [f"lower bound from {bound}"] + [f"not available: {m}" for m in sorted(plan.missing)]
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], notes=notes,
                        tables={"gap": {m: spread(v) for m, v in per.items()}, "lb_violations": violations,
                                "lower_bound_source": bound})


def _plot(per: dict, present: list, bound: str, n_runs: int, path: Path, image_format: str) -> str:
    """Boxes and dots of the gaps at or above ``SOLVED`` on a log axis; the solved runs as
    markers in a "solved" row under it (never as values), counted under each method."""
    fig, ax = figure()
    rng = np.random.default_rng(0)  # jitter of the dots only
    floor = SOLVED / 10
    labelled = set()

    def once(label):
        if label in labelled:
            return None
        labelled.add(label)
        return label

    ticks = []
    for i, m in enumerate(present):
        real = np.array([g for g in per[m] if g >= SOLVED])
        n_solved = len(per[m]) - len(real)
        if len(real):
            ax.boxplot(real, positions=[i], widths=0.5, showfliers=False, medianprops={"color": "tab:red"})
            ax.scatter(i + rng.uniform(-0.15, 0.15, len(real)), real, s=9, color="tab:blue", alpha=0.6, zorder=3,
                       label=once("gap of one run (box: quartiles, red: median)"))
        if n_solved:
            ax.scatter(i + rng.uniform(-0.15, 0.15, n_solved), np.full(n_solved, floor * 3), marker="v", s=14,
                       color="tab:green", zorder=3, label=once(f"solved: gap below {SOLVED:g} (solver tolerance)"))
        ticks.append(f"{m.upper()}\n{n_solved}/{len(per[m])} solved")
    ax.axhline(SOLVED, color="0.5", ls="--", lw=0.8)
    ax.set_yscale("log")
    ax.set_ylim(bottom=floor)
    ax.set_xticks(range(len(present)), ticks, fontsize=7)
    ax.set_xlim(-0.6, len(present) - 0.4)
    ax.set_ylabel(f"gap (S - LB) / LB, LB = {bound}'s certified bound")
    ax.set_title(f"Gap of every method to the certified lower bound of {bound} ({n_runs} runs)", fontsize=10)
    if labelled:
        ax.legend(fontsize=7, loc="upper right")
    return save(fig, path, image_format)


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
