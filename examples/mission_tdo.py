"""Example 4: one mission end to end: fly toward the target MD, choose the stop by TDO, and
(where this uavfog has it) the certified global stop over every reachable cell.

    python examples/mission_tdo.py --out mission

The ``small`` preset, seed 2 (``uavfog scenario --preset small --seed 2``): CA assigns the
tasks at each slot; ``ca`` flies to the path's end, ``tdo`` picks the stop by the exact
bound search (``formulations.mission.tdo``). The exact search takes minutes on ``paper``
batches, hence the small preset. At the calibrated ``M`` the UAV usually serves from (near)
the start: flying costs more than it saves (docs/tdo.md). The global stop is
``uavfog mission --method global`` (docs/model.md section 9); if this uavfog lacks it, the
example says so and skips it. Writes ``mission.json`` and ``mission.png``.
"""

import argparse
import contextlib
import importlib.util
import io
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from compare.cli import main as uavfog
from formulations.core import scenario as sc
import uavfog as uavfog_api

PRESET, SEED = "small", 2


def global_stop(scenario_file: Path) -> dict | None:
    """``uavfog mission SCEN --method global --assign ca --json``, or None if not available."""
    if importlib.util.find_spec("formulations.mission.global_stop") is None:
        return None
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = uavfog(["mission", str(scenario_file), "--method", "global", "--assign", "ca", "--seed", str(SEED), "--json"])
    if code != 0:
        raise SystemExit(f"uavfog mission --method global failed with exit code {code}")
    return json.loads(stdout.getvalue())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="mission", help="output directory")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    scen = sc.generate(sc.preset_params(PRESET), SEED, preset=PRESET)
    sc.save(scen, out / "scenario.json")
    results = {name: uavfog_api.mission(scen, name, seed=SEED).to_json() for name in ("ca", "tdo")}
    glob = global_stop(out / "scenario.json")
    if glob is None:
        print("global stop: not available in this uavfog (no formulations.mission.global_stop); skipped")
    else:
        results["global"] = glob
    print(f"{'method':>7} {'L':>10} {'S at stop':>10} {'flight':>10} {'stop slot':>10} {'of':>6}")
    for name, r in results.items():
        print(f"{name:>7} {r['L']:10.4f} {r['S_at_stop']:10.4f} {r['flight_energy']:10.4f} {r['t_stop']:>10} "
              f"{r.get('T_end', '-'):>6}")
    if glob is not None:
        print(f"global stop certified: L >= {glob['lower_bound']:.4f} at every reachable position")
    (out / "mission.json").write_text(json.dumps(results, indent=1))

    fig, ax = plt.subplots(figsize=(6, 6))
    g, a = scen.grid, scen.grid.cell
    ax.imshow(g.blocked.T, origin="lower", cmap="Greys", extent=(0, g.width * a, 0, g.height * a), alpha=0.6)
    ax.plot(*scen.mds.T, "b^", label="MDs")
    target = scen.mds[sc.target_md(scen)]
    ax.plot(*np.stack([scen.uav_start, target]).T, "k--", lw=1, label="straight path to the target MD")
    ax.plot(*scen.uav_start, "go", ms=9, label="UAV start")
    markers = {"ca": ("s", "tab:orange"), "tdo": ("*", "tab:red"), "global": ("P", "tab:purple")}
    for name, r in results.items():
        shape, colour = markers[name]
        ax.plot(*r["stop"], shape, color=colour, ms=14, mfc="none", mew=2, label=f"{name} stop (L = {r['L']:.3f})")
        if name == "global" and len(r.get("path", [])) > 1:
            ax.plot(*np.asarray(r["path"]).T, color=colour, lw=1.5)
    ax.set_xlim(0, g.width * a)
    ax.set_ylim(0, g.height * a)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"mission, preset {PRESET}, seed {SEED}")
    ax.legend(loc="center right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "mission.png", dpi=110)
    print(f"wrote {out / 'mission.png'} and {out / 'mission.json'}")


if __name__ == "__main__":
    main()
