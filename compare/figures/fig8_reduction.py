"""Fig. 8: relative reduction in the mission cost L vs RAN for CA, TDO and ACO, across eps.

Missions (docs/model.md section 7, ``compare.sweep`` kind ``mission``) on every scenario r:
RAN, GA, PSO (straight path, stop at its end), CA (straight path; stop at the end and
TDO's stop, same seed) and ACO (the ACO path, TDO on it). TDO's stop comes from the
exact search of ``formulations.mission.tdo``; a TDO row's ``L_end`` is CA's cost (the same
seeded CA at the path's end). The figure shows
``(L_RAN - L_phi) / L_RAN`` for phi in CA (no TDO), TDO, ACO against the run's eps, with
means over eps bins. Claims (paper V-B-4/6): TDO reduces the total consumption by more
than 45 %; ACO saves up to 25.56 % vs CA and 57.47 % vs RAN.

M (UAV mass) is not given by the paper (docs/model.md section 7): on the first
``profile.sensitivity_runs`` scenarios, for the ``distance`` and ``blocked`` link models,
separate mission runs with the scenario override ``M = factor x M`` give the TDO and ACO
reductions: every factor of ``M_FACTORS`` under ``distance``, factor 1 under ``blocked``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import (
    M_FACTORS,
    FigureResult,
    Plan,
    figure,
    joined,
    not_available,
    reduction,
    save,
    spread,
    write_csv,
)

NAME = "fig8"
TITLE = "Fig. 8: relative reduction in L vs RAN, across eps"
#: Base missions: name -> (assignment method, planner); RAN, GA, PSO stop at the end.
MISSIONS = {"ran": ("ran", "straight"), "ga": ("ga", "straight"), "pso": ("pso", "straight"),
            "tdo": ("ca", "straight"), "aco": ("ca", "aco")}
LINK_MODELS = ("distance", "blocked")
EPS_BINS = np.linspace(0.05, 1.0, 6)


def mission_where(name: str) -> dict:
    method, planner = MISSIONS[name]
    return {"planner": planner, "stop": "tdo" if name in ("tdo", "aco") else "end"}


def add_base_missions(plan: Plan, ctx, only=tuple(MISSIONS)) -> None:
    for r in range(ctx.profile.runs):
        for name in only:
            plan.add({"run": r, "mission": name}, "mission", MISSIONS[name][0], ctx.mission_spec(r), where=mission_where(name))


def stops(outputs: dict) -> tuple[float, float, int, int]:
    """``(L at the path's end, TDO's L, TDO's t_stop, T_end)`` of a TDO mission row."""
    return outputs["L_end"], outputs["L"], outputs["t_stop"], outputs["T_end"]


def runs(ctx) -> Plan:
    from formulations.core.scenario import preset_params

    plan = Plan(ctx)
    add_base_missions(plan, ctx)
    M = preset_params(ctx.profile.preset).M
    for r in range(min(ctx.profile.sensitivity_runs, ctx.profile.runs)):
        for link in LINK_MODELS:
            for f in M_FACTORS if link == "distance" else (1.0,):
                spec = ctx.mission_spec(r, M=M * f, **({} if link == "distance" else {"link_model": link}))
                for name in ("ran", "tdo", "aco"):
                    plan.add({"run": r, "profile": name, "link": link, "factor": f}, "mission", MISSIONS[name][0], spec,
                             where=mission_where(name))
    return plan


def mission_values(plan: Plan, rows: dict) -> dict:
    """``run -> {"ran": L, "ga": L, "pso": L, "ca": L (end), "tdo": L, "aco": L, "aco_end": L, "eps": eps,
    "tdo_flown", "aco_flown": t_stop / T_end}``."""
    out: dict = {}
    eps = {tags["run"]: run.scenario for tags, run in plan.items}
    for tags, o in joined(plan, rows):
        if "mission" not in tags:
            continue
        v = out.setdefault(tags["run"], {"eps": eps[tags["run"]].build().params.eps})
        name = tags["mission"]
        if name in ("tdo", "aco"):
            L_end, L, t_stop, T_end = stops(o)
            v["ca" if name == "tdo" else "aco_end"], v[name] = L_end, L
            v[f"{name}_flown"] = t_stop / T_end if T_end else 0.0
        else:
            v[name] = o["L"]
    return out


def pairs(values: dict, ref: str, method: str) -> list[float]:
    return [reduction(v[ref], v[method]) for v in values.values() if ref in v and method in v]


def sensitivity(plan: Plan, rows: dict) -> dict:
    """``link -> factor -> {tdo_vs_ca, tdo_vs_ran, aco_vs_ca, aco_vs_ran, tdo_flown}`` spreads
    (mission runs at ``M`` times the factor)."""
    rows_by: dict = {}
    for tags, o in joined(plan, rows):
        if "profile" in tags:
            rows_by.setdefault((tags["link"], repr(float(tags["factor"]))), {}).setdefault(tags["run"], {})[tags["profile"]] = o
    table = {}
    for link in {k[0] for k in rows_by}:
        table[link] = {}
        for f in M_FACTORS:
            fk = repr(float(f))
            if (link, fk) not in rows_by:
                continue
            vals = {r: {"ran": p["ran"]["L"], "ca": p["tdo"]["L_end"], "tdo": p["tdo"]["L"], "aco": p["aco"]["L"],
                        "flown": p["tdo"]["stop_fraction"]}
                    for r, p in rows_by.get((link, fk), {}).items() if {"ran", "tdo", "aco"} <= set(p)}
            table[link][fk] = {"tdo_vs_ca": spread(pairs(vals, "ca", "tdo")), "tdo_vs_ran": spread(pairs(vals, "ran", "tdo")),
                               "aco_vs_ca": spread(pairs(vals, "ca", "aco")), "aco_vs_ran": spread(pairs(vals, "ran", "aco")),
                               "tdo_flown": spread([v["flown"] for v in vals.values()])}
    return table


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
        ax.scatter(pts[:, 0], pts[:, 1], s=10, color=colour, alpha=0.4)
        idx = np.clip(np.digitize(pts[:, 0], EPS_BINS) - 1, 0, len(centres) - 1)
        means = [pts[idx == b, 1].mean() if np.any(idx == b) else np.nan for b in range(len(centres))]
        ax.plot(centres, means, marker="o", color=colour, label={"ca": "CA", "tdo": "TDO", "aco": "ACO"}[m])
    ax.set_xlabel("weight eps")
    ax.set_ylabel("(L_RAN - L) / L_RAN")
    ax.set_title(TITLE)
    ax.legend()
    png = save(fig, out / "fig8_reduction.png")
    claims = {
        "tdo": {**{f"tdo_vs_{ref}": spread(pairs(values, ref, "tdo")) for ref in ("ca", "pso", "ga", "ran")},
                "tdo_path_flown": spread([v["tdo_flown"] for v in values.values() if "tdo_flown" in v])},
        "aco": {"aco_vs_ca": spread(pairs(values, "ca", "aco")), "aco_vs_ran": spread(pairs(values, "ran", "aco")),
                "aco_path_flown": spread([v["aco_flown"] for v in values.values() if "aco_flown" in v])},
    }
    violations = [r for r, v in values.items() if "tdo" in v and "ca" in v and v["tdo"] > v["ca"] * (1 + 1e-12)]
    slot = "the model's 1 m slots" if ctx.profile.mission_L is None else f"slots of {ctx.profile.mission_L:g} s"
    notes = [f"TDO/ACO stop: exact stop search (formulations.mission.tdo) on {slot}"]
    for m in ("tdo", "aco"):
        flown = claims[m][f"{m}_path_flown"]
        if flown.get("n"):
            why = ": with this M its saving is mostly the flight it does not make" if flown["median"] < 0.1 else ""
            notes.append(f"{m.upper()} stops after a median {100 * flown['median']:.1f} % of its path (max {100 * flown['max']:.1f} %){why}")
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], claims=claims, notes=notes,
                        tables={"sensitivity": sensitivity(plan, rows), "tdo_above_ca_runs": violations})


if __name__ == "__main__":
    from compare.figures import main

    raise SystemExit(main(NAME))
