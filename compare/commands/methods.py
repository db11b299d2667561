"""``uavfog methods``: every registered method, built-in or plug-in (docs/interface.md).

For each: name, kind, summary, capabilities, module, and its settings (nested settings
flattened to dotted keys, as ``--option`` takes them) with their types, defaults and
accepted ranges (``formulations.core.settings``). A plug-in whose module is not importable
is listed with ``settings_error`` instead.
"""

from __future__ import annotations

from compare.commands import output
from compare.commands.common import add_json_flag
from formulations.options import describe
from formulations import registry
from formulations.core.errors import InputError


def register(sub) -> None:
    p = sub.add_parser("methods", help="list the registered methods, their capabilities and settings")
    p.add_argument("--kind", choices=registry.KINDS, default=None, help="only assignment methods or only planners")
    add_json_flag(p)
    p.set_defaults(func=run, summarize=summarize)


def run(args) -> dict:
    kinds = registry.KINDS if args.kind is None else (args.kind,)
    return {"methods": [method_entry(spec) for kind in kinds for spec in registry.specs(kind)]}


def method_entry(spec: registry.MethodSpec) -> dict:
    entry = {"name": spec.name, "kind": spec.kind, "summary": spec.summary,
             "capabilities": sorted(spec.capabilities), "module": spec.module, "settings": []}
    try:
        cls = spec.settings_class()
    except (InputError, ImportError, AttributeError) as exc:
        entry["settings_error"] = " ".join(str(exc).split())
        return entry
    entry["settings_class"] = None if cls is None else cls.__name__
    entry["settings"] = [{"key": i.key, "type": i.type, "default": i.default, "range": i.range} for i in describe(cls)]
    return entry


def summarize(obj: dict) -> list[str]:
    """A table of the methods, then each one's settings."""
    methods = obj["methods"]
    lines = output.table(["kind", "name", "capabilities", "summary"],
                         [[m["kind"], m["name"], ", ".join(m["capabilities"]) or "-", m["summary"]] for m in methods])
    for m in methods:
        lines += ["", f"{m['kind']} {m['name']}  ({m['module']})"]
        if "settings_error" in m:
            lines.append(f"  settings: unavailable ({m['settings_error']})")
        elif not m["settings"]:
            lines.append("  no settings")
        else:
            lines += output.table(["setting", "type", "default", "range"],
                                  [[s["key"], s["type"], output.short(s["default"]), s["range"] or "-"]
                                   for s in m["settings"]], "  ")
    return lines
