"""Building a version of the set: every instance's hash and certificate, and the table of
their times.

``build`` certifies the instances of ``instances.definitions(version)`` (``jobs``
processes), writes the set file and a CSV ``id, family, kind, time_s, gap, solved`` of how
long each certificate took. A later version keeps an earlier released one's instances
unchanged: those entries are copied from its shipped file (its digest checked), only the
new families are certified. ``keep`` (``bench build --keep FILE``) also copies the entries
of a set file of the same version whose definition has not changed, so that adding a
family to a version in preparation leaves its other lines byte for byte. Rebuilding on
another machine must give the same hashes, values and bounds (up to the solvers' float64
reproducibility); the times are this machine's.
"""

from __future__ import annotations

import csv
import platform
import time
from pathlib import Path

from compare.benchset import VERSION_1
from compare.benchset import instances as bench_instances
from compare.benchset.kinds import KINDS, certify
from compare.benchset.release import VERSIONS, Entry, SetFile, by_id, dumps, read
from formulations.core.errors import InputError
from compare.progress import Progress


def certified_entry(inst: bench_instances.Instance) -> Entry:
    """One instance's entry: the hash of its scenario bytes and its certificate."""
    digest = bench_instances.sha256(KINDS[inst.kind].scenario_bytes(inst))
    return Entry(instance=inst, sha256=digest, certificate=certify(inst))


def build(out: str | Path, *, table: str | Path, jobs: int = 1, family: str | None = None,
          version: str = VERSION_1, keep: SetFile | None = None, progress: bool = True) -> dict:
    """Certify ``version`` of the set (or one family), write the set file ``out`` and the
    time table; the instances of an earlier released version are copied (module doc), and
    so are those of the read set file ``keep`` (``release.read``; module doc)."""
    started = time.perf_counter()
    chosen = bench_instances.select(bench_instances.definitions(version), family)
    entries = {**(unchanged_entries(chosen, keep, version) if keep is not None else {}), **kept_entries(chosen, version)}
    todo = [i for i in chosen if i.id not in entries]
    with Progress("bench build", total=len(todo), unit="instance", enabled=progress) as bar:
        for entry in _entries(todo, jobs):
            entries[entry.instance.id] = entry
            bar.update(len(entries), entry.instance.id)
    ordered = [entries[i.id] for i in chosen]
    wall = time.perf_counter() - started
    built = {**solver_versions(), "jobs": jobs, "wall_time_s": wall}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(dumps(ordered, built, version))
    write_time_table(ordered, table)
    return {"out": str(out), "table": str(table), "instances": len(ordered), "wall_time_s": wall,
            "certificate_time_s": sum(e.certificate["time_s"] for e in ordered),
            "solved": sum(bool(e.certificate["solved"]) for e in ordered)}


def kept_entries(chosen, version: str) -> dict[str, Entry]:
    """The entries of ``chosen`` that an earlier released version holds, from its shipped
    file (InputError when that file is not its release, or when its instance differs)."""
    kept = {}
    for earlier in VERSIONS.values():
        if earlier.name == version or earlier.sha256 is None:
            continue
        shipped = read(earlier.name)
        if not shipped.released:
            raise InputError(f"{shipped.path}: not the released {earlier.name} set (SHA-256 {shipped.sha256})")
        theirs = by_id(shipped.entries)
        for inst in chosen:
            if inst.id in theirs:
                if theirs[inst.id].instance != inst:
                    raise InputError(f"{inst.id}: its definition differs from the released {earlier.name}'s")
                kept[inst.id] = theirs[inst.id]
    return kept


def unchanged_entries(chosen, kept: SetFile, version: str) -> dict[str, Entry]:
    """The entries of the set file ``kept`` (a file of ``version``) whose instance is its
    definition in ``chosen``, unchanged: the certificates a rebuild that adds a family keeps
    byte for byte (InputError when ``kept`` is of another version). No digest vouches for
    them: ``bench verify`` re-proves them as every entry of an unreleased file."""
    if kept.version != version:
        raise InputError(f"--keep: {kept.path} is a {kept.version} set file, not {version}")
    theirs = by_id(kept.entries)
    return {i.id: theirs[i.id] for i in chosen if i.id in theirs and theirs[i.id].instance == i}


def _entries(todo, jobs: int):
    if jobs == 1:
        yield from map(certified_entry, todo)
        return
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=jobs, return_as="generator_unordered")(delayed(certified_entry)(i) for i in todo)


def write_time_table(entries, path: str | Path) -> None:
    """The CSV of how long each certificate took (module doc)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "family", "kind", "time_s", "gap", "solved"])
        for e in entries:
            c = e.certificate
            w.writerow([e.instance.id, e.instance.family, e.instance.kind, f"{c['time_s']:.3f}", f"{c['gap']:.3e}", c["solved"]])


def solver_versions() -> dict:
    """Python and the numeric libraries the certificates' floats come from."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("numpy", "scipy", "cvxpy", "clarabel", "casadi"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out
