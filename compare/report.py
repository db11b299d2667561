"""``summary.json`` and ``report.md``: the paper's headline claims next to ours.

Each claim has the paper's sentence and numbers, our spread over runs (n, mean, std,
min, quartiles, max: ``compare.figures.spread``) and a verdict with its reason as
sentences (``judge``). One rule, whatever the number of runs (quick or full):

- **reproduced**: the paper's numbers are reached. Convergence ("about 25 vs about 35
  iterations"): PSO's and GA's median iteration counts are each within ``COUNT_TOLERANCE``
  (20 %) of the paper's, and PSO's is below GA's. A saving "up to X" (CA, ACO): our largest
  saving reaches X; "more than X" (TDO): our median saving exceeds X; every saving of the
  claim must.
- **holds in kind**: the paper's ordering holds but its numbers do not: PSO's median count is
  below GA's; every compared pair's median saving is positive (the method is better in
  the typical run) and its claimed statistic reaches at least ``KIND_FRACTION`` (half) of the
  paper's number (the same order of size: a 3 % saving is not a 45 % saving "in kind").
- **not reproduced**: otherwise.

TDO and ACO are M-dependent (docs/model.md section 7): their saving vs CA grows with M
without limit when the UAV does not fly (the saving is then the flight CA makes and TDO
skips). So a TDO/ACO claim is "not reproduced" whatever its saving unless the median
mission stops inside its path, ``0 < median t*/T_end < 1``.

A claim whose figure could not run is present with ``"available": false`` and the reason
(e.g. "not available: formulations.mission.tdo missing"), never with invented numbers.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from formulations.core.result import json_value
from formulations.mission.request import combinations

CLAIMS = (
    {"id": "convergence", "figure": "fig3", "paper": "PSO converges in about 25 iterations, GA in about 35",
     "paper_values": {"pso_iterations": 25, "ga_iterations": 35}},
    {"id": "ca", "figure": "fig6", "paper": "CA reduces the total consumption by up to 30 % compared to GA and PSO",
     "paper_values": {"ca_vs_ga": 0.30, "ca_vs_pso": 0.30}},
    {"id": "tdo", "figure": "fig8", "paper": "TDO (on top of CA) reduces the total consumption by more than 45 %",
     "paper_values": {"tdo_vs_ca": 0.45}, "depends_on_M": True},
    {"id": "aco", "figure": "fig8", "paper": "ACO saves up to 25.56 % compared to CA and 57.47 % compared to RAN",
     "paper_values": {"aco_vs_ca": 0.2556, "aco_vs_ran": 0.5747}, "depends_on_M": True},
)
#: The claimed savings: claim -> [(our spread, statistic, paper's number)].
CHECKS = {"ca": [("ca_vs_ga", "max", 0.30), ("ca_vs_pso", "max", 0.30)],
          "tdo": [("tdo_vs_ca", "median", 0.45)],
          "aco": [("aco_vs_ca", "max", 0.2556), ("aco_vs_ran", "max", 0.5747)]}
#: Claims whose saving counts only while the median mission stops inside its path.
STOPPED = ("tdo", "aco")
#: "About N iterations": a median count within this fraction of N.
COUNT_TOLERANCE = 0.20
#: A saving holds "in kind" from this fraction of the paper's number on.
KIND_FRACTION = 0.5
VERDICTS = ("reproduced", "holds in kind", "not reproduced")


def verdict(claim_id: str, ours: dict) -> str:
    """``judge``'s verdict alone."""
    return judge(claim_id, ours)[0]


def judge(claim_id: str, ours: dict) -> tuple[str, str]:
    """``(verdict, reason)`` by the one rule of the module doc; verdict "no data" when a
    needed spread is empty."""
    if claim_id == "convergence":
        return _convergence(ours)
    reached, in_kind, sentences = [], [], []
    for name, statistic, target in CHECKS[claim_id]:
        v = ours.get(name, {})
        if v.get("n", 0) == 0:
            return "no data", f"No {_pair(name)} values."
        value = v[statistic]
        reached.append(value >= target if statistic == "max" else value > target)
        in_kind.append(v["median"] > 0 and value >= KIND_FRACTION * target)
        sentences.append(_saving_sentence(name, statistic, value, target, v["median"]))
    level = "reproduced" if all(reached) else "holds in kind" if all(in_kind) else "not reproduced"
    why = " ".join(sentences)
    if claim_id not in STOPPED:
        return level, why
    frac = ours.get(f"{claim_id}_stop_fraction", {})
    if frac.get("n", 0) == 0:
        return "no data", f"No {claim_id.upper()} stop fractions."
    endpoint = ours.get(f"{claim_id}_vs_better_endpoint", {})
    endpoint_text = (f" Against the better endpoint min(L(0), L(T_end)) of its own path the median saving is "
                     f"{_pct(endpoint['median'])}." if endpoint.get("n") else "")
    where = _stop_regime(frac["median"])
    if where is None:
        return level, f"{why} The median mission stops at {_pct(frac['median'])} of its path.{endpoint_text}"
    held = " The saving alone would pass." if level != "not reproduced" else ""
    return "not reproduced", f"{where}{held} {why}{endpoint_text}"


def _pair(name: str) -> str:
    """``"ca_vs_ga"`` -> ``"CA over GA"``."""
    method, _, ref = name.partition("_vs_")
    return f"{method.upper()} over {ref.upper()}"


def _saving_sentence(name: str, statistic: str, value: float, target: float, median: float) -> str:
    method, _, ref = name.partition("_vs_")
    what = "largest" if statistic == "max" else "median"
    reached = value >= target if statistic == "max" else value > target
    verb = "reaching" if reached else "below"
    sentence = f"{method.upper()}'s {what} saving over {ref.upper()} is {_pct(value)}, {verb} the paper's {_pct(target)}"
    if statistic == "max" and not reached:
        kind = "better" if median > 0 else "not better"
        sentence += f"; its median saving is {_pct(median)} ({kind} in the typical run)"
    elif statistic == "median" and not reached and median <= 0:
        sentence += " (not better in the typical run)"
    return sentence + "."


def _stop_regime(median_fraction: float) -> str | None:
    """Why a median stop fraction outside (0, 1) voids a TDO/ACO saving; None inside."""
    if median_fraction <= 0:
        return ("The median mission does not fly: it stops at its start (median t*/T_end = 0), so the saving over CA "
                "is the flight CA makes and TDO skips, which grows with M without limit.")
    if median_fraction >= 1:
        return ("The median mission flies to the end of its path (median t*/T_end = 1), so TDO's stop choice changes "
                "nothing at this M.")
    return None


def _convergence(ours: dict) -> tuple[str, str]:
    p, g = (ours.get(m, {}).get("iterations") for m in ("pso", "ga"))
    if not p or not g or p.get("n", 0) == 0 or g.get("n", 0) == 0:
        return "no data", "No iteration counts."
    paper = {"PSO": 25, "GA": 35}
    ours_med = {"PSO": p["median"], "GA": g["median"]}
    faster = ours_med["PSO"] < ours_med["GA"]
    off = [m for m in paper if abs(ours_med[m] - paper[m]) > COUNT_TOLERANCE * paper[m]]
    first = (f"PSO stops after a median {ours_med['PSO']:g} iterations and GA after {ours_med['GA']:g} "
             f"(the paper: about 25 and 35).")
    if not faster:
        return "not reproduced", f"{first} PSO is not faster than GA."
    if off:
        counts = "both counts are" if len(off) == 2 else f"{off[0]}'s count is"
        return "holds in kind", (f"{first} PSO is faster, as in the paper, but {counts} more than "
                                 f"{100 * COUNT_TOLERANCE:.0f} % off the paper's.")
    return "reproduced", f"{first} PSO is faster and both counts are within {100 * COUNT_TOLERANCE:.0f} % of the paper's."


def build_summary(results: dict, *, profile, stats, wall_time_s: float, db: str, compute_time_s: float) -> dict:
    """The ``summary.json`` object from the figures' results (``name -> FigureResult``)."""
    claims = []
    for c in CLAIMS:
        fig = results.get(c["figure"])
        entry = {k: v for k, v in c.items()}
        if fig is None or fig.status != "ok" or c["id"] not in fig.claims:
            entry.update(available=False, reason=fig.status if fig is not None and fig.status != "ok" else "not run")
        else:
            v, why = judge(c["id"], fig.claims[c["id"]])
            entry.update(available=True, ours=fig.claims[c["id"]], verdict=v, why=why)
        claims.append(entry)
    tables = {}
    for fig in results.values():
        tables.update(fig.tables)
    invariants = {
        "lb_violations": tables.pop("lb_violations", None),
        "tdo_above_ca_runs": tables.pop("tdo_above_ca_runs", None),
        "fleet_bound_violations": tables.pop("fleet_bound_violations", None),
    }
    return {
        "format": "uavfog-reproduce/1",
        "profile": {"name": profile.name, "runs": profile.runs, "preset": profile.preset,
                    "sensitivity_runs": min(profile.sensitivity_runs, profile.runs), "channel_runs": profile.channel_runs},
        "wall_time_s": wall_time_s,
        "compute_time_s": compute_time_s,
        "db": db,
        "runs": {"total": stats.total, "resumed": stats.resumed, "done": stats.done, "failed": stats.failed,
                 "first_failure": None if stats.first_failure is None else stats.first_failure.sentence()},
        "claims": claims,
        "mass": _section(results, "mass", tables.pop("mass", None)),
        "channels": _section(results, "channels", tables.pop("channels", None)),
        "global": _section(results, "global", tables.pop("global", None)),
        "stream": _section(results, "stream", tables.pop("stream", None)),
        "fleet": _section(results, "fleet", tables.pop("fleet", None)),
        "fleet_stop": _section(results, "fleet_stop", tables.pop("fleet_stop", None)),
        "gap": {"available": "gap" in tables, "by_method": tables.pop("gap", {}),
                "lower_bound_source": tables.pop("lower_bound_source", None)},
        "invariants": invariants,
        "tables": tables,
        "figures": {name: fig.to_json() for name, fig in results.items()},
    }


def _section(results: dict, name: str, table: dict | None) -> dict:
    """A figure's table for ``summary.json``, or why it is not there."""
    if table is not None:
        return {"available": True, **table}
    fig = results.get(name)
    return {"available": False, "reason": fig.status if fig is not None and fig.status != "ok" else "not run"}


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
                               f"best S within xi of the run's final S from iteration "
                               f"{_fmt_spread(ours[m]['converged_at'], False)}" for m in ("pso", "ga"))
            ratio = ours["final_pso_over_ga"]
            if ratio.get("n"):
                cell += f"<br>final S of PSO / GA: median {ratio['median']:.4f} [min {ratio['min']:.4f}, max {ratio['max']:.4f}]"
        else:
            cell = "<br>".join(f"{_label(k)}: {_fmt_spread(v)}" for k, v in ours.items())
        why = f"<br>{c['why']}" if c.get("why") else ""
        lines.append(f"| {c['id']} | {c['paper']} | {cell} | **{c['verdict']}**{why} |")
    lines += ["", ("Reductions are `(L_ref - L_method) / L_ref` per run (Fig. 8's axis); for CA, per run and slot of Fig. 6. "
                   f"Verdicts, the same rule at any number of runs: **reproduced** when the paper's numbers are reached "
                   f"(an iteration count within {100 * COUNT_TOLERANCE:.0f} % of the paper's, a saving at least the paper's); "
                   "**holds in kind** when the paper's ordering holds but not its numbers (PSO faster than GA; a positive "
                   f"median saving whose claimed statistic reaches at least {100 * KIND_FRACTION:.0f} % of the paper's); "
                   "else **not reproduced**. A TDO/ACO saving counts only if the median mission stops "
                   "inside its path. Convergence: xi is PSO's and GA's termination tolerance (`termination.xi`, an "
                   "absolute change of the best S; a run stops after `termination.patience` iterations that improve "
                   "it by less)."), ""]
    lines += _stops_section(summary["claims"]) + _mass_section(summary["mass"]) + _channels_section(summary["channels"])
    lines += _global_section(summary.get("global", {"available": False, "reason": "not run"}))
    lines += _stream_section(summary.get("stream", {"available": False, "reason": "not run"}))
    lines += _fleet_section(summary.get("fleet", {"available": False, "reason": "not run"}))
    lines += _fleet_stop_section(summary.get("fleet_stop", {"available": False, "reason": "not run"}))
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
              f"- TDO's L <= CA's L (same run, same seed): {_inv(inv['tdo_above_ca_runs'])}",
              f"- a fleet's certified lower bound <= every answer with its first UAV alone and with the fleet: "
              f"{_inv(inv.get('fleet_bound_violations'))}", "",
              "## Figures", "", "| figure | status | files |", "|---|---|---|"]
    for f in summary["figures"].values():
        lines.append(f"| {f['title']} | {f['status']} | {', '.join(f'`{x}`' for x in f['files'])} |")
    notes = [f"- {name}: {n}" for name, f in summary["figures"].items() for n in f["notes"]]
    if notes:
        lines += ["", "## Notes", "", *notes]
    return "\n".join(lines) + "\n"


def _label(name: str) -> str:
    """A spread's name as a reader's label: ``tdo_vs_ca`` -> "TDO over CA", ``tdo_stop_fraction`` -> "TDO stop fraction t*/T_end"."""
    if name.endswith("_stop_fraction"):
        return f"{name.split('_')[0].upper()} stop fraction t*/T_end"
    if name.endswith("_vs_better_endpoint"):
        return f"{name.split('_')[0].upper()} over the better endpoint"
    return _pair(name) if "_vs_" in name else name


def _median_cell(s: dict) -> str:
    return "-" if not s or not s.get("n") else f"{_pct(s['median'])}"


def _stops_section(claims) -> list[str]:
    """Where TDO and ACO stop at the preset's M, with both savings."""
    lines = ["## Where TDO and ACO stop (preset M)", "",
             "| mission | stop fraction t*/T_end: median [q25, q75] (n) | saving vs CA: median | saving vs better endpoint: median |",
             "|---|---|---|---|"]
    for c in claims:
        if c["id"] not in STOPPED or not c["available"]:
            continue
        o, m = c["ours"], c["id"]
        f = o.get(f"{m}_stop_fraction", {})
        frac = "no data" if not f.get("n") else f"{_pct(f['median'])} [{_pct(f['q25'])}, {_pct(f['q75'])}] (n={f['n']})"
        lines.append(f"| {m.upper()} | {frac} | {_median_cell(o.get(f'{m}_vs_ca'))} | {_median_cell(o.get(f'{m}_vs_better_endpoint'))} |")
    return lines + ["", ("The saving vs the better endpoint `1 - L(t*) / min(L(0), L(T_end))` (docs/model.md section 7) "
                         "cannot be inflated by the choice of M; the saving vs CA (which flies to the end) can."), ""]


MASS_COLUMNS = ("tdo_stop_fraction", "tdo_vs_ca", "tdo_vs_better_endpoint", "aco_stop_fraction", "aco_vs_ca", "aco_vs_better_endpoint")


def _mass_section(mass: dict) -> list[str]:
    lines = ["## How much depends on M, the flight model, the MD layout and the link model", ""]
    if not mass["available"]:
        return lines + [f"Not available: {mass.get('reason')}", ""]
    slot = "the model's 1 m slots" if mass["mission_L"] is None else f"slots of {mass['mission_L']:g} s"
    lines += [(f"On {mass['runs']} scenarios; TDO and ACO stop by the exact stop search on {slot}. "
               f"Medians over runs; the preset's (calibrated) M = {mass['M_preset']:.4g} kg (`M x 1`)."), "",
              "| variant | M (kg) | TDO stop fraction | TDO vs CA | TDO vs better endpoint | ACO stop fraction | ACO vs CA | ACO vs better endpoint |",
              "|---|---|---|---|---|---|---|---|"]
    for name, v in mass["by_variant"].items():
        M = mass["M"].get(name)
        lines.append(f"| {name} | {'-' if M is None else f'{M:.4g}'} | " + " | ".join(_median_cell(v.get(k)) for k in MASS_COLUMNS) + " |")
    rot = mass["rotary"]
    if rot["available"]:
        frac = mass["by_variant"].get("rotary", {}).get("tdo_stop_fraction", {})
        lines += ["", (f"Under `flight_model = rotary` one slot ({rot['slot_s']:g} s) of flight costs {rot['E_u_J']:.3g} J, "
                       f"{rot['factor']:.3g} times the flight energy of a slot at the preset's M: the preset's M describes a "
                       f"rotary-wing UAV that serves about {rot['factor']:.3g} batches per flight "
                       f"(rotary-equivalent M = {mass['M']['rotary']:.4g} kg). A physical UAV that serves one batch should not "
                       f"fly at all: TDO's median stop fraction under `rotary` is {_median_cell(frac)}.")]
    for k, why in mass["rejected"].items():
        lines += ["", f"Variant not run ({k}): {why}."]
    lines += ["", "### MD layout", "", "| layout | G / S*(q0) | TDO stop fraction | TDO vs CA | TDO vs better endpoint | ACO stop fraction | ACO vs CA | ACO vs better endpoint |",
              "|---|---|---|---|---|---|---|---|"]
    for label, v in mass["layout"].items():
        lines.append(f"| {label} | " + " | ".join(_median_cell(v.get(k)) for k in ("G_over_S",) + MASS_COLUMNS) + " |")
    return lines + ["", "`G = S*(q0) - S*(q_end)` (exact method at the start and at the target): what flying to the end can gain.", ""]


def _mean_max(s: dict) -> str:
    return "-" if not s or not s.get("n") else f"{_pct(s['mean'])} / {_pct(s['max'])}"


def _channels_section(ch: dict) -> list[str]:
    lines = ["## Channel regime: when the budget binds, and what CA gains there", ""]
    if not ch["available"]:
        return lines + [f"Not available: {ch.get('reason')}", ""]
    lines += [(f"{ch['runs']} scenarios per cell, batch at the UAV start. Binds: the exact optimum's `sum C >= N_c (1 - {ch['bind_tol']:g})`. "
               "Savings `(S_ref - S) / S_ref`, mean / max."), "",
              "| N_c | R_comm (m) | n | budget binds | CA vs PSO | CA vs GA | CA vs PSO where binding | exact vs PSO |",
              "|---|---|---|---|---|---|---|---|"]
    for v in ch["grid"].values():
        lines.append(f"| {v['N_c']} | {v['R_comm']} | {v['n']} | {_pct(v['binding_share'])} | {_mean_max(v['ca_vs_pso'])} | "
                     f"{_mean_max(v['ca_vs_ga'])} | {_mean_max(v['ca_vs_pso_binding'])} | {_mean_max(v['exact_vs_pso'])} |")
    pooled, cmp = ch["pooled"], ch["comparison"]
    lines += ["", (f"All cells: the budget binds in {pooled['n_binding']} of {pooled['n']} batches; where it binds CA vs PSO "
                   f"{_mean_max(pooled['ca_vs_pso_binding'])}, CA vs GA {_mean_max(pooled['ca_vs_ga_binding'])}; "
                   f"exact vs PSO {_mean_max(pooled['exact_vs_pso'])} (the most any channel rule could save over PSO).")]
    if cmp["available"]:
        lines += ["", (f"The paper's 'up to 30 %' of CA over PSO: where the budget binds, CA's mean saving over PSO is "
                       f"{_pct(cmp['ca_vs_pso_binding_mean'])} ({'CA better' if cmp['ca_better_than_pso_where_binding'] else 'CA worse'}); "
                       f"the exact optimum, the most any channel allocation can save over PSO, saves at most "
                       f"{_pct(cmp['exact_vs_pso_max'])}, so 30 % is "
                       f"{'within reach' if cmp['paper_30pct_reachable'] else 'out of reach of any allocation'} in this grid of N_c and R_comm.")]
    return lines + [""]


GLOBAL_MISSIONS = ("ca", "tdo", "aco", "ours")
#: How the report names a mission's stop kind.
STOP_WORDS = {"end": "at the path's end", "search": "by the stop search along the path (TDO)"}


def _global_section(g: dict) -> list[str]:
    """Every mission's ``L - L_glob`` per MD layout, and how often and how far it falls below."""
    lines = ["## Every mission against the global stop L_glob (ours, docs/model.md section 9)", ""]
    if not g["available"]:
        return lines + [f"Not available: {g.get('reason')}", ""]
    slot = "the model's 1 m slots" if g["mission_L"] is None else f"slots of {g['mission_L']:g} s"
    share = g.get("solved_share", {})
    lines += [(f"On {g['runs']} scenario{'s' if g['runs'] != 1 else ''} per MD layout, {slot}. `L_glob` = the best stop over the start and every reachable "
               "free cell centre (branch and bound with `best`, certified"
               + (f"; median {_pct(share['median'])} of the candidate cells solved" if share.get("n") else "") + "). "
               "`L - L_glob`: median relative difference [q25, q75] (absolute median); below: missions with `L < L_glob` "
               "(possible only for a stop between cell centres or a path through obstacles), the largest shortfall and how many "
               "of them fly through an obstacle."), "",
              "| layout | mission | n | L - L_glob (relative): median [q25, q75] | absolute median | max | below L_glob | largest shortfall | through obstacles |",
              "|---|---|---|---|---|---|---|---|---|"]
    for layout, by_m in g["by_layout"].items():
        for m in GLOBAL_MISSIONS:
            v = by_m.get(m)
            if not v or not v["rel"].get("n"):
                continue
            r, d = v["rel"], v["diff"]
            lines.append(f"| {layout} | {m.upper()} | {v['n']} | {_pct(r['median'])} [{_pct(r['q25'])}, {_pct(r['q75'])}] | "
                         f"{d['median']:.4g} | {_pct(r['max'])} | {v['n_below']} of {v['n']} | "
                         f"{_pct(v['max_below_rel']) if v['n_below'] else '-'} | {v['n_below_crossing'] if v['n_below'] else '-'} |")
    named = combinations()
    lines += ["", "Missions (docs/interface.md section 6): " + "; ".join(
        f"{m.upper()} = planner {named[m].planner}, assignment {named[m].assign}, "
        f"stop {STOP_WORDS[named[m].stop]}" for m in GLOBAL_MISSIONS) + "."]
    bad = g["lb_above_L"]
    lines += ["", f"- certified lower bound <= L_glob: {'holds in every run' if not bad else f'VIOLATED in {len(bad)} runs: {bad[:5]}'}", ""]
    return lines


def _stream_section(st: dict) -> list[str]:
    """Where moving pays in a stream: staying's regret and the best online policy's, per flight model."""
    lines = ["## A stream of batches: where moving pays (ours, docs/model.md section 11)", ""]
    if not st["available"]:
        return lines + [f"Not available: {st.get('reason')}", ""]
    sentences = []
    for model, v in st["by_flight_model"].items():
        stay, best = v["regret"]["stay"], v["best_policy"]
        text = (f"Under {model} flight (H = {v['epochs']}, {v['runs']} `{st['preset']}` scenario"
                f"{'s' if v['runs'] != 1 else ''}), moving pays {_pct4(stay['mean'])}: what staying at the start "
                f"costs over the certified hindsight optimum J* (mean; max {_pct4(stay['max'])})")
        if best is not None:
            b = v["regret"][best]
            text += f", and the best online policy, {best}, {_pct4(b['mean'])} (max {_pct4(b['max'])})"
        gap = v["bound_gap"]
        text += (f"; every J* is within {_pct4(gap['max'])} of its proven lower bound"
                 + ("" if v["certified"] else " (not all certified to 1e-3)") + ".")
        sentences.append(text)
    lines += [" ".join(sentences), "", "| flight | policy | mean regret | max regret |", "|---|---|---|---|"]
    for model, v in st["by_flight_model"].items():
        for policy, s in v["regret"].items():
            if s.get("n"):
                lines.append(f"| {model} | {policy} | {_pct4(s['mean'])} | {_pct4(s['max'])} |")
    return lines + [""]


def _pct4(v) -> str:
    """A fraction as a percentage with 4 significant digits (regrets span 1e-9 to 1e-1)."""
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.4g} %"


def _fleet_section(fleet: dict) -> list[str]:
    """Each method's cost and offloaded share against the fleet size, and the sentence that reads it."""
    lines = ["## A fleet: the cost of one batch against the number of UAVs (ours, docs/model.md section 12)", ""]
    if not fleet["available"]:
        return lines + [f"Not available: {fleet.get('reason')}", ""]
    ref = fleet["reference"]
    sizes = [str(U) for U in fleet["sizes"] if str(U) in fleet["by_size"]]
    lines += [(f"On {fleet['runs']} scenario{'s' if fleet['runs'] != 1 else ''}, every UAV at its start (the first where the "
               f"single UAV starts). `S / S1`: a method's objective over `{ref}`'s certified objective with one UAV on the "
               "same scenario, median [q25, q75]; offloaded: the median share of tasks not run on their MD."), "",
              "| U | method | S / S1 | offloaded |", "|---|---|---|---|"]
    for U in sizes:
        for m, v in fleet["by_size"][U].items():
            r, s = v["ratio"], v["share"]
            lines.append(f"| {U} | {m.upper()} | {r['median']:.4f} [{r['q25']:.4f}, {r['q75']:.4f}] | {_pct(s['median'])} |")
    largest = fleet["by_size"][sizes[-1]].get(ref) if sizes else None
    if largest:
        lines += ["", (f"With {sizes[-1]} UAVs, `{ref}`'s certified cost is a median {_pct(largest['ratio']['median'])} of the "
                       f"single UAV's (its lower bound {_pct(largest['bound'].get('median'))}), offloading "
                       f"{_pct(largest['share']['median'])} of the tasks; its answer with more UAVs cost more than with the "
                       f"first alone in {fleet['above_single']} runs (allowed only within its certified gap: every extra UAV "
                       "can stay idle).")]
    return lines + [""]


def _fleet_stop_section(fs: dict) -> list[str]:
    """Each fleet mission's L against the fleet size, and the sentence that reads it."""
    lines = ["## Where a fleet should stand: the certified placement against its baselines (ours, docs/model.md "
             "section 13)", ""]
    if not fs["available"]:
        return lines + [f"Not available: {fs.get('reason')}", ""]
    sizes = [str(U) for U in fs["sizes"] if str(U) in fs["by_size"]]
    lines += [(f"On {fs['runs']} `{fs['preset']}` scenario{'s' if fs['runs'] != 1 else ''} (8 MDs, a tenth of the mass), "
               "U = 1 to 4 UAVs: `L / L1` is a mission's cost over the certified placement's with one UAV on the same "
               "scenario, `excess` its cost over the certified placement's with the same U, median [q25, q75]; "
               f"each certified placement stops after at most {fs['iterations']:,} iterations of its search (a cut one "
               "keeps its valid bound)."), "",
              "| U | mission | L / L1 | excess | certified |", "|---|---|---|---|---|"]
    for U in sizes:
        for m, v in fs["by_size"][U].items():
            r, e = v["ratio"], v["excess"]
            certified = f"{v['certified']} / {v['n']}" if "certified" in v else ""
            lines.append(f"| {U} | {m} | {r['median']:.4f} [{r['q25']:.4f}, {r['q75']:.4f}] | {_pct(e['median'])} | "
                         f"{certified} |")
    largest = fs["by_size"][sizes[-1]] if sizes else {}
    if "global" in largest:
        g = largest["global"]
        others = ", ".join(f"{m} {_pct(v['excess']['median'])}" for m, v in largest.items() if m != "global")
        lines += ["", (f"With {sizes[-1]} UAVs the certified placement costs a median {_pct(g['ratio']['median'])} of one "
                       f"UAV's optimum (its bound {_pct(g['bound'].get('median'))}; {g['certified']} of {g['n']} "
                       f"certified within the budget); the baselines cost more by a median {others}.")]
    bad = fs["bound_violations"]
    lines += ["", "- the certified placement's lower bound <= every grid placement's L (global, kmeans, stay; same U): "
              + ("holds in every run" if not bad else f"VIOLATED in {len(bad)} runs: {bad[:5]}"), ""]
    return lines


def _inv(v) -> str:
    if v is None:
        return "not checked (figure not available)"
    return "holds in every run" if not v else f"VIOLATED in {len(v)} cases: {v[:5]}"
