"""``uavfog reproduce``: every figure of the paper's section V and ours, ``summary.json``, ``report.md``.

Options (docs/interface.md section 7) are those of every figure script
(``compare.figures.script``), plus ``--only NAME[,NAME]`` (only these figures, by ``NAME``
or module name) and ``--no-report`` (leave ``summary.json`` and ``report.md`` alone: what
a figure script run alone does). Exit codes: 0 success, 2 bad arguments, 1 a run or figure
failed (the outputs are still written; the message names the first failed run's reason
and whether a re-run can fix it).
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag


def register(sub) -> None:
    from compare.figures.script import add_arguments

    p = sub.add_parser("reproduce", help="re-run the paper's experiments: figures, summary.json, report.md")
    add_arguments(p)
    p.add_argument("--only", default=None, metavar="NAME[,NAME]",
                   help="only these figures (fig3 ... fig8, gap, scale, mass, channels, global, fleet, or their module names)")
    p.add_argument("--no-report", action="store_true", help="do not write summary.json and report.md")
    add_json_flag(p)
    p.set_defaults(func=run, summarize=output.reproduce_summary)


def run(args) -> dict:
    from compare.figures.script import reproduce_from

    only = None if not args.only else [s.strip() for s in args.only.split(",") if s.strip()]
    return reproduce_from(args, only=only, write_report=not args.no_report)
