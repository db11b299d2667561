"""Write docs/model.md section 10's parameter table from the one parameter table
(``formulations.core.scenario.PARAMETERS``, the ``paper`` and ``small`` presets).

Run ``python scripts/param_table.py`` after changing a parameter: it rewrites the table
between the markers in docs/model.md; ``--check`` only reports (exit 1) whether the doc
differs. ``tests/test_param_table.py`` runs the check.
"""

from __future__ import annotations

import sys
from pathlib import Path

import marked_table
from formulations.core.ranges import num_text
from formulations.core.scenario import ORDERED_PAIRS, PARAMETERS, PRESETS, Param

DOC = Path(__file__).resolve().parents[1] / "docs" / "model.md"
BEGIN = "<!-- parameter table: written by scripts/param_table.py, do not edit by hand -->"
END = "<!-- end of the parameter table -->"
HEADER = ("| name | symbol | meaning | unit | `paper` | `small` | accepted range |\n"
          "|---|---|---|---|---|---|---|")


def value_text(value) -> str:
    """A default as the table writes it: numbers as in the ranges, names in backticks."""
    return f"`{value}`" if isinstance(value, str) else num_text(value)


def range_text(param: Param) -> str:
    """The accepted range, the order of a min/max pair and the row's own rule."""
    rules = [f"<= `{hi}`" for lo, hi in ORDERED_PAIRS if lo == param.name]
    rules += [f">= `{lo}`" for lo, hi in ORDERED_PAIRS if hi == param.name]
    text = ", ".join([param.range.text(), *rules, *([param.note] if param.note else [])])
    return text.replace("|", "\\|")


def row(param: Param) -> str:
    """One table row: the ``small`` cell is empty where the preset equals ``paper``."""
    paper, small = (getattr(PRESETS[p], param.name) for p in ("paper", "small"))
    cells = [f"`{param.name}`", param.symbol, param.doc, param.unit, param.shown or value_text(paper),
             "" if small == paper else value_text(small), range_text(param)]
    return "| " + " | ".join(cells) + " |"


def table() -> str:
    """The whole table, markers included."""
    return "\n".join([BEGIN, HEADER, *(row(p) for p in PARAMETERS), END])


TABLE = marked_table.MarkedTable(DOC, BEGIN, END, table, "param_table.py", __doc__.splitlines()[0])
#: ``doc`` with its table rewritten; the command line (write, or ``--check``).
with_table, main = TABLE.with_table, TABLE.main


if __name__ == "__main__":
    sys.exit(main())
