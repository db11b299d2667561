"""Fig. 8: relative reduction in the mission cost L vs RAN for CA, TDO and ACO, across eps.

Missions (docs/model.md section 7, ``compare.sweep`` kind ``mission``) on every scenario r,
at the preset's (calibrated) M: RAN, GA, PSO (straight path, stop at its end), CA
(straight path; stop at the end and TDO's stop, same seed) and ACO (the ACO path, TDO on
it). TDO's stop comes from the exact search of ``formulations.mission.tdo``
(on the profile's ``mission_L`` slots); every stop number is read by
``compare.figures.stop_numbers``. The figure shows
``(L_RAN - L_phi) / L_RAN`` for phi in CA (no TDO), TDO, ACO against the run's eps, with
means over eps bins. Claims (paper V-B-4/6): TDO reduces the total consumption by more
than 45 %; ACO saves up to 25.56 % vs CA and 57.47 % vs RAN. With each: the saving
against the better endpoint ``min(L(0), L(T_end))`` of the mission's own path and the
stop fraction ``t*/T_end`` (what the verdict of ``compare.report`` needs). How these
numbers move with M, the flight model, the MD layout and the link model: ``fig_mass``.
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
    reduction,
    save,
    spread,
    stop_numbers,
    write_csv,
)

NAME = "fig8"
TITLE = "Fig. 8: relative reduction in L vs RAN, across eps"
#: Base missions: name -> (assignment method, planner); RAN, GA, PSO stop at the end.
MISSIONS = {"ran": ("ran", "straight"), "ga": ("ga", "straight"), "pso": ("pso", "straight"),
            "tdo": ("ca", "straight"), "aco": ("ca", "aco")}
EPS_BINS = np.linspace(0.05, 1.0, 6)


def mission_where(name: str) -> dict:
    method, planner = MISSIONS[name]
    return {"planner": planner, "stop": "search" if name in ("tdo", "aco") else "end"}


def add_base_missions(plan: Plan, ctx, only=tuple(MISSIONS)) -> None:
    for r in range(ctx.profile.runs):
        for name in only:
            plan.add({"run": r, "mission": name}, "mission", MISSIONS[name][0], ctx.mission_spec(r), where=mission_where(name))


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    add_base_missions(plan, ctx)
    return plan


def mission_values(plan: Plan, rows: dict) -> dict:
    """``run -> {"ran", "ga", "pso": L at the end, "ca": CA's L at the straight path's end,
    "tdo", "aco": TDO's L on its path, "aco_end": L at the ACO path's end, "eps",
    "tdo_stop", "aco_stop": StopNumbers}``."""
    out: dict = {}
    eps = {tags["run"]: run.scenario for tags, run in plan.items}
    for tags, o in joined(plan, rows):
        v = out.setdefault(tags["run"], {"eps": eps[tags["run"]].build().params.eps})
        name = tags["mission"]
        if name in ("tdo", "aco"):
            stop = stop_numbers(o)
            v["ca" if name == "tdo" else "aco_end"], v[name], v[f"{name}_stop"] = stop.L_end, stop.L, stop
        else:
            v[name] = o["L"]
    return out


def pairs(values: dict, ref: str, method: str) -> list[float]:
    return [reduction(v[ref], v[method]) for v in values.values() if ref in v and method in v]


def stop_claims(values: dict, name: str) -> dict:
    """``<name>_vs_better_endpoint`` and ``<name>_stop_fraction`` spreads of TDO or ACO."""
    stops = [v[f"{name}_stop"] for v in values.values() if f"{name}_stop" in v]
    return {f"{name}_vs_better_endpoint": spread([s.saving_vs_better_endpoint() for s in stops]),
            f"{name}_stop_fraction": spread([s.stop_fraction for s in stops])}


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    values = mission_values(plan, rows)
    table = []
    for r, v in sorted(values.items()):
        table += [(r, v["eps"], m, v.get(m), reduction(v["ran"], v[m]) if "ran" in v and m in v else None)
                  for m in ("ran", "ga", "pso", "ca", "tdo", "aco", "aco_end")]
    csv_name = write_csv(out / "fig8_reduction.csv", ("run", "eps", "method", "L", "reduction_vs_ran"), table)
    fig, ax = figure()
    centres = (EPS_BINS[:-1] + EPS_BINS[1:]) / 2
    for m, colour in (("ca", "tab:green"), ("tdo", "tab:blue"), ("aco", "tab:red")):
        pts = np.array([(v["eps"], reduction(v["ran"], v[m])) for v in values.values() if "ran" in v and m in v]).reshape(-1, 2)
        name = {"ca": "CA", "tdo": "TDO", "aco": "ACO"}[m]
        ax.scatter(pts[:, 0], pts[:, 1], s=10, color=colour, alpha=0.4, label=f"{name}: one run")
        idx = np.clip(np.digitize(pts[:, 0], EPS_BINS) - 1, 0, len(centres) - 1)
        means = [pts[idx == b, 1].mean() if np.any(idx == b) else np.nan for b in range(len(centres))]
        ax.plot(centres, means, marker="o", color=colour, label=f"{name}: mean per eps bin")
    ax.set_xlabel("weight eps")
    ax.set_ylabel("(L_RAN - L) / L_RAN")
    ax.set_title(f"{TITLE} ({len(values)} runs)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    png = save(fig, out / "fig8_reduction.png", ctx.image_format)
    claims = {
        "tdo": {**{f"tdo_vs_{ref}": spread(pairs(values, ref, "tdo")) for ref in ("ca", "pso", "ga", "ran")},
                **stop_claims(values, "tdo")},
        "aco": {"aco_vs_ca": spread(pairs(values, "ca", "aco")), "aco_vs_ran": spread(pairs(values, "ran", "aco")),
                **stop_claims(values, "aco")},
    }
    violations = [r for r, v in values.items() if "tdo" in v and "ca" in v and v["tdo"] > v["ca"] * (1 + 1e-12)]
    slot = "the model's 1 m slots" if ctx.profile.mission_L is None else f"slots of {ctx.profile.mission_L:g} s"
    notes = [f"TDO/ACO stop: exact stop search (formulations.mission.tdo) on {slot}"]
    for m in ("tdo", "aco"):
        flown = claims[m][f"{m}_stop_fraction"]
        if flown.get("n"):
            notes.append(f"{m.upper()} stops after a median {100 * flown['median']:.1f} % of its path "
                         f"(q25 {100 * flown['q25']:.1f} %, q75 {100 * flown['q75']:.1f} %, max {100 * flown['max']:.1f} %)")
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], claims=claims, notes=notes,
                        tables={"tdo_above_ca_runs": violations})


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
