"""Example 1: register the greedy heuristic, solve 20 batches, print its gap table and draw
the gap figure next to PSO and CA (``fig_gap.png`` and ``fig_gap.csv`` in ``--out``).

    python examples/greedy/gap_figure.py --out greedy-gap

Scenario r is the r-th batch of ``uavfog reproduce --quick`` (``paper`` preset); the lower
bound is the convex relaxation's certified bound (``formulations.assignment.relax``). The
runs are stored in ``OUT/results.sqlite``, so a second invocation only redraws. Installed
as a package (``pip install examples/greedy``: the ``uavfog.methods`` entry point), the
same figure is ``python -m compare.figures.fig_gap --quick --runs 20 --methods pso,ca
--extra-method greedy --out DIR``.
"""

import argparse
import csv
from pathlib import Path

import uavfog_greedy as greedy

from compare.figures.reproduce import reproduce
from formulations import registry

COMPARED = ("greedy", "pso", "ca")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="greedy-gap", help="output directory")
    parser.add_argument("--batches", type=int, default=20, help="scenarios (default 20)")
    args = parser.parse_args()
    if "greedy" not in registry.names("assignment"):  # not installed through the entry point
        registry.register(greedy.SPEC)
    summary = reproduce(args.out, profile="quick", runs=args.batches, only=["gap"], methods=COMPARED, write_report=False)
    by_method = summary["gap"]["by_method"]
    print(f"gap (S - LB) / LB over {args.batches} batches, LB from formulations.{summary['gap']['lower_bound_source']}")
    print(f"{'method':>8} {'n':>3} {'mean %':>8} {'median %':>9} {'max %':>8}")
    for method in COMPARED:
        s = by_method[method]
        print(f"{method:>8} {s['n']:>3} {100 * s['mean']:>8.3f} {100 * s['median']:>9.3f} {100 * s['max']:>8.3f}")
    with open(Path(args.out) / "fig_gap.csv") as fh:
        rows = [r for r in csv.DictReader(fh) if r["method"] == "greedy"]
    print("\ngreedy per batch:  run  objective  lower bound  gap %")
    for r in rows:
        print(f"{int(r['run']):>21} {float(r['objective']):>10.4f} {float(r['lower_bound']):>12.4f} {100 * float(r['gap']):>6.2f}")
    print(f"\nwrote {Path(args.out) / 'fig_gap.png'} and {Path(args.out) / 'fig_gap.csv'}")


if __name__ == "__main__":
    main()
