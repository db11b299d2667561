"""``uavfog evaluate``: the model's verdict on any decision (docs/interface.md).
The verdict is ``formulations.request.evaluate``."""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag, add_positions
from formulations import request as requests
from formulations.core.errors import Labels
from formulations.sources import as_decision, load_scenario
from formulations.core.model import SITES, unit_notes
from formulations.core.result import json_number, json_value


def register(sub) -> None:
    p = sub.add_parser("evaluate", help="evaluate a decision (or a solve result) on a scenario")
    p.add_argument("scenario", help="scenario file (JSON)")
    p.add_argument("decision", help="decision JSON: a decision object, or a solve result holding one")
    add_positions(p)
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    scen = load_scenario(args.scenario)
    decision = as_decision(scen, args.decision)
    ev = requests.evaluate(scen, decision, args.at, labels=Labels({"at": "--at"}))
    per_task = [
        {"task": k, "md": int(scen.task_md[k]),
         "site": SITES[int(decision.site[k])] if not decision.partial else decision.site[k].tolist(),
         "uav": int(decision.uav[k]),
         "delay": json_number(ev.delay[k]), "energy": json_number(ev.energy[k]), "cost": json_number(ev.cost[k])}
        for k in range(scen.n_tasks)
    ]
    return {"objective": json_number(ev.objective), "feasible": bool(ev.feasible), "violations": ev.violations(),
            "channels_used": json_value(ev.channels_used), "cpu_used": json_value(ev.cpu_used),
            "notes": unit_notes(scen, decision, ev), "per_task": per_task}


def summarize(obj: dict) -> list[str]:
    """Objective, feasibility, violations and their unit notes, then the per-task table."""
    sites = {"site": [t["site"] for t in obj["per_task"]]}
    head = output.rows([
        ("objective", output.number(obj["objective"])), ("feasible", output.number(obj["feasible"])),
        ("violations", ", ".join(obj["violations"]) or "none"), ("notes", "; ".join(obj["notes"]) or None),
        ("sites", output.site_counts(sites)), ("UAV budget", output.budget_use(obj)),
    ])
    body = [[t["task"], t["md"], t["site"] if isinstance(t["site"], str) else output.short(t["site"]), t["uav"],
             t["delay"], t["energy"], t["cost"]] for t in obj["per_task"]]
    return head + [""] + output.table(["task", "MD", "site", "UAV", "delay s", "energy J", "cost"], body)
