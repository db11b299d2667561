"""``uavfog bench``: the benchmark set ``uavfog-bench`` (docs/bench.md, docs/interface.md).

``list``, ``export``, ``run``, ``score``, ``verify`` and ``build``; every one reads the
set ``--set`` names: a version shipped with the package by name (``uavfog-bench/1``, the
default, or ``uavfog-bench/2``) or a set file (a rebuilt one). ``build --set`` names the
version to build.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from compare.commands import output
from compare.commands.common import add_json_flag, add_option_flag, option_values, seed_type
from formulations.core.errors import InputError, SolverError, named
from formulations.core.jobs import check_jobs
from formulations.core.log import get_logger

log = get_logger(__name__)


def register(sub) -> None:
    p = sub.add_parser("bench", help="the benchmark set uavfog-bench: list, export, run, score, verify, build")
    actions = p.add_subparsers(dest="action", required=True, parser_class=type(p))

    def action(name, help_text, func, summarize=None):
        a = actions.add_parser(name, help=help_text)
        a.add_argument("--set", dest="set_file", default=None, metavar="NAME|FILE",
                       help=f"a version of the set by name ({', '.join(set_names())}; default {default_set()}) or a set file")
        add_json_flag(a)
        a.set_defaults(func=func, summarize=summarize)
        return a

    a = action("list", "the instances, families and certificate status", run_list)
    a.add_argument("--family", default=None, help="only this family")
    a = action("export", "every scenario as JSON, an index and the best-known answers", run_export)
    a.add_argument("--out", required=True, metavar="DIR")
    a = action("run", "solve every instance with a registered method and score it", run_method, board_summary)
    a.add_argument("--method", required=True, help="a registered assignment method or planner (plug-ins included); planner:NAME for a planner that shares an assignment method's name; mission:NAME for a fleet placement (global, kmeans, stay) on the fleet-mission instances")
    a.add_argument("--family", default=None, help="only this family")
    a.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel workers (default 1)")
    add_option_flag(a)
    a.add_argument("--seed", type=seed_type, default=1, metavar="ROOT", help="root seed >= 0 of the runs' streams (default 1)")
    a.add_argument("--db", default=None, metavar="FILE.sqlite", help="results store (default: OUT/results.sqlite)")
    a.add_argument("--out", required=True, metavar="DIR")
    a = action("score", "score answers written by an outside tool", run_score, board_summary)
    a.add_argument("--answers", required=True, metavar="DIR", help="one <id>.json answer per instance")
    a.add_argument("--name", default=None, help="the method's name in the table (default: the folder's name)")
    a.add_argument("--family", default=None, help="only this family")
    a.add_argument("--out", required=True, metavar="DIR")
    a = action("verify", "recompute every certificate; exit 1 listing any mismatch", run_verify)
    a.add_argument("--family", default=None, help="only this family")
    a.add_argument("--deep", action="store_true",
                   help="also re-run the procedures behind the bounds (minutes); always for a set file that is not "
                        "the release byte for byte")
    a = action("build", "regenerate a version of the set (--set NAME) and the table of certificate times", run_build)
    a.add_argument("--out", required=True, metavar="FILE.json", help="the set file to write")
    a.add_argument("--table", required=True, metavar="FILE.csv", help="the certificate times table")
    a.add_argument("--family", default=None, help=argparse.SUPPRESS)
    a.add_argument("--keep", default=None, metavar="NAME|FILE",
                   help="copy the entries of this set file of the same version whose definition is unchanged "
                        "(certify only the new ones)")
    a.add_argument("--jobs", type=int, default=1, metavar="N", help="parallel workers (default 1)")


def set_names() -> tuple[str, ...]:
    """The shipped versions' names (``compare.benchset``: no kind, solver or set file is
    loaded to write the help)."""
    from compare.benchset import VERSION_NAMES

    return VERSION_NAMES


def default_set() -> str:
    from compare.benchset import DEFAULT_SET

    return DEFAULT_SET


def _read(args):
    """The set file ``--set`` names, read and checked (``release.read``)."""
    from compare.benchset import release

    with named("--set"):
        return release.read(args.set_file)


def _entries(args, set_file=None):
    """The entries of ``--set`` (or the released file) in ``--family``; ``set_file``: the
    ``release.SetFile`` when the caller has read it already."""
    from compare.benchset import instances

    entries = (set_file or _read(args)).entries
    ids = instances.select([e.instance for e in entries], getattr(args, "family", None))
    chosen = {i.id for i in ids}
    return [e for e in entries if e.instance.id in chosen]


def run_list(args) -> dict:
    set_file = _read(args)
    entries = _entries(args, set_file)
    families: dict[str, dict] = {}
    for e in entries:
        f = families.setdefault(e.instance.family, {"kind": e.instance.kind, "instances": 0, "solved": 0})
        f["instances"] += 1
        f["solved"] += bool(e.certificate["solved"])
    rows = [{"id": e.instance.id, "family": e.instance.family, "kind": e.instance.kind,
             "bound": e.certificate["bound"], "best_known": e.certificate["value"], "gap": e.certificate["gap"],
             "solved": e.certificate["solved"]} for e in entries]
    return {"version": set_file.version, "released": set_file.released, "n_instances": len(entries), "n_solved": sum(r["solved"] for r in rows),
            "families": families, "instances": rows}


def run_export(args) -> dict:
    from compare.benchset.export import export

    return export(_entries(args), _out_dir(args.out))


def run_method(args) -> dict:
    from compare.benchset import board, runner
    from compare.store import Store

    check_jobs(args.jobs)
    with named("--method"):
        runner.resolve(args.method)
    options = option_values(args.option)
    runner.full_settings(args.method, options)
    set_file = _read(args)
    entries = runner.applicable(_entries(args, set_file), args.method)
    if not entries:
        raise InputError(f"--family: {args.method!r} answers none of the chosen instances")
    out = _out_dir(args.out)
    with named("--db"):
        store = Store(args.db or out / "results.sqlite")
    with store:
        rows = runner.run(entries, args.method, store, options=options, root=args.seed, jobs=args.jobs)
    written = board.write_outputs(rows, out, reference=reference_rows(), title=f"{set_file.version}: {args.method}")
    return {"method": args.method, "instances": len(rows), **written}


def run_score(args) -> dict:
    from compare.benchset import board
    from compare.benchset.score import score

    answers = Path(args.answers)
    if not answers.is_dir():
        raise InputError(f"--answers: {answers}: not a directory")
    name = args.name or answers.resolve().name
    set_file = _read(args)
    rows = score(_entries(args, set_file), answers, name)
    written = board.write_outputs(rows, _out_dir(args.out), reference=reference_rows(), title=f"{set_file.version}: {name}")
    return {"method": name, "instances": len(rows), "feasible": sum(r.feasible for r in rows), **written}


def board_summary(obj: dict) -> list[str]:
    """``bench run`` and ``bench score`` as text: what was scored, the files written, then each
    method's ``all`` line of the leaderboard as ``leaderboard.md`` shows it (gaps in percent)."""
    from compare.benchset import board

    keys = ("method", "instances", "feasible", "rows", "leaderboard", "profile")
    head = output.rows([(k, output.number(obj[k])) for k in keys if k in obj])
    return head + ["", *output.table(list(board.BOARD_HEADER), [board.board_cells(ln) for ln in obj["summary"]])]


def run_verify(args) -> dict:
    """Every certificate recomputed; deep (the bound re-proved) for every entry no published
    digest vouches for (``release.vouched_ids``: all of a released file's; in another file
    its copies of a released version's entries), which is then said."""
    from compare.benchset import release
    from compare.benchset.verify import verify
    from compare.progress import Progress

    set_file = _read(args)
    entries = _entries(args, set_file)
    vouched = set() if args.deep else release.vouched_ids(set_file)
    deep = {e.instance.id for e in entries if e.instance.id not in vouched}
    re_proved = ("every certificate re-proved" if len(deep) == len(entries) else
                 f"{len(deep)} of {len(entries)} certificates re-proved (the others are a released version's, unchanged)")
    unreleased = "" if set_file.released else (f"{set_file.path} is not the released {set_file.version} set (SHA-256 "
                                               f"{set_file.sha256}): an unreleased set, {re_proved}")
    if unreleased:
        log.info(unreleased)
    with Progress("bench verify", total=len(entries), unit="instance") as bar:
        try:
            failed = verify(entries, deep=deep, progress=bar.update)
        except InputError as exc:
            raise InputError(f"{set_file.path}: {exc}") from None
    if failed:
        listing = "; ".join(f"{i}: {' / '.join(m)}" for i, m in failed.items())
        raise SolverError(f"{len(failed)} of {len(entries)} certificates do not recompute"
                          f"{' (' + unreleased + ')' if unreleased else ''}: {listing}")
    return {"verified": len(entries), "deep": len(deep) == len(entries) > 0, "re_proved": len(deep),
            "version": set_file.version, "released": set_file.released, "sha256": set_file.sha256, "mismatches": 0}


def run_build(args) -> dict:
    from compare.benchset import release
    from compare.benchset.build import build

    check_jobs(args.jobs)
    version = args.set_file or default_set()
    if version not in set_names():
        raise InputError(f"--set: build takes a version by name ({', '.join(set_names())}), got {version!r}")
    with named("--keep"):
        keep = None if args.keep is None else release.read(args.keep)
    return build(args.out, table=args.table, jobs=args.jobs, family=args.family, version=version, keep=keep)


def reference_rows():
    """The released leaderboard's rows (the paper's heuristics and ours), for the profile."""
    from importlib import resources

    from compare.benchset.board import row_from_json

    path = Path(str(resources.files("compare.benchset") / "data" / "uavfog-bench-1-board.json"))
    if not path.is_file():
        return []
    return [row_from_json(r) for r in json.loads(path.read_text())]


def _out_dir(out: str) -> Path:
    path = Path(out)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out: {out}: cannot create the output directory: {exc.strerror or exc}") from None
    return path
