"""``uavfog maps``: the Moving AI street maps shipped with uavfog (docs/interface.md).

Each can be named wherever a map file is taken (``uavfog plan Boston_0_256``, ``uavfog
scenario --map Boston_0_256.map``) when no file of that name is in the working folder:
name, size, blocked cells, the benchmark's scenario rows and the installed file.
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag
from formulations.core.grid import load_movingai, load_movingai_scen
from formulations.data import MAPS, movingai_map, movingai_scen


def register(sub) -> None:
    p = sub.add_parser("maps", help="list the shipped Moving AI maps (their names work wherever a .map file does)")
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    return {"maps": [map_entry(name) for name in MAPS]}


def map_entry(name: str) -> dict:
    grid = load_movingai(movingai_map(name))
    return {"name": name, "width": grid.width, "height": grid.height, "blocked": int(grid.blocked.sum()),
            "scenarios": len(load_movingai_scen(movingai_scen(name))), "file": str(movingai_map(name))}


def summarize(obj: dict) -> list[str]:
    return output.table(["name", "width", "height", "blocked", "scenarios", "file"],
                        [[m["name"], m["width"], m["height"], m["blocked"], m["scenarios"], m["file"]] for m in obj["maps"]])
