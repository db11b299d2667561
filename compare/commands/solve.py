"""``uavfog solve``: one assignment method on one batch at one position (docs/interface.md).

Every method is a registered module with ``solve(scenario, *, at, settings, rng, callback)``
(``formulations.registry``); its settings are built from the registry's spec.
"""

from __future__ import annotations

import math

from compare.commands.common import add_seed, load_scenario, option, parse_point
from compare.progress import Progress
from formulations.core.errors import InputError
from formulations import registry


def register(sub) -> None:
    from compare.cli import add_json_flag

    p = sub.add_parser("solve", help="solve one batch at one UAV position")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("--method", required=True, help="a registered assignment method: " + " | ".join(registry.names("assignment")))
    p.add_argument("--at", default=None, metavar="X,Y", help="UAV position in metres (default: the UAV start)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S", help="wall-clock limit for solvers that take one")
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    with option("--method"):
        spec = registry.get("assignment", args.method)
    scen = load_scenario(args.scenario)
    at = parse_point(args.at, "--at", scen)
    if args.time_limit is not None and not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise InputError(f"--time-limit: must be a finite number > 0, got {args.time_limit}")
    with option("--time-limit"):
        settings = spec.make_settings(time_limit=args.time_limit)
    with Progress(f"solve {spec.name}", unit="iteration") as bar:
        def show(record):
            bar.update(record.iteration, f"best {record.best_objective:.6g}")

        result = spec.entry(scen, at=at, settings=settings, rng=args.seed, callback=show)
    return result.to_json()
