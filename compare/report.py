"""``summary.json`` and ``report.md``: the paper's headline claims next to ours (issue 7).

Each claim has the paper's sentence and numbers, our spread over runs (n, mean, std,
min, quartiles, max: ``compare.figures.spread``) and a verdict by a stated rule:

- "up to X" (CA, ACO): reproduced when our maximum reaches X;
- "more than X" (TDO): reproduced when our median exceeds X (vs PSO and vs GA without TDO);
- convergence (about 25 vs about 35 iterations): reproduced when PSO's median
  iteration count is below GA's (the paper's qualitative claim; the counts are shown).

A claim whose figure could not run is present with ``"available": false`` and the reason
(e.g. "not available: formulations.mission.tdo missing"), never with invented numbers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from compare.figures import M_FACTORS
from formulations.core.result import json_value

CLAIMS = (
    {"id": "convergence", "figure": "fig3", "paper": "PSO converges in about 25 iterations, GA in about 35",
     "paper_values": {"pso_iterations": 25, "ga_iterations": 35}},
    {"id": "ca", "figure": "fig6", "paper": "CA reduces the total consumption by up to 30 % compared to GA and PSO",
     "paper_values": {"ca_vs_ga": 0.30, "ca_vs_pso": 0.30}},
    {"id": "tdo", "figure": "fig8", "paper": "TDO (on top of CA) reduces the total consumption by more than 45 %",
     "paper_values": {"reduction": 0.45}, "depends_on_M": True},
    {"id": "aco", "figure": "fig8", "paper": "ACO saves up to 25.56 % compared to CA and 57.47 % compared to RAN",
     "paper_values": {"aco_vs_ca": 0.2556, "aco_vs_ran": 0.5747}, "depends_on_M": True},
)


def verdict(claim_id: str, ours: dict) -> str:
    """The rule of the module doc, or "no data"."""
    def stat(name, key):
        v = ours.get(name, {})
        return v.get(key) if isinstance(v, dict) else None

    if claim_id == "convergence":
        p, g = stat("pso", "iterations"), stat("ga", "iterations")
        if not p or not g or p.get("n", 0) == 0 or g.get("n", 0) == 0:
            return "no data"
        return "reproduced" if p["median"] < g["median"] else "not reproduced"
    checks = {"ca": [("ca_vs_ga", "max", 0.30), ("ca_vs_pso", "max", 0.30)],
              "tdo": [("tdo_vs_pso", "median", 0.45), ("tdo_vs_ga", "median", 0.45)],
              "aco": [("aco_vs_ca", "max", 0.2556), ("aco_vs_ran", "max", 0.5747)]}[claim_id]
    results = []
    for name, key, target in checks:
        v = ours.get(name, {})
        if v.get("n", 0) == 0:
            return "no data"
        results.append(v[key] >= target if key == "max" else v[key] > target)
    return "reproduced" if all(results) else ("partly reproduced" if any(results) else "not reproduced")


def build_summary(results: dict, *, profile, stats, wall_time_s: float, db: str, compute_time_s: float) -> dict:
    """The ``summary.json`` object from the figures' results (``name -> FigureResult``)."""
    claims = []
    for c in CLAIMS:
        fig = results.get(c["figure"])
        entry = {k: v for k, v in c.items()}
        if fig is None or fig.status != "ok" or c["id"] not in fig.claims:
            entry.update(available=False, reason=fig.status if fig is not None and fig.status != "ok" else "not run")
        else:
            entry.update(available=True, ours=fig.claims[c["id"]], verdict=verdict(c["id"], fig.claims[c["id"]]))
        claims.append(entry)
    tables = {}
    for fig in results.values():
        tables.update(fig.tables)
    fig8 = results.get("fig8")
    sens = {"m_factors": list(M_FACTORS), "available": bool(fig8 and fig8.status == "ok"),
            "by_link_model": tables.pop("sensitivity", {})}
    if not sens["available"]:
        sens["reason"] = fig8.status if fig8 is not None else "not run"
    invariants = {
        "lb_violations": tables.pop("lb_violations", None),
        "tdo_above_ca_runs": tables.pop("tdo_above_ca_runs", None),
    }
    return {
        "format": "uavfog-reproduce/1",
        "profile": {"name": profile.name, "runs": profile.runs, "preset": profile.preset,
                    "sensitivity_runs": min(profile.sensitivity_runs, profile.runs)},
        "wall_time_s": wall_time_s,
        "compute_time_s": compute_time_s,
        "db": db,
        "runs": {"total": stats.total, "resumed": stats.resumed, "done": stats.done, "failed": stats.failed},
        "claims": claims,
        "sensitivity": sens,
        "gap": {"available": "gap" in tables, "by_method": tables.pop("gap", {}),
                "lower_bound_source": tables.pop("lower_bound_source", None)},
        "invariants": invariants,
        "tables": tables,
        "figures": {name: fig.to_json() for name, fig in results.items()},
    }


def write(out: Path, summary: dict) -> tuple[Path, Path]:
    out = Path(out)
    js = out / "summary.json"
    js.write_text(json.dumps(json_value(summary), indent=1, allow_nan=False) + "\n")
    md = out / "report.md"
    md.write_text(markdown(summary))
    return js, md


def _pct(v) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{100 * v:.1f} %"


def _fmt_spread(s: dict, pct: bool = True) -> str:
    if not s or s.get("n", 0) == 0:
        return "no data"
    f = _pct if pct else (lambda v: f"{v:.1f}")
    return (f"mean {f(s['mean'])} ± {f(s['std'])}, median {f(s['median'])} [q25 {f(s['q25'])}, q75 {f(s['q75'])}], "
            f"max {f(s['max'])} (n={s['n']})")


def markdown(summary: dict) -> str:
    p = summary["profile"]
    lines = ["# Reproduction of the paper's section V", "",
             (f"Profile `{p['name']}`: {p['runs']} runs per method, preset `{p['preset']}`; "
              f"{summary['runs']['total']} runs ({summary['runs']['resumed']} resumed from the store, "
              f"{summary['runs']['failed']} failed); wall time of this invocation {summary['wall_time_s']:.0f} s, "
              f"compute time of all its runs (sum of their wall times) {summary['compute_time_s']:.0f} s. Store: `{summary['db']}`."), "",
             "## Headline claims", "", "| claim | paper | ours | verdict |", "|---|---|---|---|"]
    for c in summary["claims"]:
        if not c["available"]:
            lines.append(f"| {c['id']} | {c['paper']} | {c['reason']} | - |")
            continue
        ours = c["ours"]
        if c["id"] == "convergence":
            cell = "<br>".join(f"{m.upper()}: iterations {_fmt_spread(ours[m]['iterations'], False)}; "
                               f"within xi of final at {_fmt_spread(ours[m]['converged_at'], False)}" for m in ("pso", "ga"))
            ratio = ours["final_pso_over_ga"]
            if ratio.get("n"):
                cell += f"<br>final S of PSO / GA: median {ratio['median']:.4f} [min {ratio['min']:.4f}, max {ratio['max']:.4f}]"
        else:
            cell = "<br>".join(f"{k}: {_fmt_spread(v)}" for k, v in ours.items())
        lines.append(f"| {c['id']} | {c['paper']} | {cell} | {c['verdict']} |")
    lines += ["", ("Reductions are `(L_ref - L_method) / L_ref` per run (Fig. 8's axis); for CA, per run and slot of Fig. 6. "
                   "Verdict rules: `compare/report.py`."), "", "## How much depends on the UAV mass M (and the link model)", ""]
    sens = summary["sensitivity"]
    if not sens["available"]:
        lines.append(f"Not available: {sens.get('reason')}")
    else:
        lines += [(f"On {p['sensitivity_runs']} scenarios; TDO and ACO stop on a profile of evenly spaced slots "
                   "(a feasible stop: an upper bound on the exact TDO's L). Medians over runs."), "",
                  "| link model | M factor | TDO vs CA | TDO vs RAN | ACO vs CA | ACO vs RAN | path flown by TDO |",
                  "|---|---|---|---|---|---|---|"]
        for link, by_f in sens["by_link_model"].items():
            for f, v in by_f.items():
                lines.append(f"| {link} | {float(f):g} | " + " | ".join(_pct(v[k].get("median")) for k in
                                                                         ("tdo_vs_ca", "tdo_vs_ran", "aco_vs_ca", "aco_vs_ran", "tdo_flown")) + " |")
    lines += ["", "## Gap to the certified lower bound (ours)", ""]
    gap = summary["gap"]
    if not gap["available"]:
        lines.append("Not available: " + summary["figures"].get("gap", {}).get("status", "not run"))
    else:
        lines += [f"Lower bound: `formulations.{gap['lower_bound_source']}`.", "",
                  "| method | n | mean gap | median | q75 | max |", "|---|---|---|---|---|---|"]
        for m, s in gap["by_method"].items():
            if s.get("n", 0):
                lines.append(f"| {m} | {s['n']} | {_pct(s['mean'])} | {_pct(s['median'])} | {_pct(s['q75'])} | {_pct(s['max'])} |")
    inv = summary["invariants"]
    lines += ["", "## Invariants", "",
              f"- lower bound <= every method's objective: {_inv(inv['lb_violations'])}",
              f"- TDO's L <= CA's L (same run, same seed): {_inv(inv['tdo_above_ca_runs'])}", "",
              "## Figures", "", "| figure | status | files |", "|---|---|---|"]
    for f in summary["figures"].values():
        lines.append(f"| {f['title']} | {f['status']} | {', '.join(f'`{x}`' for x in f['files'])} |")
    notes = [f"- {name}: {n}" for name, f in summary["figures"].items() for n in f["notes"]]
    if notes:
        lines += ["", "## Notes", "", *notes]
    return "\n".join(lines) + "\n"


def _inv(v) -> str:
    if v is None:
        return "not checked (figure not available)"
    return "holds in every run" if not v else f"VIOLATED in {len(v)} cases: {v[:5]}"
