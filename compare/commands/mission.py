"""``uavfog mission``: plan, fly and stop (docs/interface.md "Mission", docs/model.md section 7).

``--method ca|tdo|aco|ours`` picks one of the paper's combinations
(``formulations.mission.run.METHODS``); ``--planner``, ``--assign`` and ``--tdo/--no-tdo`` set or
override its parts (default: straight, ca, TDO). ``--planner straight`` ignores obstacles
(the paper's obstacle-free setting; see ``formulations.mission.run``). ``--search scan`` runs
the paper's every-slot Algorithm 3 instead of the exact bound search. ``--method global``
is ours (docs/model.md section 9, ``formulations.mission.global_stop``): the certified best
stop over every reachable free cell, with ``--assign`` the leaf solver (default ``best``);
it takes no planner, TDO or search option. Progress of long
missions goes to stderr (``compare.progress``).
"""

from __future__ import annotations

from compare import actions
from compare.commands import output
from compare.commands.common import add_json_flag, add_option_flag, add_seed, load_scenario, option, option_values
from compare.progress import Progress
from formulations import registry
from formulations.core.errors import InputError
from formulations.mission import global_stop, tdo
from formulations.mission import run as mission


def register(sub) -> None:
    p = sub.add_parser("mission", help="plan a path to the target MD and choose the stop point (TDO)")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("--method", default=None, help=" | ".join(mission.METHODS) + " (a paper combination) | global (best stop anywhere)")
    p.add_argument("--planner", default=None, help="straight | a registered planner (" + " | ".join(registry.names("planner")) + "); default: straight")
    p.add_argument("--assign", default=None, help="a registered assignment method (" + " | ".join(registry.names("assignment")) + "); default: ca")
    p.add_argument("--tdo", dest="tdo", action="store_true", default=None, help="choose the stop by TDO (default)")
    p.add_argument("--no-tdo", dest="tdo", action="store_false", help="stop at the path's end")
    p.add_argument("--search", default=None, help="bound (exact, few solves; default) | scan (every slot)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes of the bound search (default 1; the same stop for any N)")
    add_option_flag(p, "--assign-option", "the assignment method's")
    add_option_flag(p, "--planner-option", "the planner's")
    add_option_flag(p, "--stop-option", "the stop search's (TdoSettings; GlobalSettings with --method global)")
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=output.mission_summary)


def spec_from_args(args) -> mission.MissionSpec:
    return actions.mission_spec(args.method, planner=args.planner, assign=args.assign, tdo=args.tdo)


def mission_options(args) -> dict:
    """``--assign-option``, ``--planner-option``, ``--stop-option`` for ``compare.actions.mission``."""
    return {"assign_options": option_values(args.assign_option, "--assign-option"),
            "planner_options": option_values(args.planner_option, "--planner-option"),
            "stop_options": option_values(args.stop_option, "--stop-option"),
            "names": ("--assign-option", "--planner-option", "--stop-option")}


def run(args) -> dict:
    if args.method == global_stop.METHOD:
        return run_global(args)
    args.search = args.search or "bound"
    spec = spec_from_args(args)
    if spec.planner != mission.STRAIGHT:
        with option("--planner"):
            registry.get("planner", spec.planner)
    with option("--assign"):
        registry.get("assignment", spec.assign)
    if args.search not in tdo.SEARCHES:
        raise InputError(f"--search: unknown search {args.search!r} (expected one of {', '.join(tdo.SEARCHES)})")
    jobs = 1 if args.jobs is None else args.jobs
    if jobs < 1:
        raise InputError(f"--jobs: must be at least 1, got {jobs}")
    scen = load_scenario(args.scenario)
    with Progress("mission", unit="solve") as bar:
        def show(record: tdo.TdoRecord):
            bar.update(record.n_solves, f"last slot {record.t}/{record.T_end}, best L {record.best_L:.6g} at slot {record.best_t}")

        result = actions.mission(scen, args.method, planner=spec.planner, assign=spec.assign, tdo=spec.tdo,
                                 search=args.search, jobs=jobs, seed=args.seed, callback=show, **mission_options(args))
    return result.to_json()


def run_global(args) -> dict:
    """``--method global``: ``global_stop.solve`` with the ``--assign`` leaf solver."""
    for name, value in (("--planner", args.planner), ("--tdo/--no-tdo", args.tdo), ("--search", args.search),
                        ("--jobs", args.jobs), ("--planner-option", args.planner_option or None)):
        if value is not None:
            raise InputError(f"{name}: not used by --method global (it searches every reachable cell)")
    assign = args.assign or "best"
    with option("--assign"):
        registry.get("assignment", assign)
    scen = load_scenario(args.scenario)
    with Progress("global stop", unit="cell") as bar:
        def show(record: global_stop.GlobalRecord):
            bar.update(record.n_solves, f"{record.n_regions} regions bounded, best L {record.best_L:.6g}")

        result = actions.mission(scen, global_stop.METHOD, assign=assign, seed=args.seed, callback=show, **mission_options(args))
    return result.to_json()
