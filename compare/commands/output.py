"""Human output of the subcommands (docs/interface.md section 1): what matters, as aligned
``label  value`` rows and tables, never Python reprs. ``--json`` prints the object itself.

A command may give ``summarize(obj) -> list[str]`` (``set_defaults(summarize=...)``);
otherwise ``render`` lays out any result object: scalars as rows, a dict as an indented
block, a list of objects as a table, a long list of numbers or points by its size and ends.
"""

from __future__ import annotations

import math
from collections import Counter

from formulations.core.result import json_value

#: Lists of numbers longer than this are shown by their size and ends.
SHORT_LIST = 8


def number(value, digits: int = 6) -> str:
    """A value as a reader wants it: numbers with ``digits`` significant digits, ``-`` for none."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}" if abs(value) >= 10_000 else str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}" if math.isfinite(value) else str(value)
    return str(value)


def rows(pairs, indent: str = "") -> list[str]:
    """``[(label, value), ...]`` -> aligned ``label  value`` lines (None rows skipped)."""
    pairs = [(k, v) for k, v in pairs if v is not None]
    width = max((len(k) for k, _ in pairs), default=0)
    return [f"{indent}{k.ljust(width)}  {v}" for k, v in pairs]


def table(header: list[str], body: list[list], indent: str = "") -> list[str]:
    """A left-aligned text table (numbers right-aligned) with a rule under the header."""
    cells = [[number(c) for c in row] for row in body]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(header)]
    numeric = [all(isinstance(row[i], (int, float)) or row[i] is None for row in body) for i in range(len(header))]

    def line(values):
        return indent + "  ".join(v.rjust(w) if num else v.ljust(w) for v, w, num in zip(values, widths, numeric)).rstrip()

    return [line(header), indent + "  ".join("-" * w for w in widths), *(line(r) for r in cells)]


def render(obj: dict, indent: str = "") -> list[str]:
    """Any result object laid out for reading (module doc)."""
    out: list[str] = []
    scalars = []

    def flush():
        out.extend(rows(scalars, indent))
        scalars.clear()

    for key, value in json_value(obj).items():
        if isinstance(value, dict) and value:
            flush()
            out.append(f"{indent}{key}:")
            out.extend(render(value, indent + "  "))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            flush()
            header = list(dict.fromkeys(k for v in value for k in v))
            out.append(f"{indent}{key}:")
            out.extend(table(header, [[_cell(v.get(k)) for k in header] for v in value], indent + "  "))
        else:
            scalars.append((key, short(value)))
    flush()
    return out


def short(value) -> str:
    """A scalar, a short list in full, a long list by its size and ends, a path by its points."""
    if isinstance(value, list):
        if value and all(isinstance(v, list) and len(v) == 2 for v in value):
            return f"{len(value)} points, from {_point(value[0])} to {_point(value[-1])}"
        if len(value) <= SHORT_LIST:
            return "[" + ", ".join(number(v) if not isinstance(v, (list, dict)) else str(v) for v in value) + "]" if value else "none"
        return f"{len(value)} values, from {number(value[0])} to {number(value[-1])}"
    if isinstance(value, dict):
        return "none"
    return number(value)


def _cell(value):
    return value if isinstance(value, (int, float, type(None))) and not isinstance(value, bool) else short(value)


def _point(p) -> str:
    return "(" + ", ".join(number(v, 5) for v in p) + ")"


def seconds(value) -> str | None:
    return None if value is None else f"{value:.3g} s"


def gap(objective, lower_bound) -> str | None:
    """``(objective - bound) / objective`` in percent, when both are known."""
    if objective is None or lower_bound is None or not objective > 0:
        return None
    return f"{100.0 * (objective - lower_bound) / objective:.3g} %"


def site_counts(decision: dict | None) -> str | None:
    """``MD 12, UAV 20, DC 4`` from a decision object's ``site`` list (partial: by largest share)."""
    if not decision:
        return None
    sites = [s if isinstance(s, str) else ("MD", "UAV", "DC")[max(range(3), key=lambda i: s[i])] for s in decision["site"]]
    count = Counter(sites)
    return ", ".join(f"{name} {count.get(name, 0)}" for name in ("MD", "UAV", "DC")) + f"  ({len(sites)} tasks)"


def budget_use(obj: dict) -> str | None:
    """``channels 12.5, CPU 8 GHz`` per UAV (``UAV 0: ...; UAV 1: ...`` for a fleet) from a
    result's ``channels_used`` and ``cpu_used``."""
    channels, cpu = obj.get("channels_used"), obj.get("cpu_used")
    if channels is None or cpu is None:
        return None
    parts = [f"channels {number(c)}, CPU {number(f / 1e9)} GHz" for c, f in zip(channels, cpu)]
    return parts[0] if len(parts) == 1 else "; ".join(f"UAV {u}: {part}" for u, part in enumerate(parts))


def mission_summary(obj: dict) -> list[str]:
    """``uavfog mission``: the combination, the stop slot and L with its parts, the path, the work
    (a fleet's: ``fleet_summary``)."""
    if "stops" in obj:
        return fleet_summary(obj)
    parts = f"S {number(obj['S_at_stop'])} + flight energy {number(obj['flight_energy'])}"
    slot = f"{obj['t_stop']}" + (f" of {obj['T_end']} ({100 * obj['stop_fraction']:.3g} % of the way)" if "T_end" in obj else "")
    how = obj.get("planner"), obj.get("assign"), {"search": "stop search (TDO)", "end": "path end",
                                                  "global": "global stop"}.get(obj.get("stop_kind"))
    return rows([
        ("method", obj["method"]), ("parts", ", ".join(h for h in how if h) or None), ("status", obj["status"]),
        ("L", number(obj["L"])), ("L parts", parts),
        ("lower bound", number(obj["lower_bound"]) if "lower_bound" in obj else None),
        ("gap", gap(obj["L"], obj.get("lower_bound"))),
        ("stop slot", slot), ("stop point", _point(obj["stop"]) + " m"),
        ("L at start/end", f"{number(obj['L_start'])} / {number(obj['L_end'])}" if "L_start" in obj else None),
        ("path", f"R {number(obj['path_R'])}, {number(obj['path_length_m'])} m, {len(obj['path'])} points"
                 + (", crosses obstacles" if obj.get("crosses_obstacles") else "")),
        ("sites at stop", site_counts(obj.get("decision"))),
        ("solves", number(obj["n_assignment_solves"]) + (f" ({obj['n_replayed']} replayed)" if obj.get("n_replayed") else "")),
        ("time", seconds(obj["solve_time_s"])), ("seed", number(obj["seed"])),
    ])


def fleet_summary(obj: dict) -> list[str]:
    """A fleet mission: L with its parts and bound, one row per UAV's stop, the work."""
    head = rows([
        ("method", obj["method"]), ("status", obj["status"]), ("L", number(obj["L"])),
        ("L parts", f"S {number(obj['S_at_stop'])} + flight energy {number(obj['flight_energy'])}"),
        ("lower bound", number(obj["lower_bound"]) if "lower_bound" in obj else None),
        ("gap", gap(obj["L"], obj.get("lower_bound"))), ("sites at stops", site_counts(obj.get("decision"))),
        ("solves", number(obj["n_assignment_solves"]) + (f" of {number(obj['n_tuples'])} placements"
                                                          if "n_tuples" in obj else "")),
        ("time", seconds(obj["solve_time_s"])), ("seed", number(obj["seed"])),
    ])
    stops = [[str(s["uav"]), "start" if s["cell"] is None else f"({s['cell'][0]}, {s['cell'][1]})",
              _point(s["position"]) + " m", str(s["slots"])] for s in obj["stops"]]
    return head + ["", *table(["UAV", "cell", "position", "slots"], stops)]


def reproduce_summary(obj: dict) -> list[str]:
    """``uavfog reproduce``: where the outputs went, the runs, each figure with its files, the claims."""
    runs = obj.get("runs", {})
    head = rows([
        ("output folder", obj.get("out")), ("summary", obj.get("summary")), ("report", obj.get("report")),
        ("runs", ", ".join(f"{runs[k]} {k}" for k in ("total", "done", "resumed", "failed") if k in runs) or None),
        ("wall time", seconds(obj.get("wall_time_s"))),
    ])
    files = obj.get("files", {})
    figures = [[name, status, ", ".join(files.get(name, ())) or "-"] for name, status in obj.get("figures", {}).items()]
    claims = [[claim, verdict] for claim, verdict in obj.get("claims", {}).items()]
    out = head
    if figures:
        out += ["", *table(["figure", "status", "files"], figures)]
    if claims:
        out += ["", *table(["claim", "verdict"], claims)]
    return out
