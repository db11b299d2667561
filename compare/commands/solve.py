"""``uavfog solve``: one assignment method on one batch at one position (INTERFACE.md).

Every method is a module with ``solve(scenario, *, at, settings, rng, callback)``; a module
may offer ``cli_settings(time_limit)`` to build its settings from the command line.
"""

from __future__ import annotations

import importlib
import sys

from compare.commands.common import add_seed, load_scenario, parse_point
from formulations.errors import InputError

METHODS = {
    "ran": "heuristics.ran",
    "ga": "heuristics.ga",
    "pso": "heuristics.pso",
    "ca": "heuristics.ca",
    "relax": "formulations.relax",
    "exact": "formulations.exact",
    "nlp": "formulations.nlp",
    "best": "formulations.best",
}


def method_module(name: str):
    """The module implementing method ``name`` (InputError if unknown or not built)."""
    if name not in METHODS:
        raise InputError(f"--method: unknown method {name!r} (expected one of {', '.join(METHODS)})")
    try:
        return importlib.import_module(METHODS[name])
    except ModuleNotFoundError as exc:
        if exc.name == METHODS[name]:
            raise InputError(f"--method: method {name!r} is not available in this build") from None
        raise


def register(sub) -> None:
    from compare.cli import add_json_flag

    p = sub.add_parser("solve", help="solve one batch at one UAV position")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("--method", required=True, help=" | ".join(METHODS))
    p.add_argument("--at", default=None, metavar="X,Y", help="UAV position in metres (default: the UAV start)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S", help="wall-clock limit for solvers that take one")
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    module = method_module(args.method)
    scen = load_scenario(args.scenario)
    at = parse_point(args.at, "--at", scen)
    if args.time_limit is not None and not args.time_limit > 0:
        raise InputError(f"--time-limit: must be > 0, got {args.time_limit}")
    settings = module.cli_settings(args.time_limit) if hasattr(module, "cli_settings") else None
    result = module.solve(scen, at=at, settings=settings, rng=args.seed, callback=_progress if not args.json else None)
    return result.to_json()


def _progress(record) -> None:
    print(f"\riteration {record.iteration}: best {record.best_objective:.6g}", end="", file=sys.stderr)
