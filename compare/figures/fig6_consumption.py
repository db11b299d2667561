"""Fig. 6: total consumption of RAN, GA, PSO, CA and TDO across slots.

Along the straight path from the UAV start to the target MD (``formulations.mission.tdo.slot_positions``,
docs/model.md section 7), ``profile.slots`` evenly spaced slots t (from 0 to T_end) of every
scenario, at the preset's (calibrated) M; RAN, GA, PSO and CA solve the batch at ``q(t)``
and give ``S(q(t))`` (left) and each method's cost of stopping at t,
``L(t) = S(q(t)) + eps t E_u`` (right, ``formulations.mission.tdo.stop_cost``). TDO is the
mission's stop ``t* = argmin_t S_CA(q(t)) + eps t E_u`` (``compare.figures.stop_numbers``).
Every value is divided by its run's ``L_CA(0)`` (CA's cost at the start, the same for all
methods of a run; TDO's by its own mission's ``L(0)``), and the figure draws per method the
median over runs with the quartile band, and TDO's stop as the median
``(t*/T_end, L(t*)/L(0))`` with the quartiles of both as bars (and the median stop
fraction as a vertical line on both panels). The x axis is the slot's share of the path,
t / T_end; the CSV has every run's raw and relative values.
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


COLOURS = {"ran": "tab:gray", "ga": "tab:blue", "pso": "tab:orange", "ca": "tab:green"}


def relative(values: dict, reference: dict) -> dict:
    """``(run, k, method) -> value / reference[run]`` (the run's CA cost at the start, slot 0)."""
    return {key: v / reference[key[0]] for key, v in values.items()
            if v is not None and reference.get(key[0])}


def quartile_curves(values: dict, ks: list, method: str) -> np.ndarray:
    """``(3, len(ks))``: q25, median, q75 over runs of ``method`` at each slot index (nan where none)."""
    out = np.full((3, len(ks)), np.nan)
    for i, k in enumerate(ks):
        v = [x for (r, k2, m), x in values.items() if k2 == k and m == method]
        if v:
            out[:, i] = np.percentile(v, [25, 50, 75])
    return out


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    from formulations.mission.tdo import stop_cost

    drawn = {tags["method"] for tags, _ in plan.items if "mission" not in tags}
    if drawn != set(METHODS):
        return not_available(NAME, TITLE, plan.missing or {"no runs"})
    # the slots' own scenarios (the preset's L): the missions fly on profile.mission_L slots
    scen = {tags["run"]: run.scenario.build() for tags, run in plan.items if "mission" not in tags}
    S, L, tdo, slot_rows = {}, {}, [], []
    for tags, o in joined(plan, rows):
        if "mission" in tags:
            tdo.append((tags["run"], stop_numbers(o)))
            continue
        key = (tags["run"], tags["k"], tags["method"])
        S[key] = o["objective"]
        L[key] = None if o["objective"] is None else stop_cost(scen[tags["run"]], o["objective"], tags["t"])
        slot_rows.append((key, tags["t"], tags["T_end"]))
    L0 = {r: L[(r, k, m)] for (r, k, m) in L if k == 0 and m == "ca" and L[(r, k, m)] is not None}
    S_rel, L_rel = relative(S, L0), relative(L, L0)
    table = [(r, k, t, T_end, m, S[(r, k, m)], L[(r, k, m)], L0.get(r), S_rel.get((r, k, m)), L_rel.get((r, k, m)))
             for (r, k, m), t, T_end in slot_rows]
    table += [(r, "", stop.t_stop, stop.T_end, "tdo", "", stop.L, stop.L_start, "", stop.L / stop.L_start)
              for r, stop in tdo if stop.L_start]
    csv_name = write_csv(out / "fig6_consumption.csv",
                         ("run", "slot_index", "t", "T_end", "method", "S", "L", "L0_ca", "S_rel", "L_rel"), table)
    ks = sorted({k for _, k, _ in S})
    x = np.linspace(0, 1, len(ks))
    n_runs = len(L0)
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharey=False)
    panels = ((axes[0], S_rel, "S(q(t)) / L_CA(0): batch cost at slot t"),
              (axes[1], L_rel, "L(t) / L_CA(0), L(t) = S(q(t)) + eps t E_u"))
    stops = np.array([(stop.stop_fraction, stop.L / stop.L_start) for _, stop in tdo if stop.L_start]).reshape(-1, 2)
    for ax, values, label in panels:
        for m in METHODS:
            q = quartile_curves(values, ks, m)
            ax.fill_between(x, q[0], q[2], color=COLOURS[m], alpha=0.18, lw=0)
            ax.plot(x, q[1], marker="o", ms=4, color=COLOURS[m], label=f"{m.upper()} median")
        if len(stops):
            ax.axvline(np.median(stops[:, 0]), color="k", ls=":", lw=1, label="TDO stop: median t*/T_end")
        ax.set_xlabel("slot t / T_end along the straight path")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if len(stops):
        med = np.median(stops, axis=0)
        q25, q75 = np.percentile(stops, 25, axis=0), np.percentile(stops, 75, axis=0)
        axes[1].errorbar([med[0]], [med[1]], xerr=[[med[0] - q25[0]], [q75[0] - med[0]]],
                         yerr=[[med[1] - q25[1]], [q75[1] - med[1]]], fmt="D", color="k", ms=7, capsize=4, zorder=4,
                         label=f"TDO stop (CA, exact search): median (t*/T_end, L(t*)/L(0)), bars: quartiles (n={len(stops)})")
    handles, labels = axes[1].get_legend_handles_labels()
    handles.append(Patch(color="0.5", alpha=0.3))
    labels.append(f"band: quartiles over {n_runs} runs")
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8, frameon=False)
    fig.suptitle(f"{TITLE} (relative to CA's cost at the start of each run)")
    png = save(fig, out / "fig6_consumption.png", ctx.image_format, rect=(0, 0.1, 1, 1))
    claims = {}
    for ref in ("ga", "pso"):
        red = [reduction(S[(r, k, ref)], S[(r, k, "ca")]) for (r, k, m) in S if m == ref and (r, k, "ca") in S
               and S[(r, k, ref)] is not None and S[(r, k, "ca")] is not None]
        claims[f"ca_vs_{ref}"] = spread(red)
    notes = [] if tdo else ["TDO stop not drawn: " + (", ".join(sorted(plan.missing)) or "no finished mission")]
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], claims={"ca": claims}, notes=notes)


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
