"""Fleet baselines on ``uavfog/Fleet-v0`` against the certified placement (docs/envs.md).

Policies (``uavfog.envs.baselines``): random (each UAV uniform over its allowed actions),
every UAV stays, the k-means placement, each UAV's TDO, and the certified placement's own
cells. Each is scored by its gap ``L / L_glob - 1`` to the certified optimum and its
certified gap ``L / lower_bound - 1`` on held-out reset seeds. Writes
``envs_fleet_baselines.csv`` (one row per policy and seed) to ``--out`` and prints a
summary table.

    python examples/envs_fleet_baselines.py --out docs/figures             # 2 UAVs, small, 10 seeds
    python examples/envs_fleet_baselines.py --out /tmp/x --held-out 2      # a smoke run
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from formulations.core.scenario import preset_params
from uavfog.envs import baselines
from uavfog.envs.fleet import FleetEnv

#: The first held-out reset seed.
HELD_OUT = 20_000
POLICIES = ("random", "stay", "kmeans", "tdo", "global")


def episode(env: FleetEnv, policy: str, seed: int) -> dict:
    """One episode of ``policy`` after ``reset(seed)``: the final info."""
    _, info = env.reset(seed=seed)
    player = baselines.FleetRandomPolicy(np.random.default_rng(seed)) if policy == "random" else \
        baselines.fleet_policy(env, policy)
    while True:
        _, _, terminated, _, info = env.step(player.act(info))
        if terminated:
            return info


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--preset", default="small")
    ap.add_argument("--n-uav", type=int, default=2)
    ap.add_argument("--held-out", type=int, default=10, help="held-out reset seeds")
    ap.add_argument("--M-factor", type=float, default=1.0, help="the UAV mass M times this factor")
    args = ap.parse_args(argv)
    overrides = {"M": preset_params(args.preset).M * args.M_factor} if args.M_factor != 1.0 else None
    env = FleetEnv(n_uav=args.n_uav, preset=args.preset, overrides=overrides)
    rows = []
    for seed in range(HELD_OUT, HELD_OUT + args.held_out):
        for policy in POLICIES:
            info = episode(env, policy, seed)
            rows.append({"policy": policy, "reset_seed": seed, "scenario_seed": info["scenario_seed"], "L": info["L"],
                         "L_glob": info["L_glob"], "lower_bound": info["lower_bound"], "gap": info["gap"],
                         "certified_gap": info["certified_gap"], "flying_uavs": int(np.sum(info["t_stops"] > 0)),
                         "certificate_status": info["certificate_status"]})
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / "envs_fleet_baselines.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print("| policy | mean gap to L_glob | max gap | mean certified gap | episodes at the optimum (gap <= 1e-9) |")
    print("|---|---|---|---|---|")
    for policy in POLICIES:
        mine = [r for r in rows if r["policy"] == policy]
        gaps = np.array([r["gap"] for r in mine])
        cert = np.array([r["certified_gap"] for r in mine])
        print(f"| {policy} | {100 * gaps.mean():.2f} % | {100 * gaps.max():.2f} % | {100 * cert.mean():.2f} % | "
              f"{int(np.sum(gaps <= 1e-9))}/{len(mine)} |")


if __name__ == "__main__":
    main()
