"""``uavfog cache``: the user cache folder (docs/interface.md "The user cache").

Prints the folder (``$UAVFOG_CACHE_DIR``, else the platform's user cache folder) and what
it holds: numba's compiled kernels and the per-map tables (the euclid planner's
visibility graphs). ``--warm`` compiles every kernel now (``compare.kernels``), so no later
command pays numba's first-call compilation; ``--clear`` first empties uavfog's own parts
of the folder, nothing else (``formulations.core.cache.clear_cache``).
"""

from __future__ import annotations

from compare import kernels
from compare.commands import output
from compare.commands.common import add_json_flag
from formulations.core.cache import cache_contents, clear_cache
from formulations.core.jobs import check_jobs


def register(sub) -> None:
    p = sub.add_parser("cache", help="show, warm (compile every kernel now) or clear the user cache folder")
    p.add_argument("--warm", action="store_true", help="compile every numba kernel into the cache now")
    p.add_argument("--clear", action="store_true", help="empty uavfog's parts of the cache folder, nothing else (before --warm)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes of --warm (default 2)")
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    jobs = check_jobs(args.jobs)
    out = {}
    if args.clear:
        out["removed_files"] = clear_cache()
    if args.warm:
        out["warm_s"] = kernels.warm(jobs)
    return {**cache_contents(), **out}


def summarize(obj: dict) -> list[str]:
    lines = [f"folder  {obj['folder']}"]
    if "removed_files" in obj:
        lines.append(f"removed {obj['removed_files']} files")
    rows = [[name, part["files"], round(part["bytes"] / 1e6, 1)] for name, part in obj["parts"].items()]
    lines += output.table(["part", "files", "MB"], rows) if rows else ["(empty)"]
    for name, seconds in obj.get("warm_s", {}).items():
        lines.append(f"warmed  {name} in {seconds:.1f} s")
    return lines
