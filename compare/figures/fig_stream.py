"""Ours: the regret of every online policy of a stream against the horizon H, under
``paper`` and ``rotary`` flight, with the certified bound (docs/model.md section 11).

On ``profile.stream_runs`` scenarios of ``profile.stream_preset`` per flight model and
every horizon of ``profile.stream_epochs``, one ``stream`` run (``compare.sweep``): the
certified hindsight optimum ``J*`` and its ``lower_bound``, and the ``J`` of each online
policy (``formulations.stream.policies``), every node priced by ``best`` with the run's
seed. Per run and policy: ``regret = J / J* - 1`` and ``certified_regret = J /
lower_bound - 1`` (an upper bound on the true relative regret, whatever the node gaps),
and the hindsight's own certified gap ``J* / lower_bound - 1``.

``fig_stream.png``: per flight model, the mean regret of each policy against H (solid) and
its mean certified regret (dotted), with the hindsight's certified gap (black); the y axis
is symmetric-log, so a regret of 0 is drawn. ``fig_stream.csv``: every (run, flight model,
H, policy) row. The report's sentence says where moving pays: ``stay``'s regret (what
staying at the start costs over the best trajectory) and the best online policy's, per
flight model at the longest horizon.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import FigureResult, Plan, not_available, save, spread, write_csv
from formulations.stream.policies import POLICIES

NAME = "stream"
TITLE = "Regret of the online policies of a stream against its horizon, with the certified bound"
METHOD = "best"
FLIGHT_MODELS = ("paper", "rotary")
COLOURS = {"stay": "tab:gray", "patrol": "tab:green", "busiest": "tab:orange", "greedy": "tab:blue",
           "receding": "tab:purple"}


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    p = ctx.profile
    for r in range(p.stream_runs):
        for model in FLIGHT_MODELS:
            spec = ctx.spec(r, preset=p.stream_preset, flight_model=model)
            for H in p.stream_epochs:
                plan.add({"run": r, "flight_model": model, "epochs": H}, "stream", METHOD, spec, where={"epochs": H})
    return plan


def regrets(plan: Plan, rows: dict) -> list[dict]:
    """One row per (run, flight model, H, policy): J, J*, lower bound, regret, certified regret."""
    out = []
    for tags, run in plan.items:
        if run.key not in rows:
            continue
        o = rows[run.key]["outputs"]
        best = o["hindsight"]
        for policy in POLICIES:
            J = o[policy]["J"]
            out.append({"run": tags["run"], "flight_model": tags["flight_model"], "epochs": tags["epochs"],
                        "policy": policy, "J": J, "J_star": best["J"], "lower_bound": best["lower_bound"],
                        "regret": J / best["J"] - 1.0, "certified_regret": J / best["lower_bound"] - 1.0,
                        "bound_gap": best["J"] / best["lower_bound"] - 1.0, "status": best["status"]})
    return out


def means(table: list[dict], model: str, policy: str, key: str) -> tuple[list[int], list[float]]:
    """The horizons and the mean of ``key`` over the runs at each, for one flight model and policy."""
    Hs = sorted({r["epochs"] for r in table if r["flight_model"] == model})
    values = [float(np.mean([r[key] for r in table if r["flight_model"] == model and r["policy"] == policy
                             and r["epochs"] == H])) for H in Hs]
    return Hs, values


def draw_figure(table: list[dict], out: Path, image_format: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(FLIGHT_MODELS), figsize=(11.5, 4.6), sharey=True)
    for ax, model in zip(axes, FLIGHT_MODELS):
        for policy in POLICIES:
            Hs, regret = means(table, model, policy, "regret")
            _, certified = means(table, model, policy, "certified_regret")
            ax.plot(Hs, 100 * np.array(regret), "-o", ms=4, color=COLOURS[policy], label=f"{policy}: J / J* - 1")
            ax.plot(Hs, 100 * np.array(certified), ":", color=COLOURS[policy])
        Hs, gap = means(table, model, POLICIES[0], "bound_gap")
        ax.plot(Hs, 100 * np.array(gap), "-", color="k", lw=1.5, label="hindsight: J* / lower_bound - 1")
        ax.set_xscale("log")
        ax.set_xticks(Hs, [str(H) for H in Hs])
        ax.minorticks_off()
        ax.set_yscale("symlog", linthresh=1e-4)
        ax.set_xlabel("horizon H (epochs)")
        ax.set_title(f"{model} flight (dotted: J / lower_bound - 1)", fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("mean regret over the scenarios (%)")
    axes[-1].legend(fontsize=7, loc="upper left")
    fig.suptitle(TITLE, fontsize=10)
    return save(fig, out / "fig_stream.png", image_format)


def summarize(table: list[dict]) -> dict:
    """Per flight model at the longest horizon: ``stay``'s regret (what staying costs) and the
    least mean regret of the other policies (which, how much), and the certified gaps."""
    out = {}
    for model in FLIGHT_MODELS:
        mine = [r for r in table if r["flight_model"] == model]
        if not mine:
            continue
        H = max(r["epochs"] for r in mine)
        last = [r for r in mine if r["epochs"] == H]
        by_policy = {p: spread(r["regret"] for r in last if r["policy"] == p) for p in POLICIES}
        movers = {p: s for p, s in by_policy.items() if p != "stay" and s.get("n")}
        best = min(movers, key=lambda p: movers[p]["mean"]) if movers else None
        out[model] = {"epochs": H, "runs": len({r["run"] for r in last}), "regret": by_policy, "best_policy": best,
                      "bound_gap": spread(r["bound_gap"] for r in last if r["policy"] == "stay"),
                      "certified": all(r["status"] == "optimal" for r in last)}
    return out


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    table = regrets(plan, rows)
    if plan.missing or not table:
        return not_available(NAME, TITLE, plan.missing or {"no stream rows"})
    header = ["run", "flight_model", "epochs", "policy", "J", "J_star", "lower_bound", "regret", "certified_regret",
              "bound_gap", "status"]
    csv_name = write_csv(out / "fig_stream.csv", header, [[r[k] for k in header] for r in table])
    summary = {"preset": ctx.profile.stream_preset, "method": METHOD, "by_flight_model": summarize(table)}
    return FigureResult(name=NAME, title=TITLE, files=[draw_figure(table, out, ctx.image_format), csv_name],
                        tables={"stream": summary})


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
