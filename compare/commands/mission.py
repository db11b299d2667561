"""``uavfog mission``: plan, fly and stop (docs/interface.md "Mission", docs/model.md sections 7-9).

The command hands what was typed to the one mission request
(``formulations.mission.request.resolve_mission``) and runs it through the one mission entry
point ``formulations.mission.run.run``. ``--method ca|tdo|aco|ours|global|kmeans|stay`` picks one of its
combinations (``formulations.mission.request.combinations``); ``--planner``, ``--assign``
and ``--stop`` set or override its parts (default: the paper's TDO, ``request.default()``). ``--planner straight``
ignores obstacles (the paper's obstacle-free setting; see ``formulations.mission.run``).
``--search scan`` runs the paper's every-slot Algorithm 3 instead of the exact bound search.
``--stop global`` (``--method global`` with ``best``) is the certified best stop over every
reachable free cell (docs/model.md section 9; a fleet's certified placement, section 13);
``--stop kmeans`` and ``--stop stay`` are the fleet baselines (section 13); these take no
planner, search or jobs option. A fleet flies these or ``--method tdo`` (per-UAV TDO).
``--time-limit S`` bounds the whole call. Progress of long missions goes to stderr
(``compare.progress``).
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag, add_option_flag, add_seed
from compare.progress import Progress
from formulations.mission import fleet_stop, global_stop
from formulations.mission import run as mission
from formulations.mission.request import PLACEMENTS, STOPS, combinations, default, method_name, resolve_mission, usable
from formulations.core.errors import Labels

#: How the mission request names its inputs on the command line.
FLAGS = Labels({"method": "--method", "planner": "--planner", "assign": "--assign", "stop": "--stop",
                "search": "--search", "jobs": "--jobs", "time_limit": "--time-limit",
                "assign_options": "--assign-option", "planner_options": "--planner-option",
                "stop_options": "--stop-option"})


def register(sub) -> None:
    p = sub.add_parser("mission", help="plan a path to the target MD and choose the stop point (TDO or global)")
    p.add_argument("scenario", help="scenario file (JSON)")
    base = default()
    p.add_argument("--method", default=None,
                   help=" | ".join(combinations()) + f" (a combination; default {method_name(base)})")
    p.add_argument("--planner", default=None, help=" | ".join(usable("planner")) + f" (default {base.planner})")
    p.add_argument("--assign", default=None, help=" | ".join(usable("assignment")) + f" (default {base.assign})")
    p.add_argument("--stop", default=None, help=" | ".join(STOPS) + " (path end, stop search on the path, "
                   f"best stop anywhere, k-means placement, stay at the starts; default {base.stop})")
    p.add_argument("--search", default=None, help="bound (exact, few solves; default) | scan (every slot)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes of the bound search (1 to 4 per core, default 1; the same stop for any N)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="wall-clock limit of the whole mission: the best answer so far, status time_limit")
    add_option_flag(p, "--assign-option", "the assignment method's")
    add_option_flag(p, "--planner-option", "the planner's")
    add_option_flag(p, "--stop-option", "the stop search's (TdoSettings; GlobalSettings with --stop global)")
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=output.mission_summary)


def run(args) -> dict:
    placement = next((kind for kind in PLACEMENTS if kind in (args.method, args.stop)), None)
    label = "mission" if placement is None else f"{placement} stop"
    with Progress(label, unit="solve") as bar:
        request = resolve_mission(args.scenario, args.method, planner=args.planner, assign=args.assign, stop=args.stop,
                                  search=args.search, jobs=args.jobs, seed=args.seed, time_limit=args.time_limit,
                                  started=args.started, assign_options=args.assign_option,
                                  planner_options=args.planner_option, stop_options=args.stop_option, labels=FLAGS)
        return mission.run(request, callback=_progress(bar)).to_json()


def _progress(bar):
    def show(record):
        if isinstance(record, global_stop.GlobalRecord):
            bar.update(record.n_solves, f"{record.n_regions} regions bounded, best L {record.best_L:.6g}")
        elif isinstance(record, fleet_stop.FleetStopRecord):
            bar.update(record.n_solves, f"{record.n_products} products bounded, best L {record.best_L:.6g}")
        else:
            bar.update(record.n_solves, f"last slot {record.t}/{record.T_end}, best L {record.best_L:.6g} at slot {record.best_t}")

    return show
