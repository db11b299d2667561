"""Recomputing every certificate (``uavfog bench verify``, docs/bench.md "Verification").

Per instance, from the stored data alone: the SHA-256 of the scenario bytes its recipe
generates; the best-known answer's value and feasibility by the model
(``compare.bench.answers``); ``bound <= value``, the stored gap and ``solved`` flag; for an
assignment the weak-duality bound ``L(lam, mu)`` recomputed in float64 from the stored
multipliers, and ``bound >= L`` (equal when the bound's source is the Lagrangian); for a
path ``euclid_bound <= octile optimum <= value`` and our octile optimum against Moving AI's
``optimalLength``. ``deep``: also re-run the deterministic procedure behind the bound
(``certify.deep_bound``: ``exact``, the exact planner, the global stop) and compare.

Only the release's own bytes (``release.RELEASED_SHA256``) are trusted for the bounds that
no stored number recomputes (the MILP's, the global stop's): ``bench verify`` verifies
every other set file deep (``compare.commands.bench``).
"""

from __future__ import annotations

import math

from compare.bench import SOLVED_GAP
from compare.bench.answers import expand_decision, judge
from compare.bench.certify import deep_bound, lagrangian_value
from compare.bench.instances import build_scenario, scenario_bytes, sha256
from compare.bench.release import Entry
from formulations.core.errors import InputError
from formulations.core.result import relative_gap

#: How ``answers.judge`` begins the reason of an answer that is not of its instance's shape.
MALFORMED = "malformed: "
#: Relative tolerance of a recomputed value or bound (float64 sums in another order, other BLAS).
RTOL = 1e-9
#: Relative tolerance of a re-run procedure's bound (solver iterations on another machine).
DEEP_RTOL = 1e-6
#: Absolute tolerance against Moving AI's ``optimalLength`` (printed with 8 decimals).
MOVINGAI_ATOL = 1e-6


def certificate_answer(entry: Entry) -> dict:
    """The certificate's best-known answer as an answer object (``compare.bench.answers``)."""
    c = entry.certificate
    if entry.instance.kind == "path":
        return {"path": c["path"]}
    answer = {"decision": expand_decision(c["decision"])}
    if entry.instance.kind == "mission":
        answer["stop_cell"] = c["stop_cell"]
    return answer


def close(a: float, b: float, rtol: float = RTOL) -> bool:
    return math.isclose(a, b, rel_tol=rtol, abs_tol=rtol)


def mismatches(entry: Entry, *, deep: bool = False) -> list[str]:
    """What does not recompute for one entry (empty: the certificate holds)."""
    inst, c = entry.instance, entry.certificate
    out = []
    if sha256(scenario_bytes(inst)) != entry.sha256:
        out.append("sha256: the recipe's scenario bytes hash differently")
        return out
    scen = None if inst.kind == "path" else build_scenario(inst.recipe)
    verdict = judge(inst, certificate_answer(entry), scen)
    if verdict.reason.startswith(MALFORMED):
        raise InputError(f"certificate: {verdict.reason.removeprefix(MALFORMED)}")
    if not verdict.feasible:
        out.append(f"answer: {verdict.reason}")
    elif not close(verdict.objective, c["value"]):
        out.append(f"value: stored {c['value']!r}, the model gives {verdict.objective!r}")
    if not c["bound"] <= c["value"] * (1 + RTOL):
        out.append(f"bound: {c['bound']!r} exceeds the value {c['value']!r}")
    if not close(relative_gap(c["value"], c["bound"]), c["gap"]):
        out.append(f"gap: stored {c['gap']!r}, value and bound give {relative_gap(c['value'], c['bound'])!r}")
    if c["solved"] and not c["gap"] <= SOLVED_GAP:
        out.append(f"solved: the gap {c['gap']:.3g} exceeds {SOLVED_GAP:g}")
    out += _assignment_bound(inst, scen, c) if inst.kind == "assignment" else []
    out += _path_bounds(c) if inst.kind == "path" else []
    if deep:
        again = deep_bound(inst)
        if not close(again, c["bound"], DEEP_RTOL):
            out.append(f"bound: stored {c['bound']!r}, re-running {c['proof']['procedure']} gives {again!r}")
    return out


def _assignment_bound(inst, scen, c) -> list[str]:
    lg = c["lagrangian"]
    value = lagrangian_value(scen, inst.position(), lg["lam"], lg["mu"], lg["n_levels"])
    out = []
    if not close(value, lg["value"]):
        out.append(f"lagrangian: stored {lg['value']!r}, recomputed {value!r} at lam={lg['lam']!r}, mu={lg['mu']!r}")
    if c["bound_source"] == "lagrangian" and not close(value, c["bound"]):
        out.append(f"bound: stored {c['bound']!r}, the Lagrangian gives {value!r}")
    if not c["bound"] >= value * (1 - RTOL) - RTOL:
        out.append(f"bound: {c['bound']!r} is below the Lagrangian {value!r}")
    return out


def _path_bounds(c) -> list[str]:
    out = []
    octile = c["octile"]
    if not abs(octile["value"] - octile["movingai"]) <= MOVINGAI_ATOL * max(1.0, octile["movingai"]):
        out.append(f"octile: ours {octile['value']!r}, Moving AI's optimalLength {octile['movingai']!r}")
    if not c["euclid_bound"] <= octile["value"] * (1 + RTOL) <= c["value"] * (1 + 2 * RTOL):
        out.append(f"paths: euclid {c['euclid_bound']!r} <= octile {octile['value']!r} <= R {c['value']!r} fails")
    return out


def verify(entries, *, deep: bool = False, progress=None) -> dict[str, list[str]]:
    """``id -> mismatches`` for the entries that fail (empty dict: every certificate holds).
    An entry whose data cannot be recomputed at all (its certificate's answer does not fit
    the scenario, its recipe is refused) is an InputError naming the instance."""
    failed = {}
    for k, entry in enumerate(entries):
        try:
            found = mismatches(entry, deep=deep)
        except InputError as exc:
            raise InputError(f"instance {entry.instance.id!r}: {exc}") from None
        if found:
            failed[entry.instance.id] = found
        if progress is not None:
            progress(k + 1, entry.instance.id)
    return failed
