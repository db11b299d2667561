"""``bench score``: rows for answers written by an outside tool (docs/bench.md "Answer format").

``DIR/<id>.json`` holds the answer to instance ``id`` (optionally with ``"time_s"``, the
tool's own time). A missing file, a file that is not JSON, or an answer the model rejects
is a row saying why (``compare.bench.board``), never an error of the command.
"""

from __future__ import annotations

import json
from pathlib import Path

from compare.bench.answers import invalid, judge
from compare.bench.board import Row, make_row
from formulations.core.model import is_number


def read_answer(path: Path):
    """The parsed answer, or a one-line reason why there is none."""
    if not path.is_file():
        return None, "missing"
    try:
        return json.loads(path.read_text()), None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
        return None, f"malformed: {' '.join(str(exc).split())}"


def score(entries, answers: str | Path, method: str) -> list[Row]:
    """One judged row per entry from the answer files in ``answers``."""
    answers = Path(answers)
    rows = []
    for entry in entries:
        answer, reason = read_answer(answers / f"{entry.instance.id}.json")
        verdict = invalid(reason) if reason else judge(entry.instance, answer)
        t = answer.get("time_s") if isinstance(answer, dict) else None
        rows.append(make_row(entry, method, verdict, float(t) if is_number(t) else None))
    return rows
