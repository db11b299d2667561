"""``uavfog mission``: plan, fly and stop (docs/interface.md "Mission", docs/model.md sections 7-9).

Everything goes through ``compare.actions.mission`` and so the one mission entry point
``formulations.mission.run.run``. ``--method ca|tdo|aco|ours|global`` picks one of its
combinations (``formulations.mission.run.METHODS``); ``--planner``, ``--assign`` and ``--stop``
set or override its parts (default: the paper's TDO, ``run.DEFAULT``). ``--planner straight``
ignores obstacles (the paper's obstacle-free setting; see ``formulations.mission.run``).
``--search scan`` runs the paper's every-slot Algorithm 3 instead of the exact bound search.
``--stop global`` (``--method global`` with ``best``) is the certified best stop over every
reachable free cell (docs/model.md section 9; a fleet's certified placement, section 12);
``--stop kmeans`` and ``--stop stay`` are the fleet baselines (section 12); these take no
planner, search or jobs option. A fleet flies these or ``--method tdo`` (per-UAV TDO).
``--time-limit S`` bounds the whole call. Progress of long missions goes to stderr
(``compare.progress``).
"""

from __future__ import annotations

from compare import actions
from compare.commands import output
from compare.commands.common import (add_json_flag, add_option_flag, add_seed, load_scenario, option, option_values,
                                     time_left)
from compare.progress import Progress
from formulations import registry
from formulations.core.errors import InputError
from formulations.core.termination import check_time_limit
from formulations.mission import fleet_stop, global_stop, tdo
from formulations.mission import run as mission


def register(sub) -> None:
    p = sub.add_parser("mission", help="plan a path to the target MD and choose the stop point (TDO or global)")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("--method", default=None, help=" | ".join(mission.METHODS) + " (a combination; default tdo)")
    p.add_argument("--planner", default=None,
                   help=" | ".join(mission.usable("planner")) + f" (default {mission.DEFAULT.planner})")
    p.add_argument("--assign", default=None,
                   help=" | ".join(mission.usable("assignment")) + f" (default {mission.DEFAULT.assign})")
    p.add_argument("--stop", default=None, help=" | ".join(mission.STOPS) + " (path end, stop search on the path, "
                   f"best stop anywhere, k-means placement, stay at the starts; default {mission.DEFAULT.stop})")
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


def spec_from_args(args) -> mission.MissionSpec:
    """The combination of ``--method`` with the parts overridden (``actions.mission_spec``)."""
    with option("--stop" if args.stop is not None else "--method"):
        spec = actions.mission_spec(args.method, planner=None, assign=args.assign, stop=args.stop)
    if spec.stop in mission.PLACEMENTS:
        for name, value in (("--planner", args.planner), ("--search", args.search), ("--jobs", args.jobs),
                            ("--planner-option", args.planner_option or None)):
            if value is not None:
                raise InputError(f"{name}: not used by the {spec.stop} stop (it places the UAVs on the grid itself)")
        return spec
    return mission.MissionSpec(planner=args.planner or spec.planner, assign=spec.assign, stop=spec.stop)


def mission_options(args) -> dict:
    """``--assign-option``, ``--planner-option``, ``--stop-option`` for ``compare.actions.mission``."""
    return {"assign_options": option_values(args.assign_option, "--assign-option"),
            "planner_options": option_values(args.planner_option, "--planner-option"),
            "stop_options": option_values(args.stop_option, "--stop-option"),
            "names": ("--assign-option", "--planner-option", "--stop-option")}


def run(args) -> dict:
    spec = spec_from_args(args)
    if spec.planner not in (None, mission.STRAIGHT):
        with option("--planner"):
            registry.get("planner", spec.planner)
    with option("--assign"):
        registry.get("assignment", spec.assign)
    search = args.search or "bound"
    if search not in tdo.SEARCHES:
        raise InputError(f"--search: unknown search {search!r} (expected one of {', '.join(tdo.SEARCHES)})")
    check_time_limit(args.time_limit, "--time-limit")
    jobs = 1 if args.jobs is None else args.jobs
    scen = load_scenario(args.scenario, args)
    mission.check(scen, spec, jobs=jobs)
    with Progress("mission" if spec.stop not in mission.PLACEMENTS else f"{spec.stop} stop", unit="solve") as bar:
        result = actions.mission(scen, None, planner=spec.planner, assign=spec.assign, stop=spec.stop, search=search,
                                 jobs=jobs, seed=args.seed, time_limit=time_left(args), callback=_progress(bar),
                                 **mission_options(args))
    return result.to_json()


def _progress(bar):
    def show(record):
        if isinstance(record, global_stop.GlobalRecord):
            bar.update(record.n_solves, f"{record.n_regions} regions bounded, best L {record.best_L:.6g}")
        elif isinstance(record, fleet_stop.FleetStopRecord):
            bar.update(record.n_solves, f"{record.n_products} products bounded, best L {record.best_L:.6g}")
        else:
            bar.update(record.n_solves, f"last slot {record.t}/{record.T_end}, best L {record.best_L:.6g} at slot {record.best_t}")

    return show
