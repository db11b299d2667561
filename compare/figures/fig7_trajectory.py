"""Fig. 7: a trajectory on the grid: ACO (Algorithm 2), the exact grid planner and OMPL.

Scenario 0: the three planners from the UAV start's cell to the target MD's cell
(docs/model.md section 7), drawn together over the obstacle cells, in cell units; the table
gives each path's trajectory value R (paper eq. 3) and the Euclidean lower bound
(``formulations.paths.euclid``) where available. The legend says what R is and which paths
are grid paths: ACO and the exact planner move between cell centres (the exact planner's R
is the least of every such path), OMPL flies any polyline that touches no blocked cell
(grid-free), so its R may be below the exact planner's; the Euclidean bound is below every
flyable path's R.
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
from formulations.core.scenario import target_md

NAME = "fig7"
TITLE = "Fig. 7: trajectory planning on the grid"
PLANNERS = ("aco", "exact", "ompl")
#: What each drawn path is (module doc): the grid paths, and OMPL's grid-free polyline.
PLANNER_LABELS = {"aco": "ACO, grid path", "exact": "exact planner, the least R\nof every grid path",
                  "ompl": "OMPL, grid-free polyline\n(may beat every grid path)"}


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for m in PLANNERS + ("euclid",):
        plan.add({"run": 0}, "plan", m, ctx.spec(0))
    return plan


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    drawn = [tags["method"] for tags, _ in plan.items if tags["method"] in PLANNERS]
    if not drawn:
        return not_available(NAME, TITLE, plan.missing or {"no planner"})
    scen = plan.items[0][1].scenario.build()
    a = scen.grid.cell
    fig, ax = figure()
    ax.imshow(scen.grid.blocked.T, origin="lower", cmap="Greys", extent=(0, scen.grid.width, 0, scen.grid.height),
              interpolation="nearest", vmin=0, vmax=1.5)
    table, values = [], {}
    style = {"aco": {"color": "tab:red", "lw": 3.5, "alpha": 0.6}, "exact": {"color": "tab:blue", "lw": 1.6, "ls": "--"},
             "ompl": {"color": "tab:green", "lw": 1.6}}
    bound = None
    for tags, o in joined(plan, rows):
        m = tags["method"]
        if m == "euclid":
            values[m] = {"lower_bound": o.get("lower_bound"), "length": o.get("length")}
            bound = o.get("lower_bound")
            continue
        pts = np.asarray(o["path"], dtype=float).reshape(-1, 2) / a
        table += [(m, i, x * a, y * a) for i, (x, y) in enumerate(pts)]
        values[m] = {"R": o.get("R"), "length": o.get("length"), "turns": o.get("turns"), "status": o.get("status")}
        if len(pts):
            ax.plot(pts[:, 0], pts[:, 1], **style[m], label=f"{PLANNER_LABELS[m]}: R = {o['R']:.2f}" if o.get("R") else m)
    start, goal = scen.uav_start / a, scen.mds[target_md(scen)] / a
    ax.plot(*start, "k^", label="UAV start")
    ax.plot(*goal, "k*", ms=10, label="target MD")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    ax.set_title(TITLE)
    from matplotlib.patches import Patch

    handles, labels = ax.get_legend_handles_labels()
    handles.append(Patch(color="0.45"))
    labels.append("obstacle cell")
    if bound is not None:
        handles.append(Patch(color="none"))
        labels.append(f"Euclidean lower bound on any\nflyable path's R: {bound:.2f}")
    ax.legend(handles, labels, fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False,
              title="R: trajectory value (paper eq. 3),\nlength plus turn cost, in cells", title_fontsize=8,
              alignment="left")
    png = save(fig, out / "fig7_trajectory.png", ctx.image_format)
    csv_name = write_csv(out / "fig7_trajectory.csv", ("planner", "vertex", "x_m", "y_m"), table)
    notes = [f"not available: {m}" for m in sorted(plan.missing)]
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], tables={"fig7_paths": values}, notes=notes)


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
