"""Benchmark the Gymnasium environments (docs/envs.md "Speed", ``uavfog.envs``).

- Training steps per second of ``Stop-v0`` (a random policy over the allowed actions,
  "stop" included, episode after episode with resets, through ``gymnasium.make``):
  * without the final solves: the fast path (``stop_cost="field"``, ``certificate=False``)
    on a warm ``scenario_pool`` (every field cached), and with a new scenario every episode
    (the closed-form field computed at each reset);
  * with the final solves (``stop_cost="solve"``: a ``best`` solve at each new (scenario,
    stop cell)), without and with the certificate (the certified global stop point once per
    scenario);
  each for ``--seconds`` seconds of wall time, counted in wall and CPU time;
- the time of one closed-form field (every reachable cell of a scenario), and its values
  against ``best``'s objective at ``--compare-cells`` random positions of ``--compare-seeds``
  scenarios per preset (``S_field / S_best``: how much the fast path's stop cost is above
  the certified method's);
- ``Assign-v0``: a reset and a step with the ``closed_form`` and the ``nlp`` completion.

Run: ``python benchmarks/bench_envs.py [--preset small] [--seconds 30] [--solve-presets small]``.
The machine is shared: the load (``os.getloadavg``) is printed with the numbers.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium
import numpy as np

from formulations.assignment import best
from uavfog.envs import baselines, field
from uavfog.envs.assign import AssignEnv
from uavfog.envs.stop import StopEnv

ENV_ID = "uavfog.envs:uavfog/Stop-v0"


def training_rate(env, seconds: float, seed: int = 0) -> dict:
    """Steps of the random policy in ``seconds`` of wall time: steps per wall and CPU second."""
    rng = np.random.default_rng(seed)
    policy = baselines.RandomPolicy(rng)
    steps = episodes = 0
    load, wall, cpu = os.getloadavg()[0], time.perf_counter(), time.process_time()
    while time.perf_counter() - wall < seconds:
        obs, info = env.reset(seed=int(rng.integers(2**31)))
        while True:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
            steps += 1
            if terminated or truncated:
                break
        episodes += 1
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return {"steps": steps, "episodes": episodes, "wall": steps / wall, "cpu": steps / cpu, "load": load}


def show(label: str, r: dict) -> None:
    print(f"{label}: {r['wall']:,.0f} steps/s wall, {r['cpu']:,.0f} steps/s CPU ({r['steps']} steps, "
          f"{r['episodes']} episodes, load {r['load']:.1f})", flush=True)


def field_against_best(preset: str, seeds: int, cells: int) -> np.ndarray:
    """``S_field / S_best`` at ``q0`` and ``cells`` random reachable cells of each scenario."""
    env, rng, ratios = StopEnv(preset=preset, stop_cost="field", certificate=False), np.random.default_rng(0), []
    for seed in range(seeds):
        env.reset(seed=seed)
        f = env.cost_field()["field"]
        for k in [0, *rng.choice(np.arange(1, len(f.positions)), size=cells, replace=False)]:
            res = best.solve(env.scenario, at=f.positions[k], rng=0)
            ratios.append(f.S[k] / res.objective)
    return np.array(ratios)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="small", help="preset of the fast-path measures")
    ap.add_argument("--seconds", type=float, default=30.0, help="wall time of each steps/s measure")
    ap.add_argument("--pool", type=int, default=20, help="scenario_pool of the warm measure")
    ap.add_argument("--solve-presets", default="small", help="presets of the measures with final solves (comma list)")
    ap.add_argument("--compare-presets", default="small,paper", help="presets of the field-against-best comparison")
    ap.add_argument("--compare-seeds", type=int, default=5)
    ap.add_argument("--compare-cells", type=int, default=4)
    args = ap.parse_args(argv)
    print(f"preset {args.preset}, load {os.getloadavg()[0]:.1f}")
    warm = gymnasium.make(ENV_ID, preset=args.preset, stop_cost="field", certificate=False, scenario_pool=args.pool)
    training_rate(warm, min(args.seconds, 60.0))  # fills the pool's fields
    show(f"Stop-v0 without final solves, warm scenario_pool={args.pool}", training_rate(warm, args.seconds))
    fresh = gymnasium.make(ENV_ID, preset=args.preset, stop_cost="field", certificate=False)
    show("Stop-v0 without final solves, a new scenario every episode (field at each reset)", training_rate(fresh, args.seconds))
    env = fresh.unwrapped
    t0 = time.perf_counter()
    for seed in range(5):
        env.reset(seed=100 + seed)
        field.compute(env.scenario, env.cost_field()["field"].positions)
    print(f"closed-form field of one scenario ({args.preset}): {1e3 * (time.perf_counter() - t0) / 5:.1f} ms "
          f"({len(env.cost_field()['field'].positions)} positions)")
    for preset in filter(None, args.compare_presets.split(",")):
        r = field_against_best(preset, args.compare_seeds, args.compare_cells)
        print(f"S_field / S_best ({preset}, {len(r)} positions of {args.compare_seeds} scenarios): median {np.median(r):.5f}, "
              f"max {r.max():.5f}, min {r.min():.5f}, equal to best within 1e-9 at {int((np.abs(r - 1) <= 1e-9).sum())}", flush=True)
    for preset in filter(None, args.solve_presets.split(",")):
        for certificate in (False, True):
            made = gymnasium.make(ENV_ID, preset=preset, certificate=certificate)
            show(f"Stop-v0 with final solves ({preset}, best at each new stop cell, certificate {certificate})",
                 training_rate(made, args.seconds))
    for completion in ("closed_form", "nlp"):
        a = AssignEnv(preset=args.preset, completion=completion, certificate=False)
        t0 = time.perf_counter()
        a.reset(seed=0)
        t1 = time.perf_counter()
        a.step(a.action_space.sample())
        print(f"Assign-v0 ({completion}): reset {1e3 * (t1 - t0):.1f} ms, step {1e3 * (time.perf_counter() - t1):.1f} ms")


if __name__ == "__main__":
    main()
