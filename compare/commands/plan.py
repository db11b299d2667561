"""``uavfog plan``: one trajectory planner on a scenario or a Moving AI map (docs/interface.md).

For a map, ``--from/--to`` are cells ``x,y`` and are required; for a scenario they are
metres and default to the UAV start and the target MD (docs/model.md section 7). Points of the
returned path are in the grid's unit: cells for maps, metres for scenarios. ``--octile``
(exact planner only) minimizes pure octile length. ``--ompl-planner`` applies to the OMPL
planner, which by default stops on its iteration budget (reproducible). ``--time-limit``
bounds the whole call, start-up and reading the input included (every planner; the planner
gets what is left, ``common.time_left``; not reproducible when it binds: status
"time_limit" with the answer so far). An OMPL run without an exact solution returns an
empty path (status "time_limit" or "iteration_limit"). ``--option KEY=VALUE``
sets any field of the planner's settings. The work is ``compare.actions.plan``.
"""

from __future__ import annotations


import numpy as np

from compare import actions
from compare.commands import output
from compare.commands.common import (add_json_flag, add_option_flag, add_seed, load_scenario, option, option_values,
                                     time_left)
from compare.options import describe
from formulations import registry
from formulations.core.errors import InputError
from formulations.paths.graph import validate_endpoints

OMPL_PLANNERS = ("rrtstar", "bitstar", "informedrrtstar")


def register(sub) -> None:
    p = sub.add_parser("plan", help="plan the UAV trajectory on a scenario or a Moving AI map")
    p.add_argument("input", help="scenario file (JSON), Moving AI map (.map) or a shipped map's name (uavfog maps)")
    p.add_argument("--planner", required=True, help=" | ".join(registry.names("planner")))
    p.add_argument("--from", dest="from_", default=None, metavar="X,Y", help="start: cell (map) or metres (scenario)")
    p.add_argument("--to", default=None, metavar="X,Y", help="goal: cell (map) or metres (scenario)")
    p.add_argument("--octile", action="store_true", help="exact planner: pure 8-connected length, no turn cost")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="wall-clock limit of the whole call: the answer so far, status time_limit (default: none)")
    p.add_argument("--ompl-planner", default="bitstar", choices=OMPL_PLANNERS)
    add_option_flag(p, what="the planner's")
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    if args.octile and args.planner != "exact":
        raise InputError("--octile: only the exact planner has an octile mode")
    if (args.from_ is None) != (args.to is None):
        raise InputError("--from/--to: give both or neither")
    with option("--planner"):
        spec = registry.get("planner", args.planner)
    spec.time_limit(args.time_limit, "--time-limit")
    where, start, goal = _problem(args)
    try:
        grid, first, last, _ = actions.plan_problem(where, start, goal)
        validate_endpoints(grid, first, last)
    except InputError as exc:
        raise InputError(f"{args.input}: --from/--to: {exc}") from None
    values = {**_command_settings(spec, args), **option_values(args.option)}
    result = actions.plan(where, spec.name, start=start, goal=goal, options=values, time_limit=time_left(args),
                          seed=args.seed, option="--option")
    return result.to_json()


def _problem(args):
    """The grid (a map) or the scenario, and the start and goal as given (cells or metres)."""
    if actions.is_map(args.input):
        grid = actions.load_map(args.input)
        if args.from_ is None:
            raise InputError(f"{args.input}: --from/--to: a map needs start and goal cells")
        return grid, _cell(args.from_, "--from"), _cell(args.to, "--to")
    scen = load_scenario(args.input, args)
    if args.from_ is None:
        return scen, None, None
    return scen, _numbers(args.from_, "--from"), _numbers(args.to, "--to")


def _command_settings(spec, args) -> dict:
    """``--octile`` and ``--ompl-planner`` as settings, where the planner's settings have them."""
    keys = {i.key for i in describe(spec.settings_class())}
    values = {"octile": args.octile, "planner": args.ompl_planner}
    return {k: v for k, v in values.items() if k in keys}


def _numbers(text: str, option: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (2,) or not np.all(np.isfinite(values)):
        raise InputError(f"{option}: expected two numbers 'x,y', got {text!r}")
    return values


def _cell(text: str, option: str) -> tuple[int, int]:
    values = _numbers(text, option)
    if not np.all(values == np.round(values)):
        raise InputError(f"{option}: a map cell needs two integers 'x,y', got {text!r}")
    if not np.all(np.abs(values) < 2**31):
        raise InputError(f"{option}: cell {text} outside any map")
    return int(values[0]), int(values[1])


def summarize(obj: dict) -> list[str]:
    """Planner, status, R, length, turns, bound, the path's ends, work and time."""
    return output.rows([
        ("planner", obj["planner"]), ("status", obj["status"]), ("message", obj.get("message") or None), ("R", output.number(obj["R"])),
        ("length", output.number(obj["length"])), ("turns", output.number(obj["turns"])),
        ("lower bound", output.number(obj["lower_bound"])), ("path", output.short(obj["path"]) if obj["path"] else "none"),
        ("iterations", output.number(obj.get("iterations"))), ("time", output.seconds(obj["solve_time_s"])),
        ("seed", output.number(obj.get("seed"))),
    ])
