"""Ours: the mission's regime. Where TDO and ACO stop, and what they save, against M.

The stop and both savings depend on the flight energy per slot ``E_u`` (docs/model.md
section 7), i.e. on the effective mass M the paper does not give. On the first
``profile.sensitivity_runs`` scenarios, TDO (CA, straight path) and ACO (CA, ACO path)
missions run in these variants:

- ``M x f`` for f in ``M_FACTORS``: M times f, f = 1 being the preset's (calibrated) M;
- ``rotary``: ``flight_model = rotary`` (the rotary-wing propulsion power of section 7);
- ``clustered``: ``md_layout = clustered`` (section 1's hotspot case), with ``uniform``
  (= ``M x 1``) next to it;
- ``blocked``: ``link_model = blocked``.

Per variant: the median stop fraction ``t*/T_end``, the saving vs CA (TDO's or ACO's L
against CA's mission, which flies the straight path to its end; the paper's comparison)
and the saving vs the better endpoint ``min(L(0), L(T_end))`` of the mission's own path
(``compare.figures.StopNumbers``). For ``uniform`` and ``clustered``, also
``G / S* = (S*(q0) - S*(q_end)) / S*(q0)`` with the ``exact`` method at the start and at
the target (what flying to the end can gain). The rotary-equivalent mass is
``M x E_u(rotary) / E_u(M)`` (``formulations.core.flight.slot_energy`` of the two
variants' parameters): it is also the number of batches per flight at which the preset's
M describes a rotary UAV (section 7's "batches per flight").

Every stop comes from the exact search (``formulations.mission.tdo``), once per variant
(M and the rest as scenario overrides, on the profile's ``mission_L`` slots); the ``M x 1``
runs are Fig. 8's TDO and ACO runs (same keys). A variant whose scenario parameter the
model does not accept is left out and named (``Plan.rejected``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from compare.figures import (
    M_FACTORS,
    FigureResult,
    Plan,
    not_available,
    reduction,
    save,
    spread,
    stop_numbers,
    write_csv,
)
from compare.figures.fig8_reduction import MISSIONS, mission_where
from formulations.core import flight
from formulations.core.errors import InputError
from formulations.core.result import ANSWER_STATUSES

NAME = "mass"
TITLE = "Stop fraction and savings of TDO and ACO against the UAV mass M"
STOPPED = ("tdo", "aco")
#: Variant name -> (scenario overrides, M factor).
VARIANTS = {**{f"M x {f:g}": ({}, f) for f in M_FACTORS},
            "rotary": ({"flight_model": "rotary"}, 1.0),
            "clustered": ({"md_layout": "clustered"}, 1.0),
            "blocked": ({"link_model": "blocked"}, 1.0)}
CALIBRATED = "M x 1"
LAYOUTS = {"uniform": CALIBRATED, "clustered": "clustered"}


def preset_M(ctx) -> float:
    from formulations.core.scenario import preset_params

    return preset_params(ctx.profile.preset).M


def variant_spec(ctx, r: int, name: str):
    """The mission scenario of variant ``name`` on scenario r: its overrides and ``M = preset
    M x factor`` (at factor 1 the scenario file, hence the run keys, are Fig. 8's)."""
    overrides, f = VARIANTS[name]
    return ctx.mission_spec(r, **overrides, M=preset_M(ctx) * f)


def runs(ctx) -> Plan:
    from formulations.core.scenario import target_md

    plan = Plan(ctx)
    for r in range(min(ctx.profile.sensitivity_runs, ctx.profile.runs)):
        for name in VARIANTS:
            spec = variant_spec(ctx, r, name)
            for mission in STOPPED:
                plan.add({"run": r, "variant": name, "mission": mission}, "mission", MISSIONS[mission][0], spec,
                         where=mission_where(mission))
        for name in LAYOUTS.values():
            spec = ctx.spec(r, **VARIANTS[name][0])
            try:
                scen = spec.build()
            except InputError:
                continue  # the variant's missions are already in plan.rejected
            for end, q in (("start", scen.uav_start), ("end", scen.mds[target_md(scen)])):
                plan.add({"run": r, "variant": name, "G": end}, "solve", "exact", spec, where={"at": np.asarray(q).tolist()})
    return plan


def collect(plan: Plan, rows: dict) -> dict:
    """``variant -> run -> {"tdo", "aco": StopNumbers, "S_start", "S_end": exact S*}``."""
    out: dict = {}
    for tags, run in plan.items:
        if run.key not in rows:
            continue
        o = rows[run.key]["outputs"]
        v = out.setdefault(tags["variant"], {}).setdefault(tags["run"], {})
        if "G" in tags:
            if o.get("objective") is not None and o.get("status") in ANSWER_STATUSES:
                v[f"S_{tags['G']}"] = o["objective"]
        else:
            v[tags["mission"]] = stop_numbers(o)
    return out


def per_run(v: dict) -> dict:
    """One run's numbers: stop fractions, savings vs CA and vs the better endpoint, G / S*."""
    out = {}
    ca = v["tdo"].L_end if "tdo" in v else None
    for m in STOPPED:
        if m in v:
            out[f"{m}_stop_fraction"] = v[m].stop_fraction
            out[f"{m}_vs_ca"] = None if ca is None else reduction(ca, v[m].L)
            out[f"{m}_vs_better_endpoint"] = v[m].saving_vs_better_endpoint()
    if "S_start" in v and "S_end" in v:
        out["G_over_S"] = reduction(v["S_start"], v["S_end"])
    return out


def summarise(values: dict) -> dict:
    """``variant -> quantity -> spread`` over runs."""
    table = {}
    for name, by_run in values.items():
        numbers = [per_run(v) for v in by_run.values()]
        keys = sorted({k for n in numbers for k in n})
        table[name] = {k: spread([n.get(k) for n in numbers]) for k in keys}
    return table


def rotary_equivalent(ctx) -> dict:
    """``E_u(rotary) / E_u(M)`` (``flight.slot_energy`` of the ``rotary`` and the ``M x 1``
    scenarios' parameters; the same for every scenario r) and the rotary ``E_u`` in J per
    slot of the missions; not available if the model rejects the ``rotary`` variant."""
    try:
        rotary = variant_spec(ctx, 0, "rotary").build().params
    except InputError:
        return {"available": False}
    paper = variant_spec(ctx, 0, CALIBRATED).build().params
    return {"available": True, "factor": flight.slot_energy(rotary) / flight.slot_energy(paper),
            "E_u_J": flight.slot_energy(rotary), "slot_s": rotary.L}


def draw(ctx, plan: Plan, rows: dict, out: Path) -> FigureResult:
    if plan.missing:
        return not_available(NAME, TITLE, plan.missing)
    M0 = preset_M(ctx)
    values = collect(plan, rows)
    table = summarise(values)
    rotary = rotary_equivalent(ctx)
    M_of = {name: M0 * f for name, (ov, f) in VARIANTS.items()}
    M_of.pop("rotary")
    if rotary["available"]:
        M_of["rotary"] = M0 * rotary["factor"]  # the M at which the paper's flight costs what the rotary one does
    csv_rows = []
    for name, by_run in values.items():
        for r, v in sorted(by_run.items()):
            nums = per_run(v)
            for m in STOPPED:
                if m in v:
                    s = v[m]
                    csv_rows.append((name, r, M_of.get(name), m, s.t_stop, s.T_end, s.stop_fraction, s.L, s.L_start, s.L_end,
                                     nums[f"{m}_vs_ca"], nums[f"{m}_vs_better_endpoint"], nums.get("G_over_S")))
    csv_name = write_csv(out / "fig_mass.csv", ("variant", "run", "M", "mission", "t_stop", "T_end", "stop_fraction", "L",
                                                "L_start", "L_end", "saving_vs_ca", "saving_vs_better_endpoint", "G_over_S"), csv_rows)
    png = _plot(table, M_of, M0, rotary, out, ctx.image_format)
    notes = [f"variant not run: {k}: {why}" for k, why in sorted(plan.rejected.items())]
    if not rotary["available"]:
        notes.append("rotary-equivalent M not available (no rotary missions)")
    layout = {label: table.get(name, {}) for label, name in LAYOUTS.items()}
    mass = {"M_preset": M0, "factors": list(M_FACTORS), "M": {k: M_of[k] for k in M_of}, "by_variant": table,
            "rotary": rotary, "layout": layout, "rejected": dict(plan.rejected),
            "runs": min(ctx.profile.sensitivity_runs, ctx.profile.runs), "mission_L": ctx.profile.mission_L}
    return FigureResult(name=NAME, title=TITLE, files=[png, csv_name], notes=notes, tables={"mass": mass})


def _median(table: dict, name: str, key: str) -> float:
    s = table.get(name, {}).get(key, {})
    return s["median"] if s.get("n") else np.nan


def _plot(table: dict, M_of: dict, M0: float, rotary: dict, out: Path, image_format: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    swept = [n for n in VARIANTS if not VARIANTS[n][0] and n in table]
    x = [M_of[n] for n in swept]
    series = ((axes[0], "tdo_stop_fraction", "TDO", "tab:blue", "-"), (axes[0], "aco_stop_fraction", "ACO", "tab:red", "-"),
              (axes[1], "tdo_vs_ca", "TDO vs CA", "tab:blue", "-"), (axes[1], "tdo_vs_better_endpoint", "TDO vs better endpoint", "tab:blue", "--"),
              (axes[1], "aco_vs_ca", "ACO vs CA", "tab:red", "-"), (axes[1], "aco_vs_better_endpoint", "ACO vs better endpoint", "tab:red", "--"))
    for ax, key, label, colour, ls in series:
        ax.plot(x, [_median(table, n, key) for n in swept], marker="o", color=colour, ls=ls, label=label)
        if "rotary" in M_of and "rotary" in table:
            # TDO's star larger and under ACO's: at the rotary M both often sit on the same point
            ax.scatter([M_of["rotary"]], [_median(table, "rotary", key)], marker="*", s=260 if label.startswith("TDO") else 90,
                       color=colour, zorder=3 if label.startswith("TDO") else 4)
    for ax in axes:
        ax.set_xscale("log")
        ax.axvline(M0, color="k", ls=":", label=f"calibrated M = {M0:.3g} kg")
        if "rotary" in M_of:
            ax.axvline(M_of["rotary"], color="tab:purple", ls="-.", label=f"rotary-equivalent M = {M_of['rotary']:.3g} kg (stars)")
        ax.set_xlabel("effective UAV mass M (kg)")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("median stop fraction t*/T_end")
    axes[0].set_ylim(-0.05, 1.05)
    axes[1].set_ylabel("median saving (1 - L / L_ref)")
    fig.suptitle(TITLE)
    return save(fig, out / "fig_mass.png", image_format)


if __name__ == "__main__":
    from compare.figures.script import main

    raise SystemExit(main(NAME))
