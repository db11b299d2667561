"""Example 3: a Moving AI street map: exact, ACO and OMPL paths and the Euclidean lower bound.

    python examples/movingai_paths.py --out movingai

On three rows of the map's ``.scen`` file (the first row of buckets 10, 20 and 30): the
exact R-optimal grid path (``formulations.paths.exact``) and its octile-length variant,
ACO (the paper's Algorithm 2), OMPL's BIT* (grid-free) and the Euclidean shortest path
among the blocked cells, which bounds the length, hence R, of every flyable path.
Writes ``movingai_paths.json`` (every number) and ``movingai_paths.png`` (the paths).
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from formulations import registry
from formulations.core.grid import load_movingai, load_movingai_scen
from formulations.data import movingai_map, movingai_scen

MAP = "Boston_0_256"
BUCKETS = (10, 20, 30)
SETTINGS = {"exact": {}, "octile": {"octile": True}, "aco": {"n_ants": 10, "termination": {"max_iterations": 30}},
            "ompl": {"termination": {"max_iterations": 5000, "time_limit": 10.0}}, "euclid": {}}
COLOURS = {"exact": "tab:blue", "aco": "tab:orange", "ompl": "tab:green", "euclid": "black"}


def plan(name, grid, row, seed):
    planner = "exact" if name == "octile" else name
    spec = registry.get("planner", planner)
    return spec.entry(grid, row.start, row.goal, settings=spec.make_settings(SETTINGS[name]), rng=seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="movingai", help="output directory")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    grid = load_movingai(movingai_map(MAP))
    rows = load_movingai_scen(movingai_scen(MAP))
    chosen = [next(r for r in rows if r.bucket == b) for b in BUCKETS]
    fig, axes = plt.subplots(1, len(chosen), figsize=(5 * len(chosen), 5))
    records = []
    print(f"{MAP}: R = length + turn costs (cells); the Euclidean bound is a lower bound on every length and R")
    print(f"{'bucket':>6} {'file opt':>9} {'octile':>9} {'exact R':>9} {'ACO R':>9} {'OMPL R':>9} {'Euclid LB':>10}")
    for k, (row, ax) in enumerate(zip(chosen, axes)):
        results = {name: plan(name, grid, row, seed=k) for name in SETTINGS}
        records.append({"bucket": row.bucket, "start": list(row.start), "goal": list(row.goal),
                        "optimal_length": row.optimal_length, **{n: r.to_json() for n, r in results.items()}})
        fmt = lambda v: f"{v:9.3f}" if v is not None else "        -"
        print(f"{row.bucket:>6} {row.optimal_length:9.3f} {fmt(results['octile'].length)} {fmt(results['exact'].R)} "
              f"{fmt(results['aco'].R)} {fmt(results['ompl'].R)} {results['euclid'].lower_bound:10.3f}")
        ax.imshow(grid.blocked.T, origin="lower", cmap="Greys", interpolation="nearest",
                  extent=(0, grid.width, 0, grid.height))  # cell (x, y) is the square [x, x+1] x [y, y+1]
        for name, colour in COLOURS.items():
            path = np.asarray(results[name].path, dtype=float).reshape(-1, 2)
            if len(path):
                ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.2, label=name)
        ax.plot(*grid.centre(row.start), "go")
        ax.plot(*grid.centre(row.goal), "r*", ms=10)
        lo = np.minimum(row.start, row.goal) - 15
        hi = np.maximum(row.start, row.goal) + 15
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_title(f"bucket {row.bucket}: start {row.start}, goal {row.goal}")
    axes[0].legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "movingai_paths.png", dpi=110)
    (out / "movingai_paths.json").write_text(json.dumps({"map": MAP, "rows": records}, indent=1))
    print(f"wrote {out / 'movingai_paths.png'} and {out / 'movingai_paths.json'}")


if __name__ == "__main__":
    main()
