"""Model evaluation throughput: one vectorized call vs the straightforward per-task loop.

Peer: the plain Python loop over tasks and decisions of ``tests/test_model.py``
(``loop_objective``), measured in the same run on the same population of 64 decisions of
a ``paper`` batch. Prints task-evaluations per second and the ratio (target >= 50x).

Run: ``python benchmarks/bench_model.py [--seeds N]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from formulations.core import scenario as sc  # noqa: E402
from formulations.core.model import evaluate, links  # noqa: E402
from formulations.core.feasibility import random_decisions  # noqa: E402
from tests.test_model import loop_objective  # noqa: E402

POPULATION = 64


def best_time(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def measure(seed: int) -> tuple[int, float, float]:
    scen = sc.generate(sc.preset_params("paper"), seed, preset="paper")
    q = scen.mds[np.argmax([links(scen, m).can_offload.sum() for m in scen.mds])]
    link = links(scen, q)
    pop = random_decisions(scen, link, np.random.default_rng(seed), POPULATION)
    vec = evaluate(scen, pop, link=link).objective
    ref = np.array([loop_objective(scen, pop[k], q) for k in range(POPULATION)])
    assert np.allclose(vec, ref, rtol=1e-12), "vectorized and loop objectives differ"
    t_vec = best_time(lambda: evaluate(scen, pop, link=link), 20)
    t_loop = best_time(lambda: [loop_objective(scen, pop[k], q) for k in range(POPULATION)], 3)
    return scen.n_tasks, t_vec, t_loop


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    print(f"{'seed':>4} {'tasks':>5} {'vectorized ev/s':>16} {'loop ev/s':>12} {'ratio':>7}")
    ratios = []
    for seed in range(args.seeds):
        n, t_vec, t_loop = measure(seed)
        evals = n * POPULATION
        ratios.append(t_loop / t_vec)
        print(f"{seed:>4} {n:>5} {evals / t_vec:>16.3e} {evals / t_loop:>12.3e} {t_loop / t_vec:>6.1f}x")
    print(f"median ratio vectorized/loop: {np.median(ratios):.1f}x (target >= 50x)")


if __name__ == "__main__":
    main()
