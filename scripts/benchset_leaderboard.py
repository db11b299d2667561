"""Measure the leaderboard of docs/bench.md on the released set uavfog-bench/1.

Runs each method through ``compare.benchset.runner`` (one results store, resumable), then
writes the rows shipped as the profile's reference
(``compare/benchset/data/uavfog-bench-1-board.json``), the performance-profile figure and its
CSV (``docs/figures/bench_profile.png``, ``.csv``) and prints the markdown table.

    python scripts/benchset_leaderboard.py --db /tmp/board.sqlite --jobs 2 \
        --methods ran,ga,pso,ca,nlp,best,exact --planners aco,planner:exact --mission-methods best
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from compare.benchset import board, release, runner  # noqa: E402
from compare.store import Store  # noqa: E402
from formulations.core.result import json_value  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--db", required=True)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--methods", default="best,exact,ran,pso,ga,ca,nlp", help="assignment methods (assignment instances)")
    ap.add_argument("--mission-methods", default="best", help="assignment methods also run on the mission instances")
    ap.add_argument("--planners", default="aco,planner:exact", help="planners (path instances)")
    ap.add_argument("--collect", action="store_true", help="solve nothing: tabulate the calls already in the store")
    args = ap.parse_args()
    entries = release.load()
    assignment = [e for e in entries if e.instance.kind == "assignment"]
    mission = [e for e in entries if e.instance.kind == "mission"]
    paths = [e for e in entries if e.instance.kind == "path"]
    plan = [(m, assignment) for m in _names(args.methods)] + [(m, mission) for m in _names(args.mission_methods)]
    plan += [(m, paths) for m in _names(args.planners)]
    rows = []
    with Store(args.db) as store:
        for method, chosen in plan:  # the outputs are rewritten after each method: a cut run keeps what it measured
            rows += (runner.stored_rows(chosen, method, store) if args.collect
                     else runner.run(chosen, method, store, jobs=args.jobs))
            write(rows)
    print(board.markdown(board.leaderboard(rows)))


def write(rows) -> None:
    data = ROOT / "compare" / "bench" / "data" / "uavfog-bench-1-board.json"
    data.write_text(json.dumps(json_value([asdict(r) for r in rows])) + "\n")
    board.plot_profile(rows, ROOT / "docs" / "figures" / "bench_profile.png", "uavfog-bench/1: all methods")
    (ROOT / "docs" / "figures" / "bench_leaderboard.md").write_text(board.markdown(board.leaderboard(rows)))


def _names(text: str) -> list[str]:
    return [s.strip() for s in text.split(",") if s.strip()]


if __name__ == "__main__":
    main()
