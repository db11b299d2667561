"""``bench run``: every instance solved by one registered method, resumable through the store.

A method answers the kinds whose ``answered_by`` is its kind, by the kind's ``solve``
(``compare.benchset.kinds``): an assignment method the ``assignment`` instances (at the
instance's position) and the ``mission`` instances (``formulations.mission.global_stop``
with it as the assignment method) and, when it declares the capability ``fleet``, the
``fleet-assignment`` instances (at their U positions) and the ``fleet-mission`` instances
(``formulations.mission.fleet_stop`` with it as the assignment method); a named fleet
mission (``mission:NAME``, ``MissionMethod``) the ``fleet-mission`` instances; a planner the ``path`` instances; the ``horizon``
instances are answered by answer files only (``bench score``). Each call is one row of the
results store (``compare.store``) under the key ``sha256("uavfog-bench/1", instance id,
scenario hash, method, full settings, root seed)`` (an instance is the same in every
version that holds it, so is its key), its outputs the answer object, the method's status
and its wall time; a re-run skips the keys already there (like ``reproduce``). The random
stream of a call is ``compare.sweep.run_seed(root, key)``. A method that raises on an
instance gives a row whose reason is the error. Every answer is then judged by
``kinds.judge`` (the model), never by the method's own status.
"""

from __future__ import annotations

import hashlib
import json
import traceback
from dataclasses import asdict, dataclass

from formulations import options as method_options
from compare.benchset import VERSION_1
from compare.benchset.answers import invalid
from compare.benchset.board import Row, make_row
from compare.benchset.kinds import KINDS, answered_kinds, judge
from compare.benchset.release import Entry
from compare.progress import Progress
from compare.store import Store, dumps
from compare.sweep import check_importable, run_seed
from formulations import registry
from formulations.core.errors import InputError
from formulations.mission import request as requests

#: The method kinds ``bench run`` takes (registry kinds), each answering ``answered_kinds``.
METHOD_KINDS = ("assignment", "planner")
#: The prefix of a named fleet mission (``mission:kmeans``), not a registry kind.
MISSION = "mission"


@dataclass(frozen=True)
class MissionMethod:
    """A named fleet placement (``mission:NAME``: ``global``, ``kmeans``, ``stay``, the
    combinations whose stop is one of ``request.PLACEMENTS``) as a ``bench run`` method: it
    answers the kinds of ``answered_kinds("mission")`` with its defaults. The fleet's
    ``tdo`` is not one: its stops lie on straight segments, not at the cell centres an
    answer names (as a polyline planner answers no path instance)."""

    name: str
    kind: str = MISSION
    capabilities: frozenset = frozenset()


def resolve(method: str) -> registry.MethodSpec | MissionMethod:
    """The registry spec of ``method``: ``NAME`` (an assignment method, else a planner) or
    ``assignment:NAME`` / ``planner:NAME`` (``planner:exact`` is the exact planner), or a
    fleet mission ``mission:NAME``; InputError naming the choices when unknown."""
    kind, sep, name = method.partition(":")
    if sep and kind == MISSION:
        return mission_method(name)
    if sep:
        if kind not in METHOD_KINDS:
            raise InputError(f"{method!r}: the prefix must be assignment:, planner: or mission:")
        return registry.get(kind, name)
    for kind in METHOD_KINDS:
        if method in registry.names(kind):
            return registry.get(kind, method)
    return registry.get("assignment", method)  # raises the InputError naming the choices


def mission_method(name: str) -> MissionMethod:
    """``mission:NAME``: a named fleet placement (``MissionMethod``; InputError naming them)."""
    combos = requests.combinations()
    placements = [k for k, spec in combos.items() if spec.stop in requests.PLACEMENTS]
    if name in placements:
        return MissionMethod(name)
    why = ("its stops lie on straight segments, not at the cell centres a fleet-mission answer names"
           if name in combos and requests.flies_a_fleet(combos[name]) else "not a fleet placement")
    raise InputError(f"mission:{name}: {why} (expected one of {', '.join('mission:' + k for k in placements)})")


def applicable(entries, method: str) -> list[Entry]:
    """The entries a method can answer (module doc)."""
    spec = resolve(method)
    kinds = answered_kinds(spec.kind, spec.capabilities)
    return [e for e in entries if e.instance.kind in kinds]


def full_settings(method: str, values: dict) -> dict:
    """Every settings field of ``method`` (defaults included) as plain JSON; ``values`` are
    checked by ``formulations.options`` (InputError naming ``--option`` and the key)."""
    spec = resolve(method)
    if isinstance(spec, MissionMethod):
        if values:
            raise InputError(f"--option: {method} flies with its defaults (it takes no --option)")
        return {}
    settings = method_options.method_settings(spec, values)
    return {} if settings is None else json_plain(asdict(settings))


def json_plain(obj):
    return json.loads(dumps(obj))


def run_key(entry: Entry, method: str, settings: dict, root: int) -> str:
    material = {"bench": VERSION_1, "id": entry.instance.id, "sha256": entry.sha256, "method": method,
                "settings": settings, "root": int(root)}
    return hashlib.sha256(dumps(material).encode()).hexdigest()


def solve_one(entry: Entry, method: str, options: dict, seed: int) -> dict:
    """Run the method on one instance: ``{"answer", "status", "time_s", "error"}`` (never raises)."""
    spec = resolve(method)
    try:
        answer, status, elapsed = KINDS[entry.instance.kind].solve(entry.instance, spec, options, seed)
        return {"answer": answer, "status": status, "time_s": elapsed, "error": None}
    except Exception as exc:  # noqa: BLE001 -- a method failing on an instance is a row saying why
        return {"answer": None, "status": "error", "time_s": None,
                "error": traceback.format_exception_only(type(exc), exc)[-1].strip()}


def run(entries, method: str, store: Store, *, options: dict | None = None, root: int = 1, jobs: int = 1,
        progress: bool = True) -> list[Row]:
    """Solve every applicable entry (resuming from ``store``) and judge the answers."""
    todo = applicable(entries, method)
    settings = full_settings(method, options or {})
    keys = {run_key(e, method, settings, root): e for e in todo}
    done = store.finished(keys)
    pending = [(k, e) for k, e in keys.items() if k not in done]
    with Progress(f"bench run {method}", total=len(keys), initial=len(done), unit="instance", enabled=progress) as bar:
        for key, out in _outcomes(pending, method, options or {}, root, jobs):
            e = keys[key]
            store.add(key, "bench", method, {"id": e.instance.id, "sha256": e.sha256, "settings": settings, "root": root},
                      out, out["time_s"] or 0.0)
            done.add(key)
            bar.update(len(done), e.instance.id)
    return stored_rows(todo, method, store, options=options, root=root)


def stored_rows(entries, method: str, store: Store, *, options: dict | None = None, root: int = 1) -> list[Row]:
    """The judged rows of the calls already in ``store`` (no solving), in the entries' order."""
    settings = full_settings(method, options or {})
    keys = {run_key(e, method, settings, root): e for e in applicable(entries, method)}
    found = store.get(keys)
    return [row_of(keys[k], method, found[k]["outputs"]) for k in keys if k in found]


def row_of(entry: Entry, method: str, outputs: dict) -> Row:
    """The judged row of one stored call."""
    if outputs.get("error"):
        verdict = invalid(f"error: {outputs['error']}")
    elif outputs.get("answer") is None:
        verdict = invalid(f"no answer (status {outputs.get('status')})")
    else:
        verdict = judge(entry.instance, outputs["answer"])
    return make_row(entry, method, verdict, outputs.get("time_s"))


def _call(key: str, entry: Entry, method: str, options: dict, root: int, specs: tuple = ()):
    """One instance; in a worker process the caller's ``specs`` are registered first (a
    method registered at run time exists only in the process that registered it, as in
    ``compare.sweep``)."""
    for spec in specs:
        registry.register(spec, replace_existing=True)
    return key, solve_one(entry, method, options, run_seed(root, key))


def _outcomes(pending, method: str, options: dict, root: int, jobs: int):
    if jobs == 1:
        for key, entry in pending:
            yield _call(key, entry, method, options, root)
        return
    from joblib import Parallel, delayed

    spec = resolve(method)
    specs = () if isinstance(spec, MissionMethod) else (spec,)
    check_importable(specs)
    yield from Parallel(n_jobs=jobs, return_as="generator_unordered")(
        delayed(_call)(k, e, method, options, root, specs) for k, e in pending)
