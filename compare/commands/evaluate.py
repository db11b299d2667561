"""``uavfog evaluate``: the model's verdict on any decision (docs/interface.md)."""

from __future__ import annotations

import numpy as np

from compare.commands.common import load_scenario, parse_point
from formulations.core.jsonfile import load_json
from formulations.core.model import SITES, decision_from_json, evaluate


def register(sub) -> None:
    from compare.cli import add_json_flag

    p = sub.add_parser("evaluate", help="evaluate a decision (or a solve result) on a scenario")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("decision", help="decision JSON: a decision object, or a solve result holding one")
    p.add_argument("--at", default=None, metavar="X,Y", help="UAV position in metres (default: the UAV start)")
    add_json_flag(p)
    p.set_defaults(func=run)


def read_decision_object(path: str) -> dict:
    obj = load_json(path, "decision")
    if isinstance(obj, dict) and isinstance(obj.get("decision"), dict):
        obj = obj["decision"]
    return obj


def run(args) -> dict:
    scen = load_scenario(args.scenario)
    at = parse_point(args.at, "--at", scen)
    decision = decision_from_json(read_decision_object(args.decision), scen, source=args.decision)
    ev = evaluate(scen, decision, at)
    per_task = [
        {"task": k, "md": int(scen.task_md[k]),
         "site": SITES[int(decision.site[k])] if not decision.partial else decision.site[k].tolist(),
         "delay": _num(ev.delay[k]), "energy": _num(ev.energy[k]), "cost": _num(ev.cost[k])}
        for k in range(scen.n_tasks)
    ]
    return {"objective": _num(ev.objective), "feasible": bool(ev.feasible), "violations": ev.violations(),
            "per_task": per_task}


def _num(v):
    v = float(v)
    return v if np.isfinite(v) else None
