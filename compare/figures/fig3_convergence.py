"""Fig. 3: convergence of PSO (Algorithm 1) and GA, best objective S per iteration.

Each run solves scenario r at the UAV start with PSO and with GA (their default
termination: improvement below xi = 0.01 for ``patience`` iterations). The curve is the
best objective after each iteration divided by the run's final value, averaged over runs
(a finished run keeps its final value). Claim (paper section V-B-1): PSO converges in
about 25 iterations, GA in about 35. Ours: ``iterations`` (when the termination rule
stopped) and ``converged_at`` (the first iteration within xi of the run's final value).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import (
    FigureResult,
    Plan,
    figure,
    not_available,
    save,
    spread,
    write_csv,
)

NAME = "fig3"
TITLE = "Fig. 3: convergence of PSO and GA"
METHODS = ("pso", "ga")


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for r in range(ctx.profile.runs):
        for m in METHODS:
            plan.add({"run": r}, "solve", m, ctx.spec(r))
    return plan


def converged_at(history, xi: float) -> int:
    """First iteration k (from 1) with ``history[k-1] - history[-1] < xi``."""
    h = np.asarray(history, dtype=float)
    return int(np.argmax(h - h[-1] < xi)) + 1


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    data = {m: [] for m in METHODS}
    table = []
    for tags, run in plan.items:
        if run.key not in rows:
            continue
        o, xi = rows[run.key]["outputs"], run.settings["termination"]["xi"]
        h = o["history"]
        data[tags["method"]].append((tags["run"], h, o["iterations"], converged_at(h, xi)))
        table += [(tags["run"], tags["method"], k + 1, v, v / h[-1]) for k, v in enumerate(h)]
    csv_name = write_csv(out / "fig3_convergence.csv", ("run", "method", "iteration", "best_objective", "relative"), table)
    fig, ax = figure()
    for m, colour in zip(METHODS, ("tab:red", "tab:blue")):
        if not data[m]:
            continue
        width = max(len(h) for _, h, _, _ in data[m])
        rel = np.array([np.pad(np.asarray(h) / h[-1], (0, width - len(h)), mode="edge") for _, h, _, _ in data[m]])
        for i, row in enumerate(rel):
            ax.plot(np.arange(1, width + 1), row, color=colour, alpha=0.15, lw=0.7, label=f"{m.upper()}: one run" if i == 0 else None)
        ax.plot(np.arange(1, width + 1), rel.mean(axis=0), color=colour, lw=2, label=f"{m.upper()} (mean of {len(rel)})")
    ax.set_xlabel("iteration")
    ax.set_ylabel("best S / final S")
    ax.set_title(TITLE)
    ax.legend()
    png = save(fig, out / "fig3_convergence.png", ctx.image_format)
    ours = {m: {"iterations": spread([d[2] for d in data[m]]), "converged_at": spread([d[3] for d in data[m]])} for m in METHODS}
    finals = {m: {r: h[-1] for r, h, _, _ in data[m]} for m in METHODS}
    common = sorted(set(finals["pso"]) & set(finals["ga"]))
    ours["final_pso_over_ga"] = spread([finals["pso"][r] / finals["ga"][r] for r in common])
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], claims={"convergence": ours})


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
