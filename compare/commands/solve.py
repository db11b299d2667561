"""``uavfog solve``: one assignment method on one batch at one position (docs/interface.md).

The command hands what was typed to the one solve request (``formulations.request``:
``resolve_solve``, with the flags that name each input in errors) and runs it; every
method is a registered module with ``solve(scenario, *, at, settings, rng, callback)``
(``formulations.registry``), its settings its defaults with ``--option KEY=VALUE`` applied
and ``--time-limit`` counting from the process start.
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag, add_option_flag, add_positions, add_seed
from compare.progress import Progress
from formulations import registry
from formulations import request as requests
from formulations.core.errors import Labels

#: How the solve request names its inputs on the command line.
FLAGS = Labels({"method": "--method", "at": "--at", "options": "--option", "time_limit": "--time-limit"})


def register(sub) -> None:
    p = sub.add_parser("solve", help="solve one batch at one UAV position")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("--method", required=True, help="a registered assignment method: " + " | ".join(registry.names("assignment")))
    add_positions(p)
    p.add_argument("--time-limit", type=float, default=None, metavar="S", help="wall-clock limit for solvers that take one")
    add_option_flag(p)
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    with Progress(f"solve {args.method}", unit="iteration") as bar:
        request = requests.resolve_solve(args.scenario, args.method, at=args.at, options=args.option, seed=args.seed,
                                         time_limit=args.time_limit, started=args.started, labels=FLAGS)
        return requests.solve(request, callback=_progress(bar)).to_json()


def _progress(bar):
    def show(record):
        bar.update(record.iteration, f"best {record.best_objective:.6g}")

    return show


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
