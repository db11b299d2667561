"""Fig. 5: channels per task vs task size (CA's Gamma rule), for the batch closest to 36 tasks.

CA on every scenario at the UAV start; the figure shows the offloaded tasks' channels
``C_ij`` against ``s_ij`` (Mbit) for the run whose batch size is closest to 36 (the
paper's figure), the other runs light in the background, and the Gamma rule itself
(``heuristics.assignment.ca.gamma_channels``) for that batch as if all its tasks were offloaded: with
few offloaded tasks every one gets ``C_max`` (``m C_max <= N_c``), so the rule's shape
only shows when many tasks share the channels. That is no artefact of CA: a task's cost
falls as its channels grow, so where the budget is slack ``C_max`` is optimal for every
offloaded task (the exact optimum does the same); with the paper's preset (``N_c = 40``,
``C_max = 2.5``) at most 16 offloaded tasks all get ``C_max``, and a run offloads far fewer.
The figure draws ``C_max`` and says in how many runs the budget binds (``sum C = N_c``);
the channel regime figure (``fig_channel_regime``) varies ``N_c`` to where it binds. CSV:
every run's tasks, with both.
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
    write_csv,
)

NAME = "fig5"
TITLE = "Fig. 5: channel allocation vs task size (CA)"
TARGET_TASKS = 36


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for r in range(ctx.profile.runs):
        plan.add({"run": r}, "solve", "ca", ctx.spec(r))
    return plan


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    specs = {tags["run"]: run.scenario for tags, run in plan.items}
    from heuristics.assignment.ca import gamma_channels

    table, per_run, rule = [], {}, {}
    for tags, run in plan.items:
        if run.key not in rows:
            continue
        scen, d = specs[tags["run"]].build(), rows[run.key]["outputs"]["decision"]
        C = np.asarray(d["channels"], dtype=float)
        sites = d["site"]
        rule[tags["run"]] = gamma_channels(scen, np.ones((1, scen.n_tasks), dtype=bool),
                                           alpha=run.settings["alpha"], beta=run.settings["beta"])[0]
        per_run[tags["run"]] = (scen.s / 1e6, C, np.array([s != "MD" for s in sites], dtype=bool))
        table += [(tags["run"], i, scen.s[i] / 1e6, C[i], sites[i], rule[tags["run"]][i]) for i in range(scen.n_tasks)]
    if not per_run:
        return not_available(NAME, TITLE, {"no finished run"})
    csv_name = write_csv(out / "fig5_channels.csv", ("run", "task", "s_mbit", "channels", "site", "rule_all_offloaded"), table)
    shown = min(per_run, key=lambda r: (abs(len(per_run[r][0]) - TARGET_TASKS), r))
    fig, ax = figure()
    others = [r for r in per_run if r != shown]
    for r in others:
        s, C, off = per_run[r]
        ax.scatter(s[off], C[off], s=8, color="0.75",
                   label=f"CA, the other {len(others)} runs: offloaded tasks" if r == others[0] else None)
    s, C, off = per_run[shown]
    ax.scatter(s[off], C[off], s=22, color="tab:red", label=f"CA, run {shown}: {len(s)} tasks, {int(off.sum())} offloaded")
    ax.scatter(s, rule[shown], s=14, marker="x", color="tab:blue", label=f"Gamma rule, all {len(s)} tasks offloaded")
    params = specs[shown].build().params
    binding = _budget_binds(per_run, params.N_c)
    most = max(int(v[2].sum()) for v in per_run.values())
    ax.axhline(params.C_max, color="0.3", lw=0.8, ls=":",
               label=(f"C_max = {params.C_max:g}, each offloaded task's optimum while the budget N_c = {params.N_c:g} "
                      f"is slack:\nit binds in {binding} of {len(per_run)} runs (at most {most} tasks offloaded, "
                      f"{most} x {params.C_max:g} = {most * params.C_max:g} channels)"))
    ax.set_xlabel("task size s (Mbit)")
    ax.set_ylabel("channels C")
    ax.set_title(TITLE)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=1, frameon=False)
    png = save(fig, out / "fig5_channels.png", ctx.image_format)
    all_s = np.concatenate([v[0][v[2]] for v in per_run.values()])
    all_C = np.concatenate([v[1][v[2]] for v in per_run.values()])
    rho = float(np.corrcoef(all_s, all_C)[0, 1]) if len(all_s) > 2 and np.ptp(all_C) > 0 else None
    at_max = float(np.mean(np.isclose(all_C, params.C_max))) if len(all_C) else None
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], tables={"fig5": {
        "shown_run": shown, "n_tasks": len(s), "corr_size_channels": rho, "offloaded_share_at_C_max": at_max,
        "runs_budget_binds": binding, "most_offloaded": most}})


def _budget_binds(per_run: dict, n_c: float) -> int:
    """Runs whose channels use the whole budget (``sum C >= N_c (1 - 1e-6)``)."""
    return sum(bool(C[off].sum() >= n_c * (1 - 1e-6)) for _, C, off in per_run.values())


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
