"""Ours: the channel regime. When does the channel budget bind, and what can CA gain there?

CA's claim (paper V-B-4, "up to 30 % vs GA and PSO") is about channel allocation, which
only matters when the budget ``sum C <= N_c`` (docs/model.md section 5) binds. On
``profile.channel_runs`` scenarios per cell of ``N_c`` in ``N_CS`` x ``R_comm`` in
``R_COMMS`` (scenario overrides; a larger R_comm puts more MDs in range), the batch at
the UAV start is solved by ``exact``, CA, PSO and GA. Per cell:

- the share of batches where the budget binds: in the exact optimum,
  ``sum_i C_i >= N_c (1 - BIND_TOL)``;
- CA vs PSO and CA vs GA, ``(S_ref - S_CA) / S_ref`` (mean and max; over all batches and
  over those where the budget binds);
- exact vs PSO, ``(S_PSO - S*) / S_PSO``: the most any channel rule on top of PSO's
  search could save (the exact optimum also chooses sites, powers and frequencies).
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
    write_csv,
)
from formulations.core.result import ANSWER_STATUSES

NAME = "channels"
TITLE = "Channel regime: where the budget binds, CA vs PSO/GA, exact vs PSO"
N_CS = (5, 10, 20, 40)
R_COMMS = (3000, 5000, 8000)
METHODS = ("exact", "ca", "pso", "ga")
#: Relative slack of "the budget binds" in the exact optimum.
BIND_TOL = 1e-6
#: The paper's claim: CA saves "up to 30 %" over PSO (section V-B-2).
PAPER_CA_SAVING = 0.30


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for r in range(ctx.profile.channel_runs):
        for n_c in N_CS:
            for r_comm in R_COMMS:
                spec = ctx.spec(r, N_c=n_c, R_comm=r_comm)
                for m in METHODS:
                    plan.add({"run": r, "N_c": n_c, "R_comm": r_comm}, "solve", m, spec)
    return plan


def batches(plan: Plan, rows: dict) -> list[dict]:
    """One dict per (run, N_c, R_comm) with every method's S and the exact optimum's ``sum C``."""
    by: dict = {}
    for tags, o in joined(plan, rows):
        b = by.setdefault((tags["run"], tags["N_c"], tags["R_comm"]), {"run": tags["run"], "N_c": tags["N_c"], "R_comm": tags["R_comm"]})
        m = tags["method"]
        if o.get("objective") is None or o.get("status") not in (("optimal",) if m == "exact" else ANSWER_STATUSES):
            continue
        b[m] = o["objective"]
        if m == "exact":
            b["sum_C"] = float(np.sum(o["decision"]["channels"]))
    done = [with_savings(b) for b in by.values() if all(m in b for m in METHODS)]
    return sorted(done, key=lambda b: (b["N_c"], b["R_comm"], b["run"]))


def with_savings(b: dict) -> dict:
    """Batch ``b`` (``N_c``, ``sum_C`` of the exact optimum, S of every method) with ``binds``,
    ``ca_vs_pso``, ``ca_vs_ga`` and ``exact_vs_pso``."""
    return {**b, "binds": b["sum_C"] >= b["N_c"] * (1 - BIND_TOL),
            "ca_vs_pso": reduction(b["pso"], b["ca"]), "ca_vs_ga": reduction(b["ga"], b["ca"]),
            "exact_vs_pso": reduction(b["pso"], b["exact"])}


def cell(bs: list[dict]) -> dict:
    """The numbers of one (N_c, R_comm) cell (or of any set of batches)."""
    binding = [b for b in bs if b["binds"]]
    out = {"n": len(bs), "n_binding": len(binding), "binding_share": len(binding) / len(bs) if bs else None}
    for key in ("ca_vs_pso", "ca_vs_ga", "exact_vs_pso"):
        out[key] = spread([b[key] for b in bs])
        out[f"{key}_binding"] = spread([b[key] for b in binding])
    return out


def comparison(pooled: dict) -> dict:
    """Our numbers against the paper's "up to 30 %": (a) where the budget binds (where a
    channel rule can matter), is CA on average better than PSO; (b) does the exact optimum,
    the most any channel allocation could save over PSO, reach 30 % anywhere.
    ``paper_30pct_reachable`` is (b); the report states both."""
    ca = pooled["ca_vs_pso_binding"]
    ex = pooled["exact_vs_pso"]
    if not ca.get("n") or not ex.get("n"):
        return {"available": False}
    return {"available": True, "ca_vs_pso_binding_mean": ca["mean"], "ca_better_than_pso_where_binding": ca["mean"] > 0,
            "exact_vs_pso_max": ex["max"], "paper_30pct_reachable": ex["max"] >= PAPER_CA_SAVING}


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    bs = batches(plan, rows)
    keys = ("run", "N_c", "R_comm", "exact", "ca", "pso", "ga", "sum_C", "binds", "ca_vs_pso", "ca_vs_ga", "exact_vs_pso")
    csv_name = write_csv(out / "fig_channel_regime.csv", keys, [tuple(b[k] for k in keys) for b in bs])
    grid = {f"{n_c}/{r_comm}": {"N_c": n_c, "R_comm": r_comm, **cell([b for b in bs if (b["N_c"], b["R_comm"]) == (n_c, r_comm)])}
            for n_c in N_CS for r_comm in R_COMMS}
    pooled = cell(bs)
    png = _plot(grid, out, ctx.image_format)
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name],
                        tables={"channels": {"runs": ctx.profile.channel_runs, "bind_tol": BIND_TOL, "grid": grid,
                                             "pooled": pooled, "comparison": comparison(pooled)}})


def _plot(grid: dict, out: Path, image_format: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = (("binding_share", None, "share of batches where sum C = N_c"),
              ("ca_vs_pso", "mean", "CA vs PSO: mean saving"),
              ("exact_vs_pso", "max", "exact vs PSO: max saving"))
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.0))
    for ax, (key, stat, label) in zip(axes, panels):
        z = np.full((len(N_CS), len(R_COMMS)), np.nan)
        for i, n_c in enumerate(N_CS):
            for j, r_comm in enumerate(R_COMMS):
                v = grid[f"{n_c}/{r_comm}"][key]
                v = v if stat is None else (v.get(stat) if v.get("n") else None)
                if v is not None:
                    z[i, j] = v
        im = ax.imshow(z, origin="lower", cmap="viridis", aspect="auto")
        for i in range(len(N_CS)):
            for j in range(len(R_COMMS)):
                if np.isfinite(z[i, j]):
                    ax.text(j, i, f"{100 * z[i, j]:.1f} %", ha="center", va="center", color="w", fontsize=9,
                            path_effects=_outline())
        ax.set_xticks(range(len(R_COMMS)), [str(v) for v in R_COMMS])
        ax.set_yticks(range(len(N_CS)), [str(v) for v in N_CS])
        ax.set_xlabel("R_comm (m)")
        ax.set_ylabel("N_c (channels)")
        ax.set_title(label, fontsize=10)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(TITLE, fontsize=11)
    return save(fig, out / "fig_channel_regime.png", image_format)


def _outline():
    import matplotlib.patheffects as pe

    return [pe.withStroke(linewidth=2, foreground="k")]


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
