"""Recomputing every certificate (``uavfog bench verify``, docs/bench.md "Verification").

Per instance, from the stored data alone: the SHA-256 of the scenario bytes its recipe
generates; the best-known answer's value and feasibility by the model (``kinds.judge``);
``bound <= value``, the stored gap and ``solved`` flag; then the kind's own checks
(``kinds.KINDS``: for an assignment the weak-duality bound ``L(lam, mu)`` recomputed from
the stored multipliers, for a path ``euclid_bound <= octile optimum <= value`` and Moving
AI's ``optimalLength``). ``deep``: also re-run the deterministic procedure behind the bound
(the kind's ``deep_bound``: ``exact``, the exact planner, the global stop, the hindsight
search) and compare.

Only a published digest (``release.VERSIONS``) vouches for the bounds that no stored number
recomputes (the MILP's, the global stop's, the hindsight search's): ``bench verify``
re-proves every entry it does not vouch for (``release.vouched_ids``, ``compare.commands.bench``).
"""

from __future__ import annotations

from compare.benchset import SOLVED_GAP
from compare.benchset.certify import RTOL, close
from compare.benchset.kinds import KINDS, certificate_answer, judge, scenario_of
from compare.benchset.release import Entry
from compare.benchset.instances import sha256
from formulations.core.errors import InputError
from formulations.core.result import relative_gap

#: How ``kinds.judge`` begins the reason of an answer that is not of its instance's shape.
MALFORMED = "malformed: "
#: Relative tolerance of a re-run procedure's bound (solver iterations on another machine).
DEEP_RTOL = 1e-6


def mismatches(entry: Entry, *, deep: bool = False) -> list[str]:
    """What does not recompute for one entry (empty: the certificate holds)."""
    inst, c = entry.instance, entry.certificate
    kind = KINDS[inst.kind]
    out = []
    if sha256(kind.scenario_bytes(inst)) != entry.sha256:
        out.append("sha256: the recipe's scenario bytes hash differently")
        return out
    scen = scenario_of(inst)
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
    out += kind.checks(inst, scen, c)
    if deep:
        again = kind.deep_bound(inst)
        if not close(again, c["bound"], DEEP_RTOL):
            out.append(f"bound: stored {c['bound']!r}, re-running {c['proof']['procedure']} gives {again!r}")
    return out


def verify(entries, *, deep=False, progress=None) -> dict[str, list[str]]:
    """``id -> mismatches`` for the entries that fail (empty dict: every certificate holds);
    ``deep``: True, False, or the set of ids to re-prove. An entry whose data cannot be
    recomputed at all (its certificate's answer does not fit the scenario, its recipe is
    refused) is an InputError naming the instance."""
    failed = {}
    for k, entry in enumerate(entries):
        again = deep if isinstance(deep, bool) else entry.instance.id in deep
        try:
            found = mismatches(entry, deep=again)
        except InputError as exc:
            raise InputError(f"instance {entry.instance.id!r}: {exc}") from None
        if found:
            failed[entry.instance.id] = found
        if progress is not None:
            progress(k + 1, entry.instance.id)
    return failed
