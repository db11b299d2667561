"""Ours: the cost of one batch against the size of the fleet (docs/model.md section 12).

Every scenario r of the profile, with U = 1, ..., 4 UAVs at their starts (the scenario
parameter ``n_uav``: the MDs, obstacles and tasks of a seed are the same for every U, and
the first UAV starts where the single one does): ``best`` (with its certified lower bound),
PSO, CA, GA and RAN solve the batch. Per method and U: the objective S relative to the
single UAV's certified answer ``S_best(U = 1)`` of the same scenario (the reference, 1 on
the plot) and the share of the batch's tasks offloaded (on a UAV, or via one to the DC).
The U = 1 runs are the gap figure's (the same scenario files, so the same run keys).

Every extra UAV can stay idle, so ``S*(U) <= S*(1)``: a certified lower bound with U UAVs
is never above any answer with the first UAV alone, nor above any method's answer with U
(``bound_violations`` lists the runs where one is, beyond ``TOL``: an invariant of the
report). ``best`` itself is certified within its gap, not optimal, so its objective with U
UAVs may sit above the single UAV's by at most that gap; ``above_single`` counts those runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import (FigureResult, Plan, answers_by_size, figure, not_available, per_size, save, size_axes, size_median, spread,
                             write_csv)

NAME = "fleet"
TITLE = "Cost of one batch against the fleet size"
SIZES = (1, 2, 3, 4)
METHODS = ("best", "pso", "ca", "ga", "ran")
#: The method whose answer with one UAV is the reference, and whose bound is drawn.
REFERENCE = "best"
#: Relative slack of the invariants (the bounds carry their own safety margins).
TOL = 1e-7


def fleet_spec(ctx, r: int, U: int):
    """Scenario r with ``U`` UAVs; one UAV is the scenario of every other figure (no override)."""
    return ctx.spec(r) if U == 1 else ctx.spec(r, n_uav=U)


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for r in range(ctx.profile.runs):
        for U in SIZES:
            spec = fleet_spec(ctx, r, U)
            for m in METHODS:
                plan.add({"run": r, "U": U}, "solve", m, spec)
    return plan


def offloaded_share(decision: dict) -> float:
    """The share of the tasks a decision does not run on their MD (integer sites)."""
    site = decision["site"]
    return float(np.mean([s != "MD" for s in site])) if site else 0.0


def collect(plan: Plan, rows: dict) -> dict:
    """``(run, U) -> method -> {"S", "share", "LB"}`` of the runs with an answer."""
    return answers_by_size(plan, rows, "method", "objective", lambda o: {
        "S": o["objective"], "share": offloaded_share(o["decision"]), "LB": o.get("lower_bound")})


def relative(values: dict) -> list[tuple]:
    """CSV rows ``(run, U, method, S, LB, share, S / S_best(1), LB / S_best(1))`` of every run
    whose scenario has the reference answer with one UAV."""
    table = []
    for (r, U), by_method in sorted(values.items()):
        single = values.get((r, 1), {}).get(REFERENCE)
        if single is None:
            continue
        ref = single["S"]
        for m, v in by_method.items():
            lb = v["LB"] if m == REFERENCE else None
            table.append((r, U, m, v["S"], lb, v["share"], v["S"] / ref, None if lb is None else lb / ref))
    return table


def bound_violations(values: dict) -> list[tuple]:
    """``(run, U, what)`` where the reference's certified bound with U UAVs lies above an
    answer with the first UAV alone or above another method's answer with U."""
    bad = []
    for (r, U), by_method in sorted(values.items()):
        lb = by_method.get(REFERENCE, {}).get("LB")
        if lb is None:
            continue
        against = {f"{m} with U = 1": v["S"] for m, v in values.get((r, 1), {}).items()}
        against.update({f"{m} with U = {U}": v["S"] for m, v in by_method.items()})
        bad += [(r, U, what) for what, S in against.items() if lb > S + TOL * abs(S)]
    return bad


def summarise(table: list[tuple]) -> dict:
    """``U -> method -> {"ratio", "share"[, "bound"]: spread}`` over runs."""
    def entry(m, mine):
        out = {"ratio": spread([row[6] for row in mine]), "share": spread([row[5] for row in mine])}
        if m == REFERENCE:
            out["bound"] = spread([row[7] for row in mine])
        return out

    return per_size(table, SIZES, METHODS, entry)


def above_single(table: list[tuple]) -> int:
    """Runs where the reference's answer with U > 1 UAVs costs more than with the first alone."""
    return sum(1 for row in table if row[1] > 1 and row[2] == REFERENCE and row[6] > 1 + TOL)


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    values = collect(plan, rows)
    table = relative(values)
    if not table:
        return not_available(NAME, TITLE, {f"no answer of {REFERENCE} with one UAV"})
    csv_name = write_csv(out / "fig_fleet.csv", ("run", "U", "method", "objective", "lower_bound", "offloaded_share",
                                                  "objective_over_single", "bound_over_single"), table)
    by_size = summarise(table)
    png = _plot(by_size, out / "fig_fleet.png", ctx.image_format)
    runs_used = len({row[0] for row in table})
    fleet = {"runs": runs_used, "sizes": list(SIZES), "reference": REFERENCE, "by_size": by_size,
             "above_single": above_single(table)}
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], tables={
        "fleet": fleet, "fleet_bound_violations": bound_violations(values)})


def _plot(by_size: dict, path: Path, image_format: str) -> str:
    fig, (cost, share) = figure(2, (11, 4.4))
    for m in METHODS:
        cost.plot(SIZES, [size_median(by_size, U, m, "ratio") for U in SIZES], marker="o", label=m.upper())
        share.plot(SIZES, [size_median(by_size, U, m, "share") for U in SIZES], marker="o", label=m.upper())
    cost.plot(SIZES, [size_median(by_size, U, REFERENCE, "bound") for U in SIZES], color="k", ls="--", marker="v",
              label=f"{REFERENCE}'s certified lower bound")
    cost.axhline(1.0, color="0.5", ls=":", label=f"one UAV, {REFERENCE} (the reference)")
    cost.set_ylabel(f"median S / S_{REFERENCE}(one UAV)")
    share.set_ylabel("median share of tasks offloaded")
    share.set_ylim(-0.02, 1.02)
    size_axes((cost, share), SIZES, "UAVs U (at their starts)")
    fig.suptitle(TITLE)
    return save(fig, path, image_format)


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
