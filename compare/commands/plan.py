"""``uavfog plan``: one trajectory planner on a scenario or a Moving AI map (docs/interface.md).

For a map, ``--from/--to`` are cells ``x,y`` and are required; for a scenario they are
metres and default to the UAV start and the target MD (docs/model.md section 7). Points of the
returned path are in the grid's unit: cells for maps, metres for scenarios. ``--octile``
(exact planner only) minimizes pure octile length. ``--ompl-planner`` applies to the OMPL
planner, which by default stops on its iteration budget (reproducible). ``--time-limit``
bounds the whole call, start-up and reading the input included (every planner; the planner
gets what is left; not reproducible when it binds: status
"time_limit" with the answer so far). An OMPL run without an exact solution returns an
empty path (status "time_limit" or "iteration_limit"). ``--option KEY=VALUE``
sets any field of the planner's settings. The command hands what was typed to the one plan
request (``formulations.request.resolve_plan``) and runs it.
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag, add_option_flag, add_seed
from formulations import registry
from formulations import request as requests
from formulations.core.errors import InputError, Labels

OMPL_PLANNERS = ("rrtstar", "bitstar", "informedrrtstar")
#: How the plan request names its inputs on the command line.
FLAGS = Labels({"planner": "--planner", "start": "--from", "goal": "--to", "endpoints": "--from/--to",
                "options": "--option", "time_limit": "--time-limit"})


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
    request = requests.resolve_plan(args.input, args.planner, start=args.from_, goal=args.to, options=args.option,
                                    defaults={"octile": args.octile, "planner": args.ompl_planner}, seed=args.seed,
                                    time_limit=args.time_limit, started=args.started, labels=FLAGS)
    return requests.plan(request).to_json()


def summarize(obj: dict) -> list[str]:
    """Planner, status, R, length, turns, bound, the path's ends, work and time."""
    return output.rows([
        ("planner", obj["planner"]), ("status", obj["status"]), ("message", obj.get("message") or None), ("R", output.number(obj["R"])),
        ("length", output.number(obj["length"])), ("turns", output.number(obj["turns"])),
        ("lower bound", output.number(obj["lower_bound"])), ("path", output.short(obj["path"]) if obj["path"] else "none"),
        ("iterations", output.number(obj.get("iterations"))), ("time", output.seconds(obj["solve_time_s"])),
        ("seed", output.number(obj.get("seed"))),
    ])
