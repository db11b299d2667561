"""``uavfog reproduce``: the paper's experiments, figures, summary.json and report.md (docs/interface.md).

``--quick``: few runs and small budgets (minutes); default: the full run (50 runs per
method, as the paper). ``--runs N`` overrides the number of scenarios. ``--methods`` and
``--extra-method`` choose the registered assignment methods of the gap figure (outside
methods included, docs/plugins.md). Hidden options for
tests and partial runs: ``--tiny`` (the test profile), ``--only fig3,fig6``, ``--root-seed``
and ``--no-report`` (keep summary.json and report.md: what a figure script run alone uses). Exit codes: 0 success, 2 bad arguments, 1 a run or figure failed (the
outputs are still written; failed runs are retried by the next invocation).
"""

from __future__ import annotations

import argparse
import os

from formulations.core.errors import InputError, SolverError
from formulations.core.jobs import check_jobs

BACKENDS = ("local", "dask")


def register(sub) -> None:
    from compare.cli import add_json_flag

    p = sub.add_parser("reproduce", help="re-run the paper's experiments: figures, summary.json, report.md")
    p.add_argument("--quick", action="store_true", help="few runs, small budgets (a few minutes)")
    p.add_argument("--tiny", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--runs", type=int, default=None, metavar="N", help="scenarios per method (default: 10 quick, 50 full)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel workers (default 1)")
    p.add_argument("--backend", default="local", help="local (joblib processes) | dask (dask.distributed)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (default: a LocalCluster)")
    p.add_argument("--db", default=None, metavar="FILE.sqlite", help="results store (default: OUT/results.sqlite)")
    p.add_argument("--root-seed", type=int, default=2022, help=argparse.SUPPRESS)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (figures, CSVs, summary.json, report.md)")
    p.add_argument("--methods", default=None, metavar="A,B,...",
                   help="registered assignment methods the gap figure compares (default: ran,ga,pso,ca,nlp,exact,best)")
    p.add_argument("--extra-method", action="append", default=[], metavar="NAME",
                   help="add a registered assignment method (e.g. your own, docs/plugins.md) to the gap figure; repeatable")
    p.add_argument("--only", default=None, help=argparse.SUPPRESS)
    p.add_argument("--no-report", action="store_true", help=argparse.SUPPRESS)
    add_json_flag(p)
    p.set_defaults(func=run)


def method_names(items, option: str) -> tuple[str, ...]:
    """Registered assignment method names (InputError naming ``option`` for an unknown one)."""
    from compare.commands.common import option as as_option
    from formulations import registry

    names = tuple(dict.fromkeys(s.strip() for s in items if s.strip()))
    with as_option(option):
        for name in names:
            registry.get("assignment", name)
    return names


def run(args) -> dict:
    from compare.reproduce import figure_module, reproduce

    if args.quick and args.tiny:
        raise InputError("--quick/--tiny: give at most one")
    if args.runs is not None and args.runs < 1:
        raise InputError(f"--runs: must be >= 1, got {args.runs}")
    check_jobs(args.jobs)
    if args.backend not in BACKENDS:
        raise InputError(f"--backend: expected local or dask, got {args.backend!r}")
    if args.scheduler and args.backend != "dask":
        raise InputError("--scheduler: only with --backend dask")
    only = None
    if args.only:
        only = [s.strip() for s in args.only.split(",") if s.strip()]
        for name in only:
            try:
                figure_module(name)
            except KeyError:
                raise InputError(f"--only: unknown figure {name!r}") from None
    _check_outputs(args.out, args.db)
    methods = None if args.methods is None else method_names(args.methods.split(","), "--methods")
    extra = method_names(",".join(args.extra_method).split(","), "--extra-method")
    profile = "tiny" if args.tiny else "quick" if args.quick else "full"
    summary = reproduce(args.out, profile=profile, runs=args.runs, jobs=args.jobs, backend=args.backend,
                        scheduler=args.scheduler, db=args.db, only=only, root=args.root_seed,
                        write_report=not args.no_report, methods=methods, extra_methods=extra)
    failed = summary["runs"]["failed"]
    errors = {n: f["status"] for n, f in summary["figures"].items() if f["status"].startswith("error")}
    if failed or errors:
        raise SolverError(f"{failed} runs failed, figure errors: {errors or 'none'} (outputs written to {args.out}; re-run to retry)")
    written = {} if args.no_report else {"summary": f"{args.out}/summary.json", "report": f"{args.out}/report.md"}
    return {"out": args.out, **written, "wall_time_s": summary["wall_time_s"], "runs": summary["runs"],
            "figures": {n: f["status"] for n, f in summary["figures"].items()},
            "claims": {c["id"]: c.get("verdict", c.get("reason")) for c in summary["claims"]}}


def _check_outputs(out: str, db: str | None) -> None:
    """``--out`` must be (or become) a writable directory and ``--db`` a results store
    (InputError, exit 2, before any run starts)."""
    import sqlite3
    from pathlib import Path

    from compare.store import Store

    try:
        Path(out).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out: {out}: cannot create the output directory: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK):
        raise InputError(f"--out: {out}: directory is not writable")
    db = db or str(Path(out) / "results.sqlite")
    try:
        Store(db).close()
    except (sqlite3.DatabaseError, OSError) as exc:
        raise InputError(f"--db: {db}: not a usable results database ({exc})") from None
