"""Benchmark of the paper's heuristics: ``python benchmarks/bench_heuristics.py``.

On ``--batches`` seeded ``paper`` batches (UAV at its start):

1. our PSO (Algorithm 1, default settings) against pymoo's PSO
   (``pymoo.algorithms.soo.nonconvex.pso.PSO``) on the same objective (the same unit-cube
   encoding, decode, repair, fixed channel draw and model evaluation,
   ``heuristics.assignment.encoding.Problem``) with the same evaluation budget: the number of
   evaluations our PSO used, and the full 100 x 40. pymoo runs twice: its defaults
   (adaptive inertia) and Algorithm 1's constants (w = 0.65, c1 = c2 = 2, not adaptive);
2. iterations to converge of our PSO and our GA: the iteration at which the xi rule
   stops the run, and, in a 100-iteration run, the first iteration whose best objective is
   within 1 % of that run's final value (the paper reads about 25 for PSO, 35 for GA);
3. mean objective of RAN, GA, PSO and CA (the paper claims CA up to -30 % vs GA/PSO).

Needs the ``benchmark`` extra (pymoo). Prints markdown tables to stdout.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from formulations.core.model import links
from formulations.core.scenario import generate, preset_params
from heuristics.assignment import ca, ga, pso, ran
from heuristics.assignment.encoding import Problem, random_channels
from formulations.core.termination import Termination

FULL = dict(termination=Termination(max_iterations=100, patience=10**6))


def timed(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, its wall seconds and its CPU seconds (CPU time is robust to a busy machine)."""
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - wall, time.process_time() - cpu


def pymoo_pso(scen, seed: int, n_eval: int, **algo_options) -> float:
    """pymoo's PSO on our objective; returns its best objective."""
    from pymoo.algorithms.soo.nonconvex.pso import PSO
    from pymoo.core.problem import Problem as PymooProblem
    from pymoo.optimize import minimize

    gen = np.random.default_rng(seed)
    problem = Problem(scen, links(scen), random_channels(scen, gen), gen)
    n = scen.n_tasks

    class Objective(PymooProblem):
        def __init__(self):
            super().__init__(n_var=n + problem.n_reals, n_obj=1, xl=0.0, xu=1.0)

        def _evaluate(self, x, out, *args, **kwargs):
            out["F"] = problem.fitness(pso.sites_from_positions(x[:, :n], False), x[:, n:])[0]

    res = minimize(Objective(), PSO(pop_size=40, **algo_options), ("n_eval", n_eval), seed=seed, verbose=False)
    return float(np.min(res.F))


def first_within(history, rel: float) -> int:
    h = np.asarray(history)
    return int(np.argmax(h <= h[-1] * (1 + rel))) + 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=20)
    args = parser.parse_args()
    scens = [generate(preset_params("paper"), s, preset="paper") for s in range(args.batches)]

    rows = {k: [] for k in ("ours", "ours_full", "pm_def", "pm_alg1", "pm_def_full", "pm_alg1_full")}
    conv = {"pso_stop": [], "ga_stop": [], "pso_1pct": [], "ga_1pct": []}
    objectives = {"ran": [], "ga": [], "pso": [], "ca": []}
    for seed, scen in enumerate(scens):
        ours, t, c = timed(pso.solve, scen, rng=seed)
        rows["ours"].append((ours.objective, t, c, ours.iterations, ours.n_evaluations))
        full, t, c = timed(pso.solve, scen, settings=pso.PsoSettings(**FULL), rng=seed)
        rows["ours_full"].append((full.objective, t, c, full.iterations, full.n_evaluations))
        for key, budget in (("", ours.n_evaluations), ("_full", full.n_evaluations)):
            f, t, c = timed(pymoo_pso, scen, seed, budget)
            rows["pm_def" + key].append((f, t, c, budget // 40, budget))
            f, t, c = timed(pymoo_pso, scen, seed, budget, w=0.65, c1=2.0, c2=2.0, adaptive=False)
            rows["pm_alg1" + key].append((f, t, c, budget // 40, budget))
        g = ga.solve(scen, rng=seed)
        g_full = ga.solve(scen, settings=ga.GaSettings(**FULL), rng=seed)
        conv["pso_stop"].append(ours.iterations)
        conv["ga_stop"].append(g.iterations)
        conv["pso_1pct"].append(first_within(full.history, 0.01))
        conv["ga_1pct"].append(first_within(g_full.history, 0.01))
        objectives["ran"].append(ran.solve(scen, rng=seed).objective)
        objectives["ga"].append(g.objective)
        objectives["pso"].append(ours.objective)
        objectives["ca"].append(ca.solve(scen, rng=seed).objective)

    print(f"## PSO vs pymoo PSO, {args.batches} paper batches (same objective, same evaluations)\n")
    print("| run | median wall ms | median CPU ms | mean objective | mean obj / ours | batches ours better or equal | iterations (mean) | evaluations (mean) |")
    print("|---|---|---|---|---|---|---|---|")
    labels = {"ours": "ours, default (xi rule)", "pm_def": "pymoo defaults, same evals", "pm_alg1": "pymoo Alg.1 constants, same evals",
              "ours_full": "ours, 100 iterations", "pm_def_full": "pymoo defaults, 4000 evals", "pm_alg1_full": "pymoo Alg.1 constants, 4000 evals"}
    for key, label in labels.items():
        a = np.array(rows[key])
        mine = np.array(rows["ours_full" if key.endswith("full") else "ours"])[:, 0]
        print(f"| {label} | {np.median(a[:, 1]) * 1e3:.1f} | {np.median(a[:, 2]) * 1e3:.1f} | {a[:, 0].mean():.4f} | "
              f"{np.mean(a[:, 0] / mine):.4f} | {int(np.sum(mine <= a[:, 0] * (1 + 1e-12)))}/{len(a)} | "
              f"{a[:, 3].mean():.1f} | {a[:, 4].mean():.0f} |")
    for other in ("pm_def", "pm_alg1"):
        ratio = np.median(np.array(rows[other])[:, 2]) / np.median(np.array(rows["ours"])[:, 2])
        print(f"\n{labels[other]}: median CPU time / ours = {ratio:.1f}")

    print("\n## Iterations to converge (mean / median)\n")
    print("| method | xi rule stop | first within 1 % of the 100-iteration value |")
    print("|---|---|---|")
    for m in ("pso", "ga"):
        s, w = np.array(conv[f"{m}_stop"]), np.array(conv[f"{m}_1pct"])
        print(f"| {m.upper()} | {s.mean():.1f} / {np.median(s):.0f} | {w.mean():.1f} / {np.median(w):.0f} |")

    print("\n## Mean objective S(q) by method\n")
    print("| method | mean objective | vs RAN | vs PSO |")
    print("|---|---|---|---|")
    base, p = np.array(objectives["ran"]), np.array(objectives["pso"])
    for m, vals in objectives.items():
        v = np.array(vals)
        print(f"| {m.upper()} | {v.mean():.4f} | {np.mean(v / base - 1) * 100:+.1f} % | {np.mean(v / p - 1) * 100:+.1f} % |")
    c, g = np.array(objectives["ca"]), np.array(objectives["ga"])
    print(f"\nCA vs PSO per batch: best {np.min(c / p - 1) * 100:+.1f} %, worst {np.max(c / p - 1) * 100:+.1f} %, "
          f"CA better in {int(np.sum(c < p))}/{len(c)}; CA vs GA mean {np.mean(c / g - 1) * 100:+.1f} %")


if __name__ == "__main__":
    main()
