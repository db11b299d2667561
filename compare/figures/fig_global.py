"""Ours: every mission's distance to the global optimum L_glob, and the S*(q) field (docs/model.md section 9).

On the first ``profile.global_runs`` scenarios, for the ``uniform`` and ``clustered``
``md_layout`` (docs/model.md section 1; the scenarios and keys of ``fig_mass``'s ``M x 1``
and ``clustered`` variants, on the profile's ``mission_L`` slots):

- the global stop: mission kind ``stop = global`` with ``best`` at every candidate
  (``formulations.mission.global_stop``): ``L_glob``, its certified ``lower_bound``;
- the paper's missions (``formulations.mission.request.combinations()``): CA (straight path, CA, its
  end: the ``L_end`` of the TDO row, as in Fig. 8), TDO (straight path, CA, TDO), ACO (ACO
  path, CA, TDO) and ours (exact grid path, ``best``, TDO).

Per mission ``L_m - L_glob`` and ``(L_m - L_glob) / L_glob`` (``differences``), and per
layout and method their spread and how often and by how much a mission comes out BELOW
``L_glob`` (``summarize``). ``L_glob`` is the optimum over the start and the free cell
centres reached by grid paths; a mission that stops between cell centres on its own path
(every TDO stop) or flies straight through obstacles (``straight``, the paper's TDO) is not
in that set, so it can be below; ``n_below_crossing`` counts the shortfalls whose path
crosses an obstacle. Invariant: ``lower_bound <= L_glob`` (``lb_above_L``).

The figure ``fig_global.png``: left, every mission's ``(L - L_glob) / L_glob`` per MD layout
(``fig_global_differences.csv``); right, the field (``fig_global_field.csv``) on scenario 0 (uniform):
``L(q) = S(q) + eps T(q) E_u`` with ``best``'s ``S`` (``solve`` runs) on a
``global_lattice x global_lattice`` set of reachable cells, over the obstacles and the MDs,
with the TDO stop, the ACO path and its stop, and the global stop with its grid path.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import FigureResult, Plan, not_available, save, spread, write_csv
from compare.figures.fig8_reduction import mission_where
from compare.figures.fig_mass import variant_spec
from formulations.core.scenario import target_md
from formulations.mission import global_stop as gs

NAME = "global"
TITLE = "Every mission's distance to the global stop L_glob, and the mission cost L(q) over the map"
MISSIONS = ("ca", "tdo", "aco", "ours")
#: The mission runs: name -> (assignment method, where); CA is the TDO row's ``L_end``.
RUNS = {"global": ("best", {"stop": "global"}), "tdo": ("ca", mission_where("tdo")),
        "aco": ("ca", mission_where("aco")), "ours": ("best", {"planner": "exact", "stop": "search"})}
#: Layout -> ``fig_mass`` variant (same scenario files, so the same run keys).
LAYOUTS = {"uniform": "M x 1", "clustered": "clustered"}
#: Relative tolerance of "below L_glob" (float noise of two certified objectives).
TOL = 1e-9


def global_runs(ctx) -> int:
    return min(ctx.profile.global_runs, ctx.profile.runs)


def lattice_cells(field: gs.FlightField, n: int) -> list[tuple[int, int]]:
    """Up to ``n x n`` evenly spaced candidate cells (the nearest candidate to each lattice point)."""
    W, H = field.length.shape
    cand = np.argwhere(field.candidates)
    if n <= 0 or not len(cand):
        return []
    cells = set()
    for x in np.linspace(0, W - 1, n):
        for y in np.linspace(0, H - 1, n):
            k = int(np.argmin(np.hypot(cand[:, 0] - x, cand[:, 1] - y)))
            cells.add((int(cand[k, 0]), int(cand[k, 1])))
    return sorted(cells)


def runs(ctx) -> Plan:
    plan = Plan(ctx)
    for r in range(global_runs(ctx)):
        for layout, variant in LAYOUTS.items():
            spec = variant_spec(ctx, r, variant)
            for name, (method, where) in RUNS.items():
                plan.add({"run": r, "layout": layout, "mission": name}, "mission", method, spec, where=where)
    if global_runs(ctx) and ctx.profile.global_lattice:
        spec = variant_spec(ctx, 0, LAYOUTS["uniform"])
        scen = spec.build()
        for cell in lattice_cells(gs.flight_field(scen), ctx.profile.global_lattice):
            plan.add({"run": 0, "layout": "uniform", "lattice": cell}, "solve", "best", spec,
                     where={"at": scen.grid.centre(np.array(cell)).tolist()})
    return plan


def collect(plan: Plan, rows: dict) -> tuple[dict, list]:
    """``(layout, run) -> {mission name: row outputs}`` and the lattice ``(cell, outputs)``."""
    missions: dict = {}
    lattice = []
    for tags, run in plan.items:
        if run.key not in rows:
            continue
        o = rows[run.key]["outputs"]
        if "lattice" in tags:
            lattice.append((tuple(tags["lattice"]), o))
        else:
            missions.setdefault((tags["layout"], tags["run"]), {})[tags["mission"]] = o
    return missions, lattice


def mission_L(outputs: dict) -> dict:
    """``{mission: L}`` of one scenario's rows: CA is the TDO row's ``L_end`` (straight path, CA, its end)."""
    out = {}
    if "tdo" in outputs:
        out["ca"], out["tdo"] = outputs["tdo"]["L_end"], outputs["tdo"]["L"]
    for m in ("aco", "ours"):
        if m in outputs:
            out[m] = outputs[m]["L"]
    return out


def differences(missions: dict, methods=MISSIONS) -> list[dict]:
    """One row per (layout, run) with a global stop: ``L_glob``, ``lower_bound``, and per
    method ``L_m - L_glob`` (``m``), relative (``m_rel``) and whether its path crosses an
    obstacle (``m_crosses``)."""
    rows = []
    for (layout, r), outputs in sorted(missions.items()):
        if "global" not in outputs:
            continue
        g = outputs["global"]
        row = {"layout": layout, "run": r, "L_glob": g["L"], "lower_bound": g["lower_bound"],
               "n_candidates": g["n_candidates"], "n_solves": g["n_assignment_solves"]}
        L = mission_L(outputs)
        for m in methods:
            if m not in L:
                continue
            row[m] = L[m] - g["L"]
            row[f"{m}_rel"] = row[m] / g["L"] if g["L"] else float("nan")
            source = outputs["tdo" if m == "ca" else m]
            row[f"{m}_crosses"] = bool(source.get("crosses_obstacles", False))
        rows.append(row)
    return rows


def summarize(rows, methods=MISSIONS, tol: float = TOL) -> dict:
    """Per layout and method: the spread of ``L_m - L_glob`` (absolute and relative), how many
    missions came out below ``L_glob`` (``n_below``, of ``n``), the largest shortfall
    (``max_below_rel``, a negative fraction of ``L_glob``; 0 if none) and how many of the
    shortfalls fly a path through an obstacle (``n_below_crossing``)."""
    out: dict = {}
    for layout in sorted({r["layout"] for r in rows}):
        mine = [r for r in rows if r["layout"] == layout]
        for m in methods:
            have = [r for r in mine if m in r]
            below = [r for r in have if r[m] < -tol * abs(r["L_glob"])]
            out.setdefault(layout, {})[m] = {
                "diff": spread(r[m] for r in have), "rel": spread(r[f"{m}_rel"] for r in have), "n": len(have),
                "n_below": len(below), "max_below_rel": min((r[f"{m}_rel"] for r in below), default=0.0),
                "n_below_crossing": sum(bool(r.get(f"{m}_crosses")) for r in below)}
    return out


def lb_above_L(rows) -> list:
    """``(layout, run)`` where the certified lower bound exceeds ``L_glob`` (must be empty)."""
    return [(r["layout"], r["run"]) for r in rows if r["lower_bound"] > r["L_glob"] * (1 + TOL)]


def field_rows(scen, lattice, glob: dict) -> list[tuple]:
    """``(x, y, S, T, L, source)`` at the lattice cells (``best``'s objective) and the global stop."""
    field = gs.flight_field(scen)
    rows = []
    for cell, o in lattice:
        if o.get("objective") is None:
            continue
        T = int(field.slots[cell])
        rows.append((*cell, o["objective"], T, o["objective"] + gs.flight_cost(scen, T), "lattice"))
    if glob.get("stop_cell") is not None:
        rows.append((*glob["stop_cell"], glob["S_at_stop"], glob["t_stop"], glob["L"], "global"))
    return rows


LAYOUT_COLOURS = {"uniform": "tab:blue", "clustered": "tab:orange"}


def draw_comparison(ax, table: list[dict]) -> None:
    """Per mission and MD layout: ``(L - L_glob) / L_glob`` of every scenario (dots) with its
    box (quartiles, median), 0 = the global stop."""
    rng = np.random.default_rng(0)  # jitter of the dots only
    layouts = [lay for lay in LAYOUTS if any(r["layout"] == lay for r in table)]
    width = 0.8 / max(len(layouts), 1)
    for j, layout in enumerate(layouts):
        mine = [r for r in table if r["layout"] == layout]
        offset = (j - (len(layouts) - 1) / 2) * width
        for i, m in enumerate(MISSIONS):
            rel = np.array([100 * r[f"{m}_rel"] for r in mine if f"{m}_rel" in r])
            if not len(rel):
                continue
            ax.boxplot(rel, positions=[i + offset], widths=0.8 * width, showfliers=False,
                       medianprops={"color": LAYOUT_COLOURS[layout]})
            ax.scatter(i + offset + rng.uniform(-0.25, 0.25, len(rel)) * width, rel, s=12, color=LAYOUT_COLOURS[layout],
                       alpha=0.7, zorder=3, label=f"{layout} MDs ({len(mine)} scenarios)" if i == 0 else None)
    ax.axhline(0, color="tab:cyan", lw=1.2, label="L = L_glob (global stop)")
    ax.set_xticks(range(len(MISSIONS)), [m.upper() for m in MISSIONS])
    ax.set_ylabel("(L - L_glob) / L_glob (%)")
    ax.set_title("Every mission against the global stop L_glob\n(dots: scenarios; box: quartiles, line: median)", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")


def draw_field(ax, fig, scen, rows, outputs: dict) -> None:
    """The L(q) field (lattice cells) over the obstacles and the MDs, with the TDO stop, the
    ACO path and stop, and the global stop and its grid path; the legend under the map."""
    a = scen.grid.cell
    ax.imshow(scen.grid.blocked.T, origin="lower", cmap="Greys", extent=(0, scen.grid.width, 0, scen.grid.height),
              interpolation="nearest", vmin=0, vmax=1.5)
    if rows:
        xy = np.array([(r[0] + 0.5, r[1] + 0.5) for r in rows])
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=[r[4] for r in rows], cmap="viridis", s=40, marker="s", edgecolors="none",
                        label="L(q) at a lattice cell (colour scale)")
        fig.colorbar(sc, ax=ax, label="L(q) = S(q) + eps T(q) E_u (best)", fraction=0.046, pad=0.03)
    target = scen.mds[target_md(scen)]
    ax.plot(*(scen.mds / a).T, "o", ms=3, color="tab:orange", label="MDs")
    ax.plot(*(target / a), "*", ms=10, color="tab:orange", mec="k", label="target MD")
    ax.plot(*(scen.uav_start / a), "k^", label="UAV start")
    ax.plot(*(np.stack([scen.uav_start, target]) / a).T, ":", color="k", lw=0.8, label="straight path (CA, TDO)")
    if "tdo" in outputs:
        ax.plot(*(np.asarray(outputs["tdo"]["stop"]) / a), "D", color="tab:red", label=f"TDO stop, L = {outputs['tdo']['L']:.5g}")
    if "aco" in outputs:
        if outputs["aco"].get("path"):
            ax.plot(*(np.asarray(outputs["aco"]["path"]) / a).T, color="tab:purple", lw=1.0, alpha=0.7, label="ACO path")
        ax.plot(*(np.asarray(outputs["aco"]["stop"]) / a), "s", color="tab:purple", label=f"ACO stop, L = {outputs['aco']['L']:.5g}")
    g = outputs["global"]
    ax.plot(*(np.asarray(g["path"]).reshape(-1, 2) / a).T, color="tab:cyan", lw=1.6, label="global stop's grid path")
    ax.plot(*(np.asarray(g["stop"]) / a), "P", ms=10, color="tab:cyan", mec="k", label=f"global stop, L_glob = {g['L']:.5g}")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    ax.set_title("L(q) over the map (scenario 0, uniform MDs)", fontsize=9)
    from matplotlib.patches import Patch

    handles, labels = ax.get_legend_handles_labels()
    handles.append(Patch(color="0.45"))
    labels.append("obstacle cell")
    ax.legend(handles, labels, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, frameon=False)


def draw_figure(table: list[dict], scen, field: list, first: dict, out: Path, image_format: str) -> str:
    """``fig_global``: the comparison with L_glob (left) next to the L(q) map (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_cmp, ax_map) = plt.subplots(1, 2, figsize=(12.5, 6.2), gridspec_kw={"width_ratios": [1, 1.2]})
    draw_comparison(ax_cmp, table)
    if scen is None:
        ax_map.axis("off")
        ax_map.text(0.5, 0.5, "no global stop on scenario 0: map not drawn", ha="center", va="center")
    else:
        draw_field(ax_map, fig, scen, field, first)
    fig.suptitle(TITLE, fontsize=10)
    return save(fig, out / "fig_global.png", image_format)


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    missions, lattice = collect(plan, rows)
    table = differences(missions)
    if not table:
        return FigureResult(name=NAME, title=TITLE, status="no global stop rows", notes=["no global stop rows"])
    header = ["layout", "run", "L_glob", "lower_bound", "n_candidates", "n_solves"] + [
        f"{m}{s}" for m in MISSIONS for s in ("", "_rel", "_crosses")]
    csvs = [write_csv(out / "fig_global_differences.csv", header, [[r.get(k) for k in header] for r in table])]
    first = missions.get(("uniform", 0), {})
    scen, field = None, []
    if "global" in first:
        scen = variant_spec(ctx, 0, LAYOUTS["uniform"]).build()
        field = field_rows(scen, lattice, first["global"])
        csvs.insert(0, write_csv(out / "fig_global_field.csv", ("x", "y", "S", "T", "L", "source"), field))
    files = [draw_figure(table, scen, field, first, out, ctx.image_format)] + csvs
    notes = [f"variant not run: {k}: {why}" for k, why in sorted(plan.rejected.items())]
    summary = {"runs": global_runs(ctx), "mission_L": ctx.profile.mission_L, "by_layout": summarize(table),
               "lb_above_L": lb_above_L(table), "solved_share": spread(r["n_solves"] / r["n_candidates"] for r in table)}
    return FigureResult(name=NAME, title=TITLE, files=files, notes=notes, tables={"global": summary})


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
