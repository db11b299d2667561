"""``uavfog stream``: a stream of batches over a horizon of epochs (docs/interface.md
"stream", docs/model.md section 11).

``--policy`` flies an online policy (``stay``, ``patrol``, ``busiest``, ``greedy``,
``receding``) or computes the certified hindsight optimum (``hindsight``, the default);
``--trajectory FILE`` (a JSON list of one cell ``[x, y]`` per epoch, ``null`` for the start)
scores a given trajectory instead. Every node is priced by ``--assign`` (default ``best``)
with one seed. ``--db FILE`` keeps the solved nodes in a results store, so a long stream
resumes after an interruption. The command hands what was typed to the one stream request
(``formulations.stream.request.resolve_stream``) and runs it where ``--backend`` says
(``compare.sweep.run_stream``); progress goes to stderr (``compare.progress``).
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag, add_option_flag, add_seed
from compare.progress import Progress
from formulations.core.errors import InputError, Labels, named
from formulations.core.jsonfile import load_json
from formulations.mission.request import usable
from formulations.stream.request import POLICIES, resolve_stream

#: How the stream request names its inputs on the command line.
FLAGS = Labels({"epochs": "--epochs", "policy": "--policy", "trajectory": "--trajectory", "assign": "--assign",
                "assign_options": "--assign-option", "options": "--option", "jobs": "--jobs",
                "time_limit": "--time-limit"})


def register(sub) -> None:
    p = sub.add_parser("stream", help="a stream of batches: an online policy, the certified hindsight optimum, "
                                      "or a given trajectory")
    p.add_argument("scenario", help="scenario file (JSON); its batch is epoch 0's")
    p.add_argument("--epochs", type=int, default=None, metavar="H", help="epochs of the stream (default: the trajectory's)")
    p.add_argument("--policy", default=None, help=" | ".join(POLICIES) + " (default hindsight)")
    p.add_argument("--trajectory", default=None, metavar="FILE",
                   help="score this trajectory: a JSON list of one cell [x, y] per epoch (null: the start)")
    p.add_argument("--assign", default="best", help=" | ".join(usable("assignment")) + " (default best)")
    add_option_flag(p, "--assign-option", "the assignment method's")
    add_option_flag(p, "--option", "the policy's (receding: horizon) or the hindsight search's (HindsightSettings)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="worker processes solving nodes (the same answer for any N)")
    p.add_argument("--backend", default="local", help="local (joblib) | dask (dask.distributed)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler (with --backend dask)")
    p.add_argument("--db", default=None, metavar="FILE.sqlite", help="results store keeping the solved nodes (resumable)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="wall-clock limit of the whole call: the answer so far, status time_limit")
    add_seed(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    from compare.sweep import check_backend, run_stream  # the results store and joblib: not for --help

    if args.scheduler is not None and args.backend != "dask":
        raise InputError("--scheduler: only with --backend dask")
    check_backend(args.backend, "--backend")
    with named("--trajectory"):
        trajectory = None if args.trajectory is None else load_json(args.trajectory, "trajectory")
    request = resolve_stream(args.scenario, args.epochs, args.policy, trajectory=trajectory, assign=args.assign,
                             assign_options=args.assign_option, options=args.option, seed=args.seed, jobs=args.jobs,
                             time_limit=args.time_limit, started=args.started, labels=FLAGS)
    hindsight = request.policy == "hindsight"
    label = "stream " + ("of a given trajectory" if request.policy is None else request.policy)
    with Progress(label, total=None if hindsight else request.flow.epochs, unit="node" if hindsight else "epoch") as bar:
        result = run_stream(request, db=args.db, backend=args.backend, scheduler=args.scheduler, callback=bar.update)
    return result.to_json()


def summarize(obj: dict) -> list[str]:
    """The policy, J with its bound and gap, the work, then one row per epoch."""
    head = output.rows([
        ("policy", obj["policy"]), ("status", obj["status"]), ("message", obj.get("message") or None),
        ("J", output.number(obj["J"])), ("lower bound", output.number(obj["lower_bound"])),
        ("gap", output.gap(obj["J"], obj["lower_bound"])),
        ("epochs", f"{obj['n_epochs']} of {output.number(obj['epoch_s'])} s, flight model {obj['flight_model']}"),
        ("nodes solved", output.number(obj["n_solved"]) + (f" of {output.number(obj['n_reachable'])} reachable"
                                                            if obj.get("n_reachable") else "")),
        ("assignment", obj["assign"]), ("time", output.seconds(obj["solve_time_s"])), ("seed", output.number(obj["seed"])),
    ])
    rows = [[e["epoch"], "start" if e["cell"] is None else f"({e['cell'][0]}, {e['cell'][1]})", e["n_tasks"], e["S"],
             e["flight"], e["cost"], e["status"] or "-"] for e in obj["epochs"]]
    return [*head, "", *output.table(["epoch", "cell", "tasks", "S", "flight", "cost", "status"], rows)]
