"""Benchmark the Gymnasium environments (docs/envs.md "Speed", ``uavfog.envs``).

- Steps per second of ``Stop-v0`` without the final solve (target: >= 10,000 on the
  ``paper`` preset, one core): random moves among all 8 (refused ones included) with a slot
  cap no episode reaches, on the raw environment and through ``gymnasium.make`` (its
  order-enforcing and passive-checker wrappers), counted in CPU time of this process;
- the time of a reset (a new scenario each time: generation and the per-scenario tables);
- the time of the final solve (action "stop") without the certificate (one ``best`` solve
  at the stop) and with it (plus the certified global stop point, ``global_stop.solve``),
  on the first episode of a scenario (nothing cached), and again (cached);
- ``Assign-v0``: a reset and a step with the ``closed_form`` and the ``nlp`` completion.

Run: ``python benchmarks/bench_envs.py [--preset paper] [--steps 100000] [--solve-seeds 2]``.
The machine is shared: the load (``os.getloadavg``) is printed with the numbers.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium
import numpy as np

import uavfog.envs  # noqa: F401 (registers the ids)
from uavfog.envs.assign import AssignEnv
from uavfog.envs.stop import STOP, StopEnv


def steps_per_second(env, n_steps: int, seed: int = 0) -> float:
    """Random moves (never "stop") per CPU second."""
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).integers(STOP, size=n_steps).tolist()
    t0 = time.process_time()
    for a in actions:
        env.step(a)
    return n_steps / (time.process_time() - t0)


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def final_solve(preset: str, seed: int, certificate: bool) -> tuple[float, float]:
    """Wall time of "stop" after two moves, first (nothing cached) and second time."""
    env = StopEnv(preset=preset, certificate=certificate)
    times = []
    for _ in range(2):
        env.reset(seed=seed)
        env.step(0)
        env.step(0)
        times.append(timed(lambda: env.step(STOP)))
    return times[0], times[1]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--resets", type=int, default=10)
    ap.add_argument("--solve-seeds", type=int, default=2)
    args = ap.parse_args(argv)
    print(f"preset {args.preset}, load {os.getloadavg()[0]:.1f}")
    raw = StopEnv(preset=args.preset, certificate=False, slot_cap=10**9)
    made = gymnasium.make("uavfog/Stop-v0", preset=args.preset, certificate=False, slot_cap=10**9)
    print(f"Stop-v0 steps/s (CPU), raw env: {steps_per_second(raw, args.steps):,.0f}")
    print(f"Stop-v0 steps/s (CPU), gymnasium.make: {steps_per_second(made, args.steps):,.0f}")
    resets = [timed(lambda s=s: raw.reset(seed=s)) for s in range(args.resets)]
    print(f"Stop-v0 reset: median {1e3 * statistics.median(resets):.1f} ms (max {1e3 * max(resets):.1f} ms)")
    for certificate in (False, True):
        for seed in range(args.solve_seeds):
            first, again = final_solve(args.preset, seed, certificate)
            print(f"Stop-v0 final solve, certificate {certificate}, seed {seed}: {first:.2f} s first, {1e3 * again:.1f} ms cached")
    for completion in ("closed_form", "nlp"):
        env = AssignEnv(preset=args.preset, completion=completion, certificate=False)
        reset = timed(lambda: env.reset(seed=0))
        step = timed(lambda: env.step(env.action_space.sample()))
        print(f"Assign-v0 ({completion}): reset {1e3 * reset:.1f} ms, step {1e3 * step:.1f} ms")
    env = AssignEnv(preset=args.preset)
    env.reset(seed=0)
    print(f"Assign-v0 step with the certificate (best at the position): {timed(lambda: env.step(env.action_space.sample())):.2f} s")


if __name__ == "__main__":
    main()
