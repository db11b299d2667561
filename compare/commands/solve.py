"""``uavfog solve``: one assignment method on one batch at one position (docs/interface.md).

Every method is a registered module with ``solve(scenario, *, at, settings, rng, callback)``
(``formulations.registry``); its settings are its defaults with ``--option KEY=VALUE`` and
``--time-limit`` applied (``compare.options``). The work is ``compare.actions.solve``.
"""

from __future__ import annotations

from compare import actions
from compare.commands import output
from compare.commands.common import (add_json_flag, add_option_flag, add_positions, add_seed, load_scenario, option,
                                     option_values, parse_positions, time_left)
from compare.progress import Progress
from formulations import registry


def register(sub) -> None:
    p = sub.add_parser("solve", help="solve one batch at one UAV position")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("--method", required=True, help="a registered assignment method: " + " | ".join(registry.names("assignment")))
    add_positions(p, "UAV position")
    p.add_argument("--time-limit", type=float, default=None, metavar="S", help="wall-clock limit for solvers that take one")
    add_option_flag(p)
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    with option("--method"):
        spec = registry.get("assignment", args.method)
    values = option_values(args.option)
    spec.time_limit(args.time_limit, "--time-limit")
    scen = load_scenario(args.scenario, args)
    at = parse_positions(args.at, "--at", scen)
    with Progress(f"solve {spec.name}", unit="iteration") as bar:
        def show(record):
            bar.update(record.iteration, f"best {record.best_objective:.6g}")

        result = actions.solve(scen, spec.name, at=at, options=values, time_limit=time_left(args), seed=args.seed,
                               callback=show, option="--option")
    return result.to_json()


def summarize(obj: dict) -> list[str]:
    """Method, status, objective, bound and gap, where the tasks run, work and time."""
    return output.rows([
        ("method", obj["method"]), ("status", obj["status"]), ("message", obj.get("message") or None),
        ("objective", output.number(obj["objective"])), ("lower bound", output.number(obj["lower_bound"])),
        ("gap", output.gap(obj["objective"], obj["lower_bound"])),
        ("sites", output.site_counts(obj["decision"])),
        ("UAV budget", output.budget_use(obj)),
        ("iterations", output.number(obj["iterations"])), ("time", output.seconds(obj["solve_time_s"])),
        ("seed", output.number(obj["seed"])),
    ])
