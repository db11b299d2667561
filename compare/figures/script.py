"""The options of a reproduction, shared by ``uavfog reproduce`` and every figure script.

``add_arguments(parser)`` adds them (docs/interface.md section 7), ``reproduce_from(args,
only=..., write_report=...)`` checks them (InputError, exit 2, before any run) and runs
``compare.figures.reproduce.reproduce``, and ``main(name)`` is ``python -m compare.figures.NAME``:
the same options, one figure, the same store, ``summary.json`` and ``report.md`` left
alone. This module sits above ``compare.figures.reproduce`` and below the command line
(``compare.commands.reproduce`` imports it, never the reverse).

``--option METHOD.KEY=VALUE`` (repeatable) sets a field of a method's settings dataclass in
every run of that method (an assignment method's ``solve`` runs and the missions it
assigns, or a planner's runs), after the profile's budget: ``pso.n_particles=20``,
``ga.termination.max_iterations=50``, ``pso.termination.xi=0.001``,
``aco.termination.max_iterations=10``. A name that is both an
assignment method and a planner (``exact``) means the assignment method. VALUE is read as
JSON (``20``, ``0.5``, ``true``, ``null``), else as a string; the key and the value's type
are checked against the dataclass and its ranges (``formulations.options``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from compare.figures.reproduce import figure_module, reproduce
from formulations import options as method_options
from formulations import registry
from formulations.core.errors import InputError, SolverError, UavfogError
from formulations.core.jobs import check_jobs

BACKENDS = ("local", "dask")
FORMATS = ("png", "svg", "pdf")


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of a reproduction (without ``--only``, ``--no-report`` and ``--json``)."""
    p.add_argument("--quick", action="store_true", help="few runs, small budgets (a few minutes)")
    p.add_argument("--tiny", action="store_true", help="the test suite's profile: small preset, 2 runs, tiny budgets (seconds)")
    p.add_argument("--runs", type=int, default=None, metavar="N", help="scenarios per method (default: 10 quick, 50 full)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel workers (default 1)")
    p.add_argument("--backend", default="local", help="local (joblib processes) | dask (dask.distributed)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address (default: a LocalCluster)")
    p.add_argument("--db", default=None, metavar="FILE.sqlite", help="results store (default: OUT/results.sqlite)")
    p.add_argument("--root-seed", type=int, default=2022, help=argparse.SUPPRESS)
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (figures, CSVs, summary.json, report.md)")
    p.add_argument("--methods", default=None, metavar="A,B,...",
                   help="registered assignment methods: the gap figure compares these; every other figure runs only "
                        "if all the assignment methods it needs are among them")
    p.add_argument("--extra-method", action="append", default=[], metavar="NAME",
                   help="add a registered assignment method (e.g. your own, docs/plugins.md) to the gap figure; repeatable")
    p.add_argument("--format", default="png", choices=FORMATS, help="image format of the figures (default png; the CSVs are always written)")
    p.add_argument("--option", action="append", default=[], metavar="METHOD.KEY=VALUE",
                   help="a setting of a method in every run of it, e.g. pso.n_particles=20; repeatable")


def method_names(items, option: str) -> tuple[str, ...]:
    """Registered assignment method names (InputError naming ``option`` for an unknown one)."""
    names = tuple(dict.fromkeys(s.strip() for s in items if s.strip()))
    for name in names:
        try:
            registry.get("assignment", name)
        except InputError as exc:
            raise InputError(f"{option}: {exc}") from None
    return names


def parse_options(items) -> dict:
    """``--option`` values as ``{(kind, method): nested settings dict}`` (InputError naming the
    option, the method's valid keys or the expected type)."""
    out: dict = {}
    for item in items:
        key, sep, text = item.partition("=")
        name, dot, path = key.strip().partition(".")
        if not sep or not dot or not path:
            raise InputError(f"--option {item!r}: expected METHOD.KEY=VALUE, e.g. pso.n_particles=20")
        spec = _method(name, item)
        value = method_options.parse_value(text)
        cls = spec.settings_class()
        if cls is None:
            raise InputError(f"--option {item!r}: method {name!r} takes no settings")
        nested = value
        for part in reversed(path.split(".")):
            nested = {part: nested}
        method_options.build(cls, nested, f"--option {item!r}", method=spec.name)  # the checks of formulations.options
        _merge_into(out.setdefault((spec.kind, spec.name), {}), nested)
    return out


def _method(name: str, item: str) -> registry.MethodSpec:
    for kind in ("assignment", "planner"):
        if name in registry.names(kind):
            return registry.get(kind, name)
    choices = ", ".join(dict.fromkeys(registry.names("assignment") + registry.names("planner")))
    raise InputError(f"--option {item!r}: unknown method {name!r} (expected one of {choices})")


def _merge_into(target: dict, values: dict) -> None:
    for k, v in values.items():
        if isinstance(v, dict) and isinstance(target.get(k), dict):
            _merge_into(target[k], v)
        else:
            target[k] = v


def reproduce_from(args, *, only=None, write_report: bool = True) -> dict:
    """Check the options and run the reproduction; the command's output object.

    SolverError (exit 1) after the outputs are written if a run or a figure failed, naming
    the first failed run's reason and whether a re-run can fix it."""
    if args.quick and args.tiny:
        raise InputError("--quick/--tiny: give at most one")
    if args.runs is not None and args.runs < 1:
        raise InputError(f"--runs: must be >= 1, got {args.runs}")
    check_jobs(args.jobs)
    if args.backend not in BACKENDS:
        raise InputError(f"--backend: expected local or dask, got {args.backend!r}")
    if args.scheduler and args.backend != "dask":
        raise InputError("--scheduler: only with --backend dask")
    for name in only or ():
        try:
            figure_module(name)
        except KeyError:
            raise InputError(f"--only: unknown figure {name!r}") from None
    methods = None if args.methods is None else method_names(args.methods.split(","), "--methods")
    extra = method_names(",".join(args.extra_method).split(","), "--extra-method")
    options = parse_options(args.option)
    _check_outputs(args.out, args.db)
    profile = "tiny" if args.tiny else "quick" if args.quick else "full"
    summary = reproduce(args.out, profile=profile, runs=args.runs, jobs=args.jobs, backend=args.backend,
                        scheduler=args.scheduler, db=args.db, only=only, root=args.root_seed,
                        write_report=write_report, methods=methods, extra_methods=extra, options=options,
                        image_format=args.format)
    runs = summary["runs"]
    errors = {n: f["status"] for n, f in summary["figures"].items() if f["status"].startswith("error")}
    if runs["failed"] or errors:
        why = [f"{runs['failed']} of {runs['total']} runs failed"] if runs["failed"] else []
        if runs.get("first_failure"):
            why.append(runs["first_failure"])
        why += [f"figure {n}: {status}" for n, status in errors.items()]
        raise SolverError("; ".join(why) + f" (outputs written to {args.out})")
    written = {} if not write_report else {"summary": f"{args.out}/summary.json", "report": f"{args.out}/report.md"}
    return {"out": args.out, **written, "wall_time_s": summary["wall_time_s"],
            "runs": {k: runs[k] for k in ("total", "resumed", "done", "failed")},
            "figures": {n: f["status"] for n, f in summary["figures"].items()},
            "files": {n: [str(Path(args.out) / x) for x in f["files"]] for n, f in summary["figures"].items()},
            "claims": {c["id"]: c.get("verdict", c.get("reason")) for c in summary["claims"]}}


def _check_outputs(out: str, db: str | None) -> None:
    """``--out`` must be (or become) a writable directory and ``--db`` a results store
    (InputError, exit 2, before any run starts)."""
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
    except InputError as exc:
        raise InputError(f"--db: {exc}") from None


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as an InputError (exit 2, one line)."""

    def error(self, message):
        raise InputError(message)


def main(name: str, argv=None) -> int:
    """``python -m compare.figures.<module>``: one figure, the reproduction's options and store;
    exit 0, 2 (bad arguments), 1 (a run or the figure failed), one line on stderr."""
    module = figure_module(name)
    parser = _Parser(prog=f"python -m compare.figures.{module.__name__.rsplit('.', 1)[-1]}", description=module.TITLE)
    add_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
        result = reproduce_from(args, only=[name], write_report=False)
    except UavfogError as exc:
        print(f"{parser.prog}: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"{parser.prog}: interrupted", file=sys.stderr)
        return 130
    if args.json:
        print(json.dumps(result, allow_nan=False))
    else:
        runs = result["runs"]
        print(f"runs: {runs['total']} ({runs['done']} done, {runs['resumed']} resumed, {runs['failed']} failed)")
        for fig, status in result["figures"].items():
            print(f"{fig}: {status}")
            for path in result["files"][fig]:
                print(f"  {path}")
    return 0
