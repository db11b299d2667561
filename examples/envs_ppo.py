"""PPO and MaskablePPO with their default settings on ``uavfog/Stop-v0``, scored against the
certified optimum on held-out scenarios (docs/envs.md "Reinforcement learning baselines").

Needs the ``rl`` extra (``pip install 'uavfog[rl]'``: stable-baselines3, sb3-contrib and
torch; a CPU build is enough). Both learners train with stable-baselines3's defaults
(``PPO("MlpPolicy", env)``, ``MaskablePPO("MlpPolicy", env)``; only the seed is set) on the
fast path of the environment (``stop_cost="field"``, ``certificate=False``; the other
options are the environment's defaults). They are then evaluated, deterministic policy, on
the environment's defaults (``stop_cost="solve"`` with ``best``, certificate on) over
held-out reset seeds, next to "stop at once" and TDO (best) on the same seeds: per policy
the gap ``L / L_glob - 1`` to the certified optimum, the steps, and whether every episode
terminated. stable-baselines3's own ``evaluate_policy`` is run as well, on the training
environment, and returns. Writes ``envs_ppo.csv`` (one row per policy and seed) and
``envs_ppo_training.csv`` (steps, wall and CPU time, load of each training run) to ``--out``.

    python examples/envs_ppo.py --out docs/figures --steps 100000
    python examples/envs_ppo.py --out /tmp/x --steps 2048 --held-out 3     # a smoke run
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path

import gymnasium
import numpy as np

from uavfog.envs import baselines
from uavfog.envs.stop import StopEnv

#: Reset seeds of the held-out evaluation (those of examples/envs_baselines.py).
HELD_OUT = 10_000
ENV_ID = "uavfog.envs:uavfog/Stop-v0"


def learners() -> dict:
    """The learners to train: PPO, and MaskablePPO when sb3-contrib is installed."""
    from stable_baselines3 import PPO

    out = {"PPO": PPO}
    try:
        from sb3_contrib import MaskablePPO
    except ImportError:
        print("sb3-contrib is not installed: MaskablePPO skipped")
    else:
        out["MaskablePPO"] = MaskablePPO
    return out


def train(name: str, cls, steps: int, seed: int, reward: str):
    """The learner trained for ``steps`` steps on the fast path; its training record."""
    env = gymnasium.make(ENV_ID, stop_cost="field", certificate=False, reward=reward)
    model = cls("MlpPolicy", env, seed=seed, verbose=0)
    load, wall, cpu = os.getloadavg()[0], time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    mean_return, _ = evaluate_policy(model, Monitor(env), n_eval_episodes=20, deterministic=True)
    record = {"learner": name, "reward": reward, "steps": steps, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1),
              "steps_per_s_wall": round(steps / wall), "load_at_start": round(load, 1),
              "evaluate_policy_mean_return": mean_return}
    print(f"{name}: {steps} steps in {wall:.1f} s wall ({cpu:.1f} s CPU, load {load:.1f}); "
          f"evaluate_policy returned, mean return {mean_return:.4f}", flush=True)
    return model, record


class LearnedPolicy:
    """The deterministic policy of a trained model; masked for MaskablePPO."""

    def __init__(self, env, model, masked: bool):
        self.env, self.model, self.masked = env, model, masked

    def act(self, obs, info) -> int:
        kwargs = {"action_masks": self.env.action_masks()} if self.masked else {}
        action, _ = self.model.predict(obs, deterministic=True, **kwargs)
        return int(action)


def evaluate(env: StopEnv, make_policy, seeds) -> list[dict]:
    """One episode per reset seed; the final info plus the steps taken (each episode must
    end within ``env.max_steps``)."""
    rows = []
    for seed in seeds:
        obs, info = env.reset(seed=int(seed))
        policy, steps = make_policy(env), 0
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
            steps += 1
            if terminated or truncated:
                break
            if steps > env.max_steps:
                raise AssertionError(f"seed {seed}: no end after {steps} steps")
        rows.append({"seed": int(seed), "steps": steps, "terminated": bool(terminated), **pick(info)})
    return rows


def pick(info: dict) -> dict:
    return {k: info[k] for k in ("scenario_seed", "L", "L_glob", "lower_bound", "gap", "certified_gap", "t_stop",
                                 "refused", "forced_stop")}


def table(rows: list[dict]) -> str:
    """The docs/envs.md table: per policy the mean and max gap, optimum hits, mean steps."""
    lines = ["| policy | mean gap to L_glob | max gap | at the optimum (gap <= 1e-9) | mean steps | ended by a refused move | all terminated |",
             "|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["policy"] for r in rows):
        mine = [r for r in rows if r["policy"] == name]
        gaps = np.array([r["gap"] for r in mine])
        lines.append(f"| {name} | {100 * gaps.mean():.2f} % | {100 * gaps.max():.2f} % | {int((gaps <= 1e-9).sum())}/{len(mine)} "
                     f"| {np.mean([r['steps'] for r in mine]):.1f} | {sum(r['refused'] for r in mine)} "
                     f"| {all(r['terminated'] for r in mine)} |")
    return "\n".join(lines)


def write_csv(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--steps", type=int, default=100_000, help="training steps per learner")
    ap.add_argument("--held-out", type=int, default=30, help="held-out reset seeds")
    ap.add_argument("--reward", default="sparse", help="the training reward mode (the evaluation scores L)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (the machine may be shared)")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = HELD_OUT + np.arange(args.held_out)
    evaluator = StopEnv()
    rows = []
    for name, make in (("stop at once", baselines.stop_at_once), ("TDO (best)", baselines.tdo_policy)):
        rows += [{"policy": name, **r} for r in evaluate(evaluator, make, seeds)]
    training = []
    for name, cls in learners().items():
        model, record = train(name, cls, args.steps, args.seed, args.reward)
        training.append(record)
        masked = name == "MaskablePPO"
        rows += [{"policy": f"{name} ({args.reward})", **r}
                 for r in evaluate(evaluator, lambda env, m=model, k=masked: LearnedPolicy(env, m, k), seeds)]
    write_csv(args.out / "envs_ppo.csv", rows)
    write_csv(args.out / "envs_ppo_training.csv", training)
    print(table(rows))


if __name__ == "__main__":
    main()
