"""Fig. 4: assignment of 9 tasks by Algorithm 1 in the ``partial`` variant (site fractions).

PSO with ``partial=True`` (docs/model.md section 5) on scenario 0, with the UAV over the MD
from which the most tasks are in range (at the UAV start most tasks cannot offload, and
a bar chart of forced local tasks says nothing); the first 9 tasks that can offload there
(then others, if fewer), labelled "j-i" (the i-th task of MD j, 1-based as in the paper),
each a stacked bar of its MD / UAV / DC fractions. The partial optimum equals the integer
one (docs/formulations.md): the mixed bars are PSO's answer, not the optimum's.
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
    write_csv,
)
from formulations.core.model import SITES, links

NAME = "fig4"
TITLE = "Fig. 4: assignments of 9 tasks (partial variant of PSO)"
N_TASKS = 9


def busiest_position(scen) -> np.ndarray:
    """The MD position from which the most tasks can offload."""
    counts = [links(scen, q).can_offload[scen.task_md].sum() for q in scen.mds]
    return scen.mds[int(np.argmax(counts))]


def shown_tasks(scen, q) -> np.ndarray:
    """Indices of the (up to) 9 tasks drawn: offloadable ones at q first, in batch order."""
    can = links(scen, q).can_offload[scen.task_md]
    return np.concatenate([np.flatnonzero(can), np.flatnonzero(~can)])[:N_TASKS]


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    spec = ctx.spec(0)
    q = busiest_position(spec.build())
    plan.add({"run": 0}, "solve", "pso", spec, where={"at": q.tolist()}, settings={"partial": True})
    return plan


def task_labels(task_md) -> list[str]:
    """"j-i": the i-th task (1-based) of MD j (1-based), in batch order."""
    seen: dict[int, int] = {}
    labels = []
    for j in task_md:
        seen[int(j)] = seen.get(int(j), 0) + 1
        labels.append(f"{int(j) + 1}-{seen[int(j)]}")
    return labels


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    found = joined(plan, rows)
    if not found:
        return not_available(NAME, TITLE, {"no finished run"})
    (_, o), = found
    run = plan.items[0][1]
    scen = run.scenario.build()
    shown = shown_tasks(scen, np.asarray(run.where["at"]))
    frac = np.asarray(o["decision"]["site"], dtype=float).reshape(-1, 3)[shown]
    labels = [task_labels(scen.task_md)[i] for i in shown]
    table = [(lab, int(scen.task_md[i]) + 1, scen.s[i] / 1e6, *frac[k]) for k, (i, lab) in enumerate(zip(shown, labels))]
    csv_name = write_csv(out / "fig4_assignment.csv", ("task", "md", "s_mbit", *(f"frac_{s}" for s in SITES)), table)
    fig, ax = figure()
    bottom = np.zeros(len(labels))
    for k, (site, colour) in enumerate(zip(SITES, ("tab:green", "tab:orange", "tab:blue"))):
        ax.bar(labels, frac[:, k], bottom=bottom, color=colour, label=site)
        bottom += frac[:, k]
    ax.set_xlabel("task (MD-index)")
    ax.set_ylabel("fraction executed at")
    ax.set_title(TITLE)
    ax.legend(title="executed at", loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    png = save(fig, out / "fig4_assignment.png", ctx.image_format)
    share = {site: float(frac[:, k].mean()) for k, site in enumerate(SITES)} if len(frac) else {}
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], tables={"fig4_mean_fractions": share},
                        notes=[f"{len(labels)} tasks of scenario 0 (n = {scen.n_tasks}) with the UAV at "
                               f"{np.round(run.where['at'], 1).tolist()}, objective {o['objective']:.6g}"])


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
