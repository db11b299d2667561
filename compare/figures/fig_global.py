"""Ours: the S*(q) field over the map and every mission's distance to L_glob (docs/model.md section 9).

Standalone (not yet in ``FIGURES``: the sweep has no run kind for the global stop, so it
does not go through the store): ``python -m compare.figures.fig_global --out DIR
[--preset paper] [--seed 1] [--lattice 10] [--runs 0]``.

- ``fig_global.png`` / ``fig_global_field.csv``: ``L(q) = S*(q) + eps T(q) E_u`` (``best``)
  on a ``lattice x lattice`` set of reachable cells and at every cell the branch and bound
  solved, over the obstacles and the MDs, with the TDO stop (straight path, CA), the ACO
  path and its stop, and the global stop with its grid path.
- ``differences(scenarios)`` / ``fig_global_differences.csv`` (``--runs N`` scenarios per
  layout): per mission, ``L_method - L_glob`` for CA, TDO, ACO and ours. The paper's
  straight-path TDO ignores obstacles and stops between cell centres, so it can come out
  below ``L_glob``; ``summarize`` counts how often and by how much.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from compare.figures import figure, save, spread, write_csv
from formulations.core.scenario import generate, preset_params, target_md
from formulations.mission import global_stop as gs
from formulations.mission import run as mission
from formulations.mission.tdo import certified_objective, slot_solver

NAME = "fig_global"
TITLE = "The mission cost L(q) over the map: TDO, ACO and the global stop"
MISSIONS = ("ca", "tdo", "aco", "ours")
#: Layouts of the difference table; ``clustered`` needs ``md_layout`` (docs/model.md section 1).
LAYOUTS = ("uniform", "clustered")


def lattice_cells(field: gs.FlightField, n: int) -> list[tuple[int, int]]:
    """Up to ``n x n`` evenly spaced candidate cells (the nearest candidate to each lattice point)."""
    W, H = field.length.shape
    cand = np.argwhere(field.candidates)
    cells = set()
    for x in np.linspace(0, W - 1, n):
        for y in np.linspace(0, H - 1, n):
            k = int(np.argmin(np.hypot(cand[:, 0] - x, cand[:, 1] - y)))
            cells.add((int(cand[k, 0]), int(cand[k, 1])))
    return sorted(cells)


def field_rows(scen, glob: gs.GlobalResult, n: int, seed: int) -> list[tuple]:
    """``(x, y, S, T, L, source)`` on the lattice (``best`` with the search's seed) and at the solved cells."""
    from formulations import registry

    field = gs.flight_field(scen)
    solve_at = slot_solver(registry.load("assignment", glob.assign), scen, seed=glob.seed)
    H = scen.grid.height
    rows = []
    solved = {(k // H, k % H): v for k, v in glob.solved.items() if k >= 0}
    for cell in lattice_cells(field, n):
        if cell in solved:
            continue
        q = scen.grid.centre(np.array(cell))
        S = certified_objective(scen, solve_at(q), q)
        T = int(field.slots[cell])
        rows.append((*cell, S, T, S + gs.flight_cost(scen, T), "lattice"))
    for cell, L in solved.items():
        T = int(field.slots[cell])
        rows.append((*cell, L - gs.flight_cost(scen, T), T, L, "search"))
    return rows


def draw_field(scen, glob, rows, tdo_res, aco_res, out: Path) -> str:
    a = scen.grid.cell
    fig, ax = figure()
    ax.imshow(scen.grid.blocked.T, origin="lower", cmap="Greys", extent=(0, scen.grid.width, 0, scen.grid.height),
              interpolation="nearest", vmin=0, vmax=1.5)
    xy = np.array([(r[0] + 0.5, r[1] + 0.5) for r in rows])
    L = np.array([r[4] for r in rows])
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=L, cmap="viridis", s=18, marker="s")
    fig.colorbar(sc, ax=ax, label="L(q) = S*(q) + eps T(q) E_u")
    ax.plot(*(scen.mds / a).T, "o", ms=3, color="tab:orange", label="MDs")
    ax.plot(*(scen.mds[target_md(scen)] / a), "*", ms=10, color="tab:orange", mec="k", label="target MD")
    ax.plot(*(scen.uav_start / a), "k^", label="UAV start")
    ax.plot(*(np.stack([scen.uav_start, scen.mds[target_md(scen)]]) / a).T, ":", color="k", lw=0.8)
    ax.plot(*(tdo_res.stop.stop / a), "D", color="tab:red", label=f"TDO stop L={tdo_res.stop.L:.4g}")
    ax.plot(*(aco_res.flight.path / a).T, color="tab:purple", lw=1.0, alpha=0.7, label="ACO path")
    ax.plot(*(aco_res.stop.stop / a), "s", color="tab:purple", label=f"ACO stop L={aco_res.stop.L:.4g}")
    ax.plot(*(glob.path / a).T, color="tab:cyan", lw=1.6)
    ax.plot(*(glob.stop / a), "P", ms=10, color="tab:cyan", mec="k", label=f"global stop L={glob.L:.4g}")
    ax.set_xlabel("x (cells)")
    ax.set_ylabel("y (cells)")
    ax.set_title(TITLE, fontsize=9)
    ax.legend(fontsize=6, loc="best")
    return save(fig, out / "fig_global.png")


def differences(scenarios, *, layout: str = "uniform", methods=MISSIONS, rng: int = 0) -> list[dict]:
    """Per mission: ``L_glob`` (``best``), its lower bound, and ``L_m - L_glob`` for each mission
    method (``formulations.mission.run.METHODS``), all with seed ``rng``."""
    rows = []
    for r, scen in enumerate(scenarios):
        glob = gs.solve(scen, rng=rng)
        row = {"run": r, "layout": layout, "seed": scen.seed, "L_glob": glob.L, "lower_bound": glob.lower_bound}
        for m in methods:
            L = mission.run(scen, mission.METHODS[m], rng=rng).stop.L
            row[m] = L - glob.L
            row[f"{m}_rel"] = (L - glob.L) / glob.L if glob.L else float("nan")
        rows.append(row)
    return rows


def summarize(rows, methods=MISSIONS, tol: float = 1e-9) -> dict:
    """Per layout and method: the spread of ``L_m - L_glob`` (absolute and relative) and how many
    missions came out below ``L_glob`` (possible only for paths that ignore obstacles or stop
    between cell centres), with the largest such shortfall."""
    out: dict = {}
    for layout in sorted({r["layout"] for r in rows}):
        mine = [r for r in rows if r["layout"] == layout]
        for m in methods:
            below = [r[f"{m}_rel"] for r in mine if r[m] < -tol * abs(r["L_glob"])]
            out.setdefault(layout, {})[m] = {"diff": spread(r[m] for r in mine), "rel": spread(r[f"{m}_rel"] for r in mine),
                                             "n_below": len(below), "max_below_rel": min(below, default=0.0)}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=TITLE)
    ap.add_argument("--out", default=".")
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--lattice", type=int, default=10)
    ap.add_argument("--runs", type=int, default=0, help="scenarios per layout for the difference table (0: none)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scen = generate(preset_params(args.preset), args.seed, preset=args.preset)
    glob = gs.solve(scen, rng=args.seed)
    rows = field_rows(scen, glob, args.lattice, args.seed)
    tdo_res = mission.run(scen, mission.METHODS["tdo"], rng=args.seed)
    aco_res = mission.run(scen, mission.METHODS["aco"], rng=args.seed)
    files = [draw_field(scen, glob, rows, tdo_res, aco_res, out),
             write_csv(out / "fig_global_field.csv", ("x", "y", "S", "T", "L", "source"), rows)]
    if args.runs:
        table = []
        for layout in LAYOUTS:
            try:
                params = preset_params(args.preset, None if layout == "uniform" else {"md_layout": layout})
            except ValueError as exc:  # md_layout not implemented yet (docs/model.md section 1, planned)
                print(f"{layout}: skipped ({exc})")
                continue
            scens = [generate(params, s, preset=args.preset) for s in range(args.runs)]
            table += differences(scens, layout=layout, rng=args.seed)
        header = list(table[0]) if table else ["run"]
        files.append(write_csv(out / "fig_global_differences.csv", header, [[r[k] for k in header] for r in table]))
        print(summarize(table))
    print({"files": files, "L_glob": glob.L, "lower_bound": glob.lower_bound, "stop_cell": glob.stop_cell,
           "tdo_L": tdo_res.stop.L, "aco_L": aco_res.stop.L})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
