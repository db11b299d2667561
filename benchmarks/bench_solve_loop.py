"""The heuristics' solve loop: ``python benchmarks/bench_solve_loop.py [--methods ca,pso,ga]``.

CA, PSO and GA (and RAN with ``--methods``) at their defaults on the ``paper`` batches of
seeds ``--seeds`` (default 0-2), each with rng 0 .. ``--rngs - 1`` (default 5): 45 solves.
One solve of each method runs first, untimed (the compiled kernels loaded). Prints the
loop's CPU seconds and a digest of every answer (decision arrays and objective), so two
source trees can be compared on the same floats: run it with each tree's interpreter, one
after the other, several times (docs/benchmarks.md section 8). Only the methods' ``solve``
and ``formulations.core.scenario.generate`` are used, so the script runs on older trees too.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import time

import numpy as np

from formulations.core.scenario import generate, preset_params

FIELDS = ("site", "channels", "p_md", "f_md", "p_uav", "f_uav")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--methods", default="ca,pso,ga", help="comma-separated: ran, ca, pso, ga")
    parser.add_argument("--seeds", type=int, default=3, help="paper batches 0 .. SEEDS - 1")
    parser.add_argument("--rngs", type=int, default=5, help="rng 0 .. RNGS - 1 per batch")
    args = parser.parse_args()
    modules = [importlib.import_module(f"heuristics.assignment.{m}") for m in args.methods.split(",")]
    scens = [generate(preset_params("paper"), s, preset="paper") for s in range(args.seeds)]
    for module in modules:
        module.solve(scens[0], rng=99)
    cpu = time.process_time()
    results = [module.solve(scen, rng=r) for scen in scens for r in range(args.rngs) for module in modules]
    cpu = time.process_time() - cpu
    digest = hashlib.sha256()  # outside the timed loop
    for res in results:
        for name in FIELDS:
            digest.update(np.ascontiguousarray(getattr(res.decision, name)).tobytes())
        digest.update(np.float64(res.objective).tobytes())
    print(f"{len(results)} solves ({args.methods}): solve loop CPU {cpu:.3f} s, answers digest {digest.hexdigest()[:16]}")


if __name__ == "__main__":
    main()
