"""The online policies of a stream on ``uavfog/Horizon-v0`` against the certified hindsight
optimum in its final ``info`` (docs/envs.md "Horizon-v0 baselines").

    python examples/horizon_baselines.py --preset small --epochs 10 --held-out 10 --out horizon.csv

Each policy (formulations.stream.policies) flies one episode per held-out reset seed
(10000, 10001, ...), under ``paper`` and ``rotary`` flight; every episode's row is written
to the CSV (policy, flight model, scenario seed, J, J_star, lower_bound, regret,
certified_regret) and the mean and largest regrets are printed as a table.
"""

from __future__ import annotations

import argparse
import csv

import gymnasium
import numpy as np

import uavfog.envs  # noqa: F401  (registers the ids)
from formulations.stream.policies import POLICIES
from uavfog.envs.horizon import OnlinePolicy

FIELDS = ("policy", "flight_model", "scenario_seed", "J", "J_star", "lower_bound", "regret", "certified_regret")


def episode(env, policy: str, seed: int) -> dict:
    obs, info = env.reset(seed=seed)
    agent = OnlinePolicy(env, policy)
    while True:
        obs, _, terminated, truncated, info = env.step(agent.act(obs, info))
        if terminated or truncated:
            return {"policy": policy, **{k: info[k] for k in FIELDS[2:]}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="small")
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--held-out", type=int, default=10, help="episodes per policy and flight model")
    ap.add_argument("--out", default="horizon_baselines.csv")
    args = ap.parse_args(argv)
    rows = []
    for model in ("paper", "rotary"):
        env = gymnasium.make("uavfog/Horizon-v0", preset=args.preset, epochs=args.epochs, flight_model=model)
        for policy in POLICIES:
            rows += [{**episode(env, policy, 10000 + k), "flight_model": model} for k in range(args.held_out)]
    with open(args.out, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    print("| flight | policy | mean regret | max regret | mean certified regret | at the optimum (regret <= 1e-9) |")
    print("|---|---|---|---|---|---|")
    for model in ("paper", "rotary"):
        for policy in POLICIES:
            mine = [r for r in rows if r["flight_model"] == model and r["policy"] == policy]
            regret = np.array([r["regret"] for r in mine])
            certified = np.array([r["certified_regret"] for r in mine])
            print(f"| {model} | {policy} | {100 * regret.mean():.4g} % | {100 * regret.max():.4g} % | "
                  f"{100 * certified.mean():.4g} % | {int((regret <= 1e-9).sum())}/{len(mine)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
