"""Baselines and a learner on ``uavfog/Stop-v0`` against the certified optimum (docs/envs.md).

Policies: random (uniform over allowed actions), "fly to the target MD and stop" (the
paper's CA mission on the grid), TDO (the stop search on the straight path, with ``best``),
stop at once, and tabular Double Q-learning (``uavfog.envs.learning``, numpy only) over a
coarse discretisation of the observation. Each is scored by its gap ``L / L_glob - 1`` to the certified global stop on
held-out scenario seeds. Writes ``envs_baselines.csv`` (one row per policy and seed),
``envs_learning.csv`` (the learner's held-out mean L and gap after every block of
training episodes) and ``envs_learning.png`` (that curve, with the certified optimum
``mean L_glob`` as a line) to ``--out``.

    python examples/envs_baselines.py --out docs/figures       # ~ a few minutes on a CPU
    python examples/envs_baselines.py --out /tmp/x --quick     # a smoke run
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from formulations.core.scenario import preset_params
from uavfog.envs import baselines
from uavfog.envs.learning import STOP_STATES, DoubleQ, QPolicy, explore_rate, q_learning_episode
from uavfog.envs.stop import STOP, StopEnv

#: Reset seeds of the held-out evaluation and of the training scenarios (disjoint ranges).
HELD_OUT, TRAIN = 10_000, 0


def evaluate(env, make_policy, seeds) -> list[dict]:
    return [baselines.run_episode(env, make_policy, seed=int(s)) for s in seeds]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--preset", default="small")
    ap.add_argument("--M-factor", type=float, default=1.0, help="the effective mass M times this (docs/model.md section 7)")
    ap.add_argument("--held-out", type=int, default=30, help="held-out scenario seeds")
    ap.add_argument("--train-scenarios", type=int, default=40)
    ap.add_argument("--episodes", type=int, default=600, help="training episodes (0: the baselines only)")
    ap.add_argument("--block", type=int, default=50, help="training episodes between evaluations")
    ap.add_argument("--quick", action="store_true", help="4 held-out seeds, 40 episodes")
    args = ap.parse_args(argv)
    if args.quick:
        args.held_out, args.train_scenarios, args.episodes, args.block = 4, 4, 40, 20
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    held_out = HELD_OUT + np.arange(args.held_out)
    overrides = {"M": preset_params(args.preset).M * args.M_factor}
    evaluator = StopEnv(preset=args.preset, overrides=overrides)
    trainer = StopEnv(preset=args.preset, overrides=overrides, certificate=False)
    policies = {
        "random": lambda env: baselines.RandomPolicy(rng),
        "fly to target (CA)": baselines.target_policy,
        "TDO (best)": baselines.tdo_policy,
        "stop at once": baselines.stop_at_once,
    }
    rows = []
    for name, make in policies.items():
        rows += [{"policy": name, "seed": int(s), **pick(info)} for s, info in zip(held_out, evaluate(evaluator, make, held_out))]
    if args.episodes == 0:  # baselines only
        write_csv(args.out / "envs_baselines.csv", rows)
        print(table(rows))
        return
    # Q-learning: Q starts at the mean return of random warm-up episodes (neither optimistic nor pessimistic)
    warm = [baselines.run_episode(trainer, policies["random"], seed=int(TRAIN + k % args.train_scenarios))["L"] for k in range(20)]
    learner = DoubleQ(STOP_STATES, STOP + 1, -float(np.mean(warm)))
    curve = []
    for episode in range(args.episodes + 1):
        if episode % args.block == 0:
            Q = learner.Q
            infos = evaluate(evaluator, lambda env: QPolicy(Q), held_out)
            curve.append({"episodes": episode, "mean_L": float(np.mean([i["L"] for i in infos])),
                          "mean_gap": float(np.mean([i["gap"] for i in infos])),
                          "mean_L_glob": float(np.mean([i["L_glob"] for i in infos])),
                          "mean_lower_bound": float(np.mean([i["lower_bound"] for i in infos]))})
            print(f"episode {episode}: held-out mean L {curve[-1]['mean_L']:.4f}, mean gap {100 * curve[-1]['mean_gap']:.2f} %", flush=True)
        if episode < args.episodes:
            q_learning_episode(trainer, learner, seed=int(TRAIN + rng.integers(args.train_scenarios)),
                               explore=explore_rate(episode, args.episodes), rng=rng)
    rows += [{"policy": "Q-learning", "seed": int(s), **pick(info)} for s, info in zip(held_out, infos)]
    write_csv(args.out / "envs_baselines.csv", rows)
    write_csv(args.out / "envs_learning.csv", curve)
    plot(args.out / "envs_learning.png", curve, rows)
    print(table(rows))


def pick(info: dict) -> dict:
    return {k: info[k] for k in ("scenario_seed", "L", "L_glob", "lower_bound", "gap", "certified_gap", "t_stop")}


def write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def table(rows: list[dict]) -> str:
    """The docs/envs.md table: mean and max gap per policy, and how often it hits L_glob."""
    lines = ["| policy | mean gap to L_glob | max gap | episodes at the optimum (gap <= 1e-9) |", "|---|---|---|---|"]
    for name in dict.fromkeys(r["policy"] for r in rows):
        gaps = np.array([r["gap"] for r in rows if r["policy"] == name])
        lines.append(f"| {name} | {100 * gaps.mean():.2f} % | {100 * gaps.max():.2f} % | {int((gaps <= 1e-9).sum())}/{len(gaps)} |")
    return "\n".join(lines)


def plot(path: Path, curve: list[dict], rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.6))
    x = [c["episodes"] for c in curve]
    ax.plot(x, [c["mean_L"] for c in curve], "o-", label="Q-learning (greedy), held-out mean L")
    ax.axhline(curve[-1]["mean_L_glob"], color="k", lw=1.5, label="certified optimum, mean L_glob")
    for name, style in (("fly to target (CA)", ":"), ("random", "--")):
        ax.axhline(np.mean([r["L"] for r in rows if r["policy"] == name]), ls=style, color="grey", lw=1, label=name)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("mean mission cost L (s-equivalent)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
