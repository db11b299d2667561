"""``uavfog scenario``: write a seeded scenario file (docs/interface.md "Scenarios")."""

from __future__ import annotations

from compare.commands.common import option, seed_type
from formulations.core import scenario as scenario_io
from formulations.core import jsonfile
from formulations.core.errors import InputError


def register(sub) -> None:
    from compare.cli import add_json_flag

    p = sub.add_parser("scenario", help="generate a scenario file from a preset and a seed")
    p.add_argument("--preset", default="paper", help="paper | small (default: paper)")
    p.add_argument("--seed", type=seed_type, required=True, help="random seed >= 0: same seed, same file")
    p.add_argument("--eps", type=float, default=None, help="fix the weight eps instead of drawing it (same as --set eps=X)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter (repeatable)")
    p.add_argument("--map", default=None, metavar="FILE.map", help="take the obstacle grid from a Moving AI map")
    p.add_argument("--out", required=True, help="output file (JSON)")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args) -> dict:
    with option("--preset"):
        scenario_io.preset_params(args.preset)
    with option("--set"):
        overrides = parse_set_option(args.set)
        params = scenario_io.preset_params(args.preset, overrides)
    eps = scenario_io.fixed_eps(overrides, args.eps)
    if args.map:
        scen = scenario_io.scenario_from_map(args.map, params, args.seed, eps=eps)
    else:
        scen = scenario_io.generate(params, args.seed, preset=args.preset, eps=eps)
    scenario_io.save(scen, args.out)
    return {"out": args.out, "preset": scen.preset, "seed": scen.seed, "n_tasks": scen.n_tasks,
            "K": scen.K, "G": scen.params.G, "n_obstacles": int(scen.grid.blocked.sum()), "eps": scen.params.eps}


def parse_set_option(items) -> dict:
    """Parse ``--set key=value`` items; values are JSON literals or bare strings."""
    out = {}
    for item in items or ():
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise InputError(f"expected key=value, got {item!r}")
        try:
            out[key] = jsonfile.loads(raw)
        except (ValueError, RecursionError):
            out[key] = raw
    return out
