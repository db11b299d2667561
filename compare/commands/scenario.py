"""``uavfog scenario``: write a seeded scenario file (docs/interface.md "Scenarios").
The scenario itself is ``formulations.sources.make_scenario``."""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag, seed_type
from formulations.core import jsonfile
from formulations.core import scenario as scenario_io
from formulations.core.errors import InputError, named
from formulations.sources import make_scenario
from formulations.stream.model import check_epoch, epoch_batch


def register(sub) -> None:
    p = sub.add_parser("scenario", help="generate a scenario file from a preset and a seed")
    p.add_argument("--preset", default="paper", help="paper | small (default: paper)")
    p.add_argument("--seed", type=seed_type, required=True, help="random seed >= 0: same seed, same file")
    p.add_argument("--eps", type=float, default=None, help="fix the weight eps instead of drawing it (same as --set eps=X)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a parameter (repeatable)")
    p.add_argument("--map", default=None, metavar="FILE.map", help="take the obstacle grid from a Moving AI map (a file, or a shipped map's name: uavfog maps)")
    p.add_argument("--epoch", type=int, default=0, metavar="E",
                   help="write epoch E's batch of the seed's stream (default 0: the seed's own batch)")
    p.add_argument("--out", required=True, help="output file (JSON)")
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    with named("--preset"):
        scenario_io.preset_params(args.preset)
    with named("--set"):
        overrides = parse_set_option(args.set)
        scenario_io.preset_params(args.preset, overrides)
    with named("--epoch"):
        check_epoch(args.epoch)
    scen = make_scenario(args.preset, args.seed, eps=args.eps, overrides=overrides, map_path=args.map)
    scen = epoch_batch(scen, args.epoch)
    scenario_io.save(scen, args.out)
    return {"out": args.out, "preset": scen.preset, "seed": scen.seed, "epoch": args.epoch, "n_tasks": scen.n_tasks,
            "K": scen.K, "G": scen.params.G, "n_obstacles": int(scen.grid.blocked.sum()), "eps": scen.params.eps,
            "n_uav": scen.n_uav}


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


def summarize(obj: dict) -> list[str]:
    return output.rows([
        ("written", obj["out"]), ("preset", obj["preset"]), ("seed", output.number(obj["seed"])),
        ("epoch", output.number(obj["epoch"]) if obj["epoch"] else None),
        ("tasks", output.number(obj["n_tasks"])), ("MDs (K)", output.number(obj["K"])), ("UAVs", output.number(obj["n_uav"])),
        ("grid", f"{obj['G']} x {obj['G']} cells, {obj['n_obstacles']} blocked"), ("eps", output.number(obj["eps"])),
    ])
