"""Fig. 6: total consumption of RAN, GA, PSO, CA and TDO across slots.

Along the straight path from the UAV start to the target MD (``formulations.mission.tdo.slot_positions``,
docs/model.md section 7), ``profile.slots`` evenly spaced slots t (from 0 to T_end) of every
scenario, at the preset's (calibrated) M; RAN, GA, PSO and CA solve the batch at ``q(t)``
and give ``S(q(t))`` (left) and each method's cost of stopping at t,
``L(t) = S(q(t)) + eps t E_u`` (right, ``formulations.mission.tdo.stop_cost``). TDO is the
mission's stop ``t* = argmin_t S_CA(q(t)) + eps t E_u`` (``compare.figures.stop_numbers``):
each run's ``(t*/T_end, L(t*))`` is marked on the right, and the median stop fraction is
a vertical line on both panels. The x axis is the slot's share of the path, t / T_end.
Claim (paper V-B-4): CA reduces the total consumption by up to 30 % compared to GA and
PSO; ours: ``(S_GA - S_CA)/S_GA`` and ``(S_PSO - S_CA)/S_PSO`` over every (run, slot).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import (
    FigureResult,
    Plan,
    joined,
    not_available,
    reduction,
    save,
    spread,
    stop_numbers,
    write_csv,
)
from compare.figures.fig8_reduction import add_base_missions

NAME = "fig6"
TITLE = "Fig. 6: total consumption across slots"
METHODS = ("ran", "ga", "pso", "ca")


def slot_indices(T_end: int, n: int) -> list[int]:
    """``n`` evenly spaced slots 0 .. T_end (distinct)."""
    return sorted({round(v) for v in np.linspace(0, T_end, max(n, 2))})


def runs(ctx) -> Plan:
    from formulations.core.scenario import target_md

    plan = Plan(ctx)
    try:
        from formulations.mission.tdo import slot_positions
    except ModuleNotFoundError:
        plan.missing.add("formulations.mission.tdo missing")
        return plan
    for r in range(ctx.profile.runs):
        spec = ctx.spec(r)
        scen = spec.build()
        q = slot_positions(np.stack([scen.uav_start, scen.mds[target_md(scen)]]), scen.params.v_max, scen.params.L)
        T_end = len(q) - 1
        for k, t in enumerate(slot_indices(T_end, ctx.profile.slots)):
            for m in METHODS:
                plan.add({"run": r, "k": k, "t": t, "T_end": T_end}, "solve", m, spec, where={"at": q[t].tolist(), "slot": t})
    add_base_missions(plan, ctx, only=("tdo",))
    return plan


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    from formulations.mission.tdo import stop_cost

    drawn = {tags["method"] for tags, _ in plan.items if "mission" not in tags}
    if drawn != set(METHODS):
        return not_available(NAME, TITLE, plan.missing or {"no runs"})
    # the slots' own scenarios (the preset's L): the missions fly on profile.mission_L slots
    scen = {tags["run"]: run.scenario.build() for tags, run in plan.items if "mission" not in tags}
    S, L, table, tdo = {}, {}, [], []
    for tags, o in joined(plan, rows):
        if "mission" in tags:
            stop = stop_numbers(o)
            tdo.append(stop)
            table.append((tags["run"], "", stop.t_stop, stop.T_end, "tdo", "", stop.L))
            continue
        key = (tags["run"], tags["k"], tags["method"])
        S[key] = o["objective"]
        L[key] = None if o["objective"] is None else stop_cost(scen[tags["run"]], o["objective"], tags["t"])
        table.append((tags["run"], tags["k"], tags["t"], tags["T_end"], tags["method"], S[key], L[key]))
    csv_name = write_csv(out / "fig6_consumption.csv", ("run", "slot_index", "t", "T_end", "method", "S", "L"), table)
    ks = sorted({k for _, k, _ in S})
    x = np.linspace(0, 1, len(ks))
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2))
    for ax, values, label in ((axes[0], S, "S(q(t)): batch cost at slot t"), (axes[1], L, "L(t) = S(q(t)) + eps t E_u")):
        for m in METHODS:
            ys = [np.mean([v for (r, k2, m2), v in values.items() if k2 == k and m2 == m and v is not None] or [np.nan]) for k in ks]
            ax.plot(x, ys, marker="o", label=m.upper())
        if tdo:
            ax.axvline(np.median([t.stop_fraction for t in tdo]), color="k", ls=":", label="TDO stop (median t*/T_end)")
        ax.set_xlabel("slot t / T_end along the straight path")
        ax.set_ylabel(f"{label} (mean over runs)")
        ax.legend(fontsize=8)
    if tdo:
        axes[1].scatter([t.stop_fraction for t in tdo], [t.L for t in tdo], marker="x", color="k", zorder=3,
                        label="TDO: (t*/T_end, L(t*)) of each run")
        axes[1].legend(fontsize=8)
    fig.suptitle(TITLE)
    png = save(fig, out / "fig6_consumption.png")
    claims = {}
    for ref in ("ga", "pso"):
        red = [reduction(S[(r, k, ref)], S[(r, k, "ca")]) for (r, k, m) in S if m == ref and (r, k, "ca") in S
               and S[(r, k, ref)] is not None and S[(r, k, "ca")] is not None]
        claims[f"ca_vs_{ref}"] = spread(red)
    notes = [] if tdo else ["TDO line not drawn: " + (", ".join(sorted(plan.missing)) or "no finished mission")]
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], claims={"ca": claims}, notes=notes)


if __name__ == "__main__":
    from compare.figures import main

    raise SystemExit(main(NAME))
