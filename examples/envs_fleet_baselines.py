"""Fleet baselines on ``uavfog/Fleet-v0`` against the certified placement (docs/envs.md).

Policies (``uavfog.envs.baselines``): random (each UAV uniform over its allowed actions),
every UAV stays, the k-means placement, each UAV's TDO, the certified placement's own
cells, and a learner (``uavfog.envs.learning.train_fleet``: tabular Double Q-learning, one
table per UAV, trained on reset seeds 0 .. ``--train-scenarios`` - 1 without the
certificate, then greedy; ``--learner-episodes 0`` leaves it out). Each is scored by its
gap ``L / L_glob - 1`` to the certified optimum and its certified gap ``L / lower_bound -
1`` on held-out reset seeds. Writes ``--name`` (default ``envs_fleet_baselines.csv``, one
row per policy and seed) to ``--out`` and prints a summary table and the learner's
training time.

    python examples/envs_fleet_baselines.py --out docs/figures             # 2 UAVs, small, 10 seeds
    python examples/envs_fleet_baselines.py --out /tmp/x --held-out 2 --learner-episodes 20   # a smoke run
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from formulations.core.scenario import preset_params
from uavfog.envs import baselines, learning
from uavfog.envs.fleet import FleetEnv

#: The first held-out reset seed, and the first training reset seed of the learner (disjoint).
HELD_OUT, TRAIN = 20_000, 0
POLICIES = ("random", "stay", "kmeans", "tdo", "global", "learner")


def episode(env: FleetEnv, policy: str, seed: int, Q=None) -> dict:
    """One episode of ``policy`` after ``reset(seed)`` (``learner``: greedy in ``Q``): the final info."""
    if policy == "learner":
        return baselines.run_episode(env, lambda env: learning.FleetQPolicy(Q, env.mission.n_uav), seed=seed)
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
    ap.add_argument("--learner-episodes", type=int, default=600, help="the learner's training episodes (0: no learner)")
    ap.add_argument("--learner-seed", type=int, default=0, help="the learner's rng seed (exploration and training seeds)")
    ap.add_argument("--train-scenarios", type=int, default=40, help="the learner's training reset seeds 0..N-1")
    ap.add_argument("--name", default="envs_fleet_baselines.csv", help="the CSV file written to --out")
    args = ap.parse_args(argv)
    overrides = {"M": preset_params(args.preset).M * args.M_factor} if args.M_factor != 1.0 else None
    env = FleetEnv(n_uav=args.n_uav, preset=args.preset, overrides=overrides)
    policies = POLICIES if args.learner_episodes > 0 else POLICIES[:-1]
    Q = None
    if args.learner_episodes > 0:
        wall, cpu = time.perf_counter(), time.process_time()
        trainer = FleetEnv(n_uav=args.n_uav, preset=args.preset, overrides=overrides, certificate=False)
        train_seeds = TRAIN + np.arange(args.train_scenarios)
        Q = learning.train_fleet(trainer, episodes=args.learner_episodes, train_seeds=train_seeds, rng=args.learner_seed).Q
        print(f"learner: {args.learner_episodes} training episodes on {args.train_scenarios} training seeds in "
              f"{time.perf_counter() - wall:.1f} s wall, {time.process_time() - cpu:.1f} s CPU", flush=True)
    rows = []
    for seed in range(HELD_OUT, HELD_OUT + args.held_out):
        for policy in policies:
            info = episode(env, policy, seed, Q)
            rows.append({"policy": policy, "reset_seed": seed, "scenario_seed": info["scenario_seed"], "L": info["L"],
                         "L_glob": info["L_glob"], "lower_bound": info["lower_bound"], "gap": info["gap"],
                         "certified_gap": info["certified_gap"], "flying_uavs": int(np.sum(info["t_stops"] > 0)),
                         "certificate_status": info["certificate_status"]})
    args.out.mkdir(parents=True, exist_ok=True)
    with open(args.out / args.name, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print("| policy | mean gap to L_glob | max gap | mean certified gap | episodes at the optimum (gap <= 1e-9) |")
    print("|---|---|---|---|---|")
    for policy in policies:
        mine = [r for r in rows if r["policy"] == policy]
        gaps = np.array([r["gap"] for r in mine])
        cert = np.array([r["certified_gap"] for r in mine])
        print(f"| {policy} | {100 * gaps.mean():.2f} % | {100 * gaps.max():.2f} % | {100 * cert.mean():.2f} % | "
              f"{int(np.sum(gaps <= 1e-9))}/{len(mine)} |")


if __name__ == "__main__":
    main()
