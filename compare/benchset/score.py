"""``bench score``: rows for answers written by an outside tool (docs/bench.md "Answer format").

``DIR/<id>.json`` holds the answer to instance ``id`` (optionally with ``"time_s"``, the
tool's own time in seconds: a finite number >= 0, or null or ``[]`` for none). A missing
file, a file that is not strict JSON (read as every input file is,
``formulations.core.jsonfile``: no repeated key, no ``NaN``), a malformed ``time_s`` or an
answer the model rejects is a row saying why (``compare.benchset.board``), never an error of
the command.
"""

from __future__ import annotations

import sys
from pathlib import Path

from compare.benchset.answers import invalid
from compare.benchset.kinds import judge
from compare.benchset.board import Row, make_row
from formulations.core.errors import InputError
from formulations.core.jsonfile import load_json
from formulations.core.model import is_number


def read_answer(path: Path):
    """The parsed answer, or a one-line reason why there is none."""
    if not path.is_file():
        return None, "missing"
    try:
        return load_json(path, "answer"), None
    except InputError as exc:
        return None, f"malformed: {' '.join(str(exc).split())}"


def answer_time(answer) -> float | None:
    """An answer's optional ``time_s`` (seconds); InputError unless it is a finite number >= 0
    or absent (missing, null or ``[]``)."""
    t = answer.get("time_s") if isinstance(answer, dict) else None
    if t is None or t == []:
        return None
    if not (is_number(t) and 0 <= t <= sys.float_info.max):
        raise InputError(f"time_s: must be a finite number of seconds >= 0, got {t!r:.40}")
    return float(t)


def score(entries, answers: str | Path, method: str) -> list[Row]:
    """One judged row per entry from the answer files in ``answers``."""
    answers = Path(answers)
    return [score_one(entry, answers / f"{entry.instance.id}.json", method) for entry in entries]


def score_one(entry, path: Path, method: str) -> Row:
    """The judged row of the answer file ``path`` to ``entry``."""
    answer, reason = read_answer(path)
    if reason:
        return make_row(entry, method, invalid(reason), None)
    try:
        t = answer_time(answer)
    except InputError as exc:
        return make_row(entry, method, invalid(f"malformed: {exc}"), None)
    return make_row(entry, method, judge(entry.instance, answer), t)
