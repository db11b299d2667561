"""Write docs/interface.md section 10's table of method settings from the settings
dataclasses themselves (``formulations.options.describe``: every key, type, default and
accepted range, ``formulations.core.settings``).

Run ``python scripts/settings_table.py`` after changing a setting: it rewrites the table
between the markers in docs/interface.md; ``--check`` only reports (exit 1) whether the doc
differs. ``tests/test_settings_ranges.py`` runs the check. The table lists the built-in
methods (plug-ins show theirs in ``uavfog methods``) and the two stop settings of
``uavfog mission --stop-option``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import marked_table
from formulations.options import describe
from formulations import registry
from formulations.mission.global_stop import GlobalSettings
from formulations.mission.search import TdoSettings

DOC = Path(__file__).resolve().parents[1] / "docs" / "interface.md"
BEGIN = "<!-- settings table: written by scripts/settings_table.py, do not edit by hand -->"
END = "<!-- end of the settings table -->"
HEADER = "| method | key | type | default | accepted |\n|---|---|---|---|---|"
BUILT_IN = ("formulations.", "heuristics.")


def owners() -> list[tuple[str, type]]:
    """``(label, settings class)`` of every built-in method, then the mission's stops."""
    out = []
    for kind in registry.KINDS:
        for spec in registry.specs(kind):
            if spec.module.startswith(BUILT_IN) and spec.settings is not None:
                out.append((f"{kind} `{spec.name}`", spec.settings_class()))
    return out + [("mission `--stop search`", TdoSettings), ("mission `--stop global`", GlobalSettings)]


def cell(text) -> str:
    return str(text).replace("|", "\\|")


def table() -> str:
    """The whole table, markers included."""
    rows = []
    for label, cls in owners():
        for info in describe(cls):
            default = f"`{json.dumps(info.default)}`"
            accepted = info.range.replace("`", "")
            rows.append(f"| {label} | `{info.key}` | `{cell(info.type)}` | {cell(default)} | {cell(accepted)} |")
    return "\n".join([BEGIN, HEADER, *rows, END])


TABLE = marked_table.MarkedTable(DOC, BEGIN, END, table, "settings_table.py", __doc__.splitlines()[0])
#: ``doc`` with its table rewritten; the command line (write, or ``--check``).
with_table, main = TABLE.with_table, TABLE.main


if __name__ == "__main__":
    sys.exit(main())
