"""Building the set: every instance's hash and certificate, and the table of their times.

``build`` certifies the instances of ``instances.definitions`` (``jobs`` processes), writes
the set file and a CSV ``id, family, kind, time_s, gap, solved`` of how long each
certificate took. Rebuilding on another machine must give the same hashes, values and
bounds (up to the solvers' float64 reproducibility); the times are this machine's.
"""

from __future__ import annotations

import csv
import platform
import time
from pathlib import Path

from compare.benchset import instances as bench_instances
from compare.benchset.certify import certify
from compare.benchset.release import Entry, dumps
from compare.progress import Progress


def certified_entry(inst: bench_instances.Instance) -> Entry:
    """One instance's entry: the hash of its scenario bytes and its certificate."""
    digest = bench_instances.sha256(bench_instances.scenario_bytes(inst))
    return Entry(instance=inst, sha256=digest, certificate=certify(inst))


def build(out: str | Path, *, table: str | Path, jobs: int = 1, family: str | None = None, progress: bool = True) -> dict:
    """Certify the set (or one family), write the set file ``out`` and the time table."""
    started = time.perf_counter()
    todo = bench_instances.select(bench_instances.definitions(), family)
    entries = {}
    with Progress("bench build", total=len(todo), unit="instance", enabled=progress) as bar:
        for entry in _entries(todo, jobs):
            entries[entry.instance.id] = entry
            bar.update(len(entries), entry.instance.id)
    ordered = [entries[i.id] for i in todo]
    wall = time.perf_counter() - started
    built = {**solver_versions(), "jobs": jobs, "wall_time_s": wall}
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Path(out).write_text(dumps(ordered, built))
    write_time_table(ordered, table)
    return {"out": str(out), "table": str(table), "instances": len(ordered), "wall_time_s": wall,
            "certificate_time_s": sum(e.certificate["time_s"] for e in ordered),
            "solved": sum(bool(e.certificate["solved"]) for e in ordered)}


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
