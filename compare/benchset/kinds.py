"""The kinds of instance, everything that differs between them in one table (docs/bench.md
"Adding a kind").

A ``Kind`` holds, for the instances of one kind: the fields of its recipe and certificate
(checked when a set file is read, ``compare.benchset.fields``), the bytes its ``sha256``
hashes, whether its recipe generates a scenario, the judge of an answer (the model's
value, never the method's claim), the certificate's own answer, the certifying procedure,
its deep re-proof, the checks of the stored certificate beyond the common ones, the
export of its scenario files, and the method kind that answers it in ``bench run`` with
that call, and the capability such a method must declare (a fleet kind: ``fleet``).
Every command dispatches through ``KINDS``, so a new kind is one entry here
(and its family in ``compare.benchset.instances``).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from compare.benchset import certify as cert
from compare.benchset import fields as f
from compare.benchset.answers import (PATH_PHI, Verdict, expand_decision, invalid, judge_decision, judge_fleet_mission,
                                      judge_mission, judge_path)
from compare.benchset.horizon import certify_horizon, deep_horizon, export_horizon, judge_horizon
from compare.benchset.instances import Instance, build_scenario, generated_bytes, map_bytes, map_grid
from formulations.core.errors import InputError
from formulations.core.scenario import PRESETS, Range
from formulations.data import MAPS
from formulations import request as requests
from formulations.mission import run as mission
from formulations.mission.fleet_stop import FleetMissionResult
from formulations.mission.request import resolve_mission
from formulations.stream.model import MAX_EPOCHS

#: The ``format`` of an exported path instance's scenario file.
PATH_FORMAT = "uavfog-bench-path/1"


@dataclass(frozen=True)
class Kind:
    """One kind of instance (module doc). ``judge(inst, answer, scenario)`` gets a parsed
    answer object and the instance's scenario (None for a kind without one) and may raise
    ``InputError`` for a malformed answer; ``answer(certificate)`` is the certificate's
    answer object; ``checks(inst, scenario, certificate)`` lists what does not recompute;
    ``export(inst, data, out)`` writes ``out/scenarios/<id>.json`` and what it names
    (``data``: the hashed bytes); ``solve(inst, spec, options, seed)`` answers the
    instance with a registered method of kind ``answered_by`` (None: only ``bench score``
    answers it) as ``(answer, status, seconds of the method's call)``; ``capability``: what
    such a method must declare (``formulations.registry.CAPABILITIES``) to answer the kind
    (None: every method of ``answered_by``); ``missions``: the named fleet placements
    answer it too (``bench run --method mission:NAME``, kind ``mission``)."""

    name: str
    recipe: dict
    certificate: dict
    scenario_bytes: Callable[[Instance], bytes]
    generated: bool
    judge: Callable
    answer: Callable[[dict], dict]
    certify: Callable[[Instance], dict]
    deep_bound: Callable[[Instance], float]
    checks: Callable
    export: Callable
    answered_by: str | None
    solve: Callable | None
    capability: str | None = None
    missions: bool = False


# ---------------------------------------------------------------------------------------
# Fields (docs/bench.md "Set file")
# ---------------------------------------------------------------------------------------

GENERATED = {"preset": f.ranged(Range(choices=tuple(PRESETS))), "seed": f.SEED, "overrides": f.obj({})}
PROVEN = {"value": f.NUMBER, "bound": f.NUMBER, "proof": f.obj({"procedure": f.text}), "gap": f.NON_NEGATIVE,
          "solved": f.flag, "time_s": f.NON_NEGATIVE}


def _sources(*names: str) -> dict:
    return {"bound_source": f.ranged(Range(choices=names))}


# ---------------------------------------------------------------------------------------
# Per-kind pieces that are not a kind's own module's
# ---------------------------------------------------------------------------------------


def _write_generated(inst: Instance, data: bytes, out: Path) -> None:
    (out / "scenarios" / f"{inst.id}.json").write_bytes(data)


def _write_path(inst: Instance, data: bytes, out: Path) -> None:
    """The Moving AI map in ``out/maps`` and the ``uavfog-bench-path/1`` object naming it."""
    (out / "maps" / f"{inst.recipe['map']}.map").write_bytes(data)
    obj = {"format": PATH_FORMAT, "map": f"maps/{inst.recipe['map']}.map", "start": inst.recipe["start"],
           "goal": inst.recipe["goal"], "phi": PATH_PHI, "optimal_length": inst.recipe["optimal_length"]}
    (out / "scenarios" / f"{inst.id}.json").write_text(json.dumps(obj) + "\n")


def _timed(call):
    """``call()``'s result and its wall time (s)."""
    started = time.perf_counter()
    res = call()
    return res, time.perf_counter() - started


def _solve_assignment(inst: Instance, spec, options: dict, seed: int):
    request = requests.resolve_solve(build_scenario(inst.recipe), spec.name, at=inst.position(), options=options,
                                     seed=seed)
    res, elapsed = _timed(lambda: requests.solve(request))
    return (None if res.decision is None else {"decision": res.decision.to_json()}), res.status, elapsed


def _solve_path(inst: Instance, spec, options: dict, seed: int):
    grid = map_grid(inst.recipe["map"])
    request = requests.resolve_plan(grid, spec.name, start=tuple(inst.recipe["start"]),
                                    goal=tuple(inst.recipe["goal"]), options=options, seed=seed)
    res, elapsed = _timed(lambda: requests.plan(request))
    return {"path": grid.cell_of(np.asarray(res.path, dtype=float)).tolist()}, res.status, elapsed


def _solve_mission(inst: Instance, spec, options: dict, seed: int):
    """The global stop (a fleet's: the certified placement) with an assignment method as its
    assignment, or a named mission (a method of kind ``mission``) as it is."""
    scen = build_scenario(inst.recipe)
    if spec.kind == "mission":
        request = resolve_mission(scen, spec.name, seed=seed)
    else:
        request = resolve_mission(scen, "global", assign=spec.name, assign_options=options, seed=seed)
    res, elapsed = _timed(lambda: mission.run(request))
    decision = None if res.result.decision is None else res.result.decision.to_json()
    return {**_stops_answer(res), "decision": decision}, res.status, elapsed


def _stops_answer(res) -> dict:
    """The stop field of a mission answer: ``stop_cells`` per UAV of a fleet's placement
    (a cell, or null at its start), ``stop_cell`` of one UAV's global stop."""
    if isinstance(res, FleetMissionResult):
        return {"stop_cells": [None if c is None else [int(v) for v in c] for c in res.stop_cells]}
    return {"stop_cell": None if res.stop_cell is None else list(res.stop_cell)}


def _mission_answer(stops: str):
    """The certificate's answer of a mission kind whose stop field is ``stops``."""
    return lambda c: {"decision": expand_decision(c["decision"]), stops: c[stops]}


def _assignment_kind(name: str, at, decision, price, capability: str | None = None) -> Kind:
    """An assignment kind: ``at`` checks its position(s), ``decision`` its compact decision,
    ``price`` each of its budget prices ``lam``, ``mu``."""
    return Kind(name=name, recipe={**GENERATED, "at": at},
                certificate={**PROVEN, **_sources("milp", "lagrangian"), "decision": decision,
                             "lagrangian": f.obj({"lam": price, "mu": price, "n_levels": f.LEVELS, "value": f.NUMBER})},
                scenario_bytes=generated_bytes, generated=True,
                judge=lambda inst, answer, scen: judge_decision(scen, answer.get("decision"), inst.position()),
                answer=lambda c: {"decision": expand_decision(c["decision"])},
                certify=cert.certify_assignment, deep_bound=cert.deep_assignment, checks=cert.assignment_checks,
                export=_write_generated, answered_by="assignment", solve=_solve_assignment, capability=capability)


KINDS: dict[str, Kind] = {k.name: k for k in (
    _assignment_kind("assignment", f.point, f.decision, f.NON_NEGATIVE),
    Kind(name="path", recipe={"map": f.ranged(Range(choices=MAPS)), "scen_row": f.SEED, "start": f.cell,
                              "goal": f.cell, "optimal_length": f.NON_NEGATIVE},
         certificate={**PROVEN, **_sources("exact-planner"), "path": f.list_of(f.cell, non_empty=True),
                      "octile": f.obj({"value": f.NON_NEGATIVE, "movingai": f.NON_NEGATIVE}),
                      "euclid_bound": f.NON_NEGATIVE},
         scenario_bytes=map_bytes, generated=False,
         judge=lambda inst, answer, scen: judge_path(inst, answer.get("path")),
         answer=lambda c: {"path": c["path"]},
         certify=cert.certify_path, deep_bound=cert.deep_path, checks=cert.path_checks,
         export=_write_path, answered_by="planner", solve=_solve_path),
    Kind(name="mission", recipe=GENERATED,
         certificate={**PROVEN, **_sources("global-stop"), "stop_cell": f.optional(f.cell), "decision": f.decision},
         scenario_bytes=generated_bytes, generated=True,
         judge=lambda inst, answer, scen: judge_mission(scen, answer),
         answer=_mission_answer("stop_cell"),
         certify=cert.certify_mission, deep_bound=cert.deep_mission, checks=cert.no_checks,
         export=_write_generated, answered_by="assignment", solve=_solve_mission),
    Kind(name="horizon", recipe={**GENERATED, "epochs": f.ranged(Range(lo=1, hi=MAX_EPOCHS, integer=True))},
         certificate={**PROVEN, **_sources("hindsight"), "trajectory": f.list_of(f.optional(f.cell), non_empty=True)},
         scenario_bytes=generated_bytes, generated=True,
         judge=judge_horizon,
         answer=lambda c: {"trajectory": c["trajectory"]},
         certify=certify_horizon, deep_bound=deep_horizon, checks=cert.no_checks,
         export=export_horizon, answered_by=None, solve=None),
    _assignment_kind("fleet-assignment", f.points, f.fleet_decision, f.prices, capability="fleet"),
    Kind(name="fleet-mission", recipe=GENERATED,
         certificate={**PROVEN, **_sources("fleet-stop"), "stop_cells": f.list_of(f.optional(f.cell), non_empty=True),
                      "decision": f.fleet_decision},
         scenario_bytes=generated_bytes, generated=True,
         judge=lambda inst, answer, scen: judge_fleet_mission(scen, answer),
         answer=_mission_answer("stop_cells"),
         certify=cert.certify_fleet_mission, deep_bound=cert.deep_fleet_mission, checks=cert.no_checks,
         export=_write_generated, answered_by="assignment", solve=_solve_mission, capability="fleet", missions=True),
)}


def scenario_of(inst: Instance):
    """The instance's generated scenario, None for a kind without one."""
    return build_scenario(inst.recipe) if KINDS[inst.kind].generated else None


def judge(inst: Instance, answer, scenario=None) -> Verdict:
    """The verdict on ``answer`` (a parsed JSON object) for ``inst``; ``scenario``: the
    instance's scenario when the caller has it already. A malformed answer is a verdict
    whose reason starts ``malformed:``, never an exception."""
    if not isinstance(answer, dict):
        return invalid("malformed: answer: expected a JSON object")
    try:
        return KINDS[inst.kind].judge(inst, answer, scenario if scenario is not None else scenario_of(inst))
    except InputError as exc:
        return invalid("malformed: " + " ".join(str(exc).split()))


def certify(inst: Instance) -> dict:
    """The certificate of ``inst``, with ``time_s`` its wall time (s)."""
    started = time.perf_counter()
    out = KINDS[inst.kind].certify(inst)
    out["time_s"] = time.perf_counter() - started
    return out


def certificate_answer(entry) -> dict:
    """The best-known answer of a set file's entry (``release.Entry``) as an answer object
    of its kind."""
    return KINDS[entry.instance.kind].answer(entry.certificate)


def answered_kinds(method_kind: str, capabilities=frozenset()) -> tuple[str, ...]:
    """The kinds of instance a registered method of ``method_kind`` with ``capabilities``
    answers in ``bench run`` (a single-UAV method no fleet kind); a named fleet mission
    (``method_kind`` ``mission``) the kinds with ``missions``."""
    if method_kind == "mission":
        return tuple(k.name for k in KINDS.values() if k.missions)
    return tuple(k.name for k in KINDS.values()
                 if k.answered_by == method_kind and (k.capability is None or k.capability in capabilities))
