"""Verdict rules and report sections of ``compare.report`` on synthetic summaries.

The rules must not be winnable by the choice of M: a TDO/ACO saving counts only while the
median mission stops strictly inside its path.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from compare import report
from compare.figures import FigureResult, StopNumbers, spread, stop_numbers
from compare.figures import fig_channel_regime as channels
from compare.figures import fig_mass

ROOT = Path(__file__).resolve().parents[1]


def tdo(saving_vs_ca, stop_fraction, endpoint=None) -> dict:
    out = {"tdo_vs_ca": spread(saving_vs_ca), "tdo_stop_fraction": spread(stop_fraction)}
    if endpoint is not None:
        out["tdo_vs_better_endpoint"] = spread(endpoint)
    return out


def aco(vs_ca, vs_ran, stop_fraction) -> dict:
    return {"aco_vs_ca": spread(vs_ca), "aco_vs_ran": spread(vs_ran), "aco_stop_fraction": spread(stop_fraction)}


# --- TDO / ACO: the stop-regime gate -------------------------------------------------------


def test_saving_inflated_by_M_is_not_reproduced():
    """A big saving vs CA from a mission that does not fly: the flight CA makes and TDO skips."""
    verdict, why = report.judge("tdo", tdo([0.6, 0.7, 0.8, 0.9, 0.95], [0.0, 0.0, 0.0, 0.02, 0.3], endpoint=[0, 0, 0, 0.01, 0.02]))
    assert verdict == "not reproduced"
    assert why.startswith("The median mission does not fly") and "would pass" in why


def test_interior_stop_with_saving_above_the_paper_is_reproduced():
    verdict, why = report.judge("tdo", tdo([0.46, 0.5, 0.55, 0.6], [0.2, 0.4, 0.6, 0.8]))
    assert verdict == "reproduced"
    assert "does not fly" not in why and "flies to the end" not in why


def test_interior_stop_with_a_positive_saving_below_the_paper_holds_in_kind_from_half_of_it():
    assert report.verdict("tdo", tdo([0.05, 0.3, 0.4], [0.3, 0.5, 0.7])) == "holds in kind"  # median 30 % >= 22.5 %
    verdict, why = report.judge("tdo", tdo([0.05, 0.1, 0.2], [0.3, 0.5, 0.7]))
    assert verdict == "not reproduced"  # median 10 %: positive, but under half the paper's 45 %
    assert report.verdict("tdo", tdo([-0.01, 0.0, 0.2], [0.3, 0.5, 0.7])) == "not reproduced"
    assert "does not fly" not in why and "TDO's median saving over CA is 10.0 %, below the paper's 45.0 %." in why


def test_flies_to_the_end():
    verdict, why = report.judge("tdo", tdo([0.0, 0.0, 0.01], [1.0, 1.0, 0.9]))
    assert verdict == "not reproduced" and why.startswith("The median mission flies to the end")
    # even a large ACO saving does not count when ACO flies to the end of its (shorter) path
    verdict, why = report.judge("aco", aco([0.3, 0.4], [0.6, 0.7], [1.0, 1.0]))
    assert verdict == "not reproduced" and why.startswith("The median mission flies to the end")


def test_aco_rules():
    assert report.verdict("aco", aco([0.1, 0.3], [0.5, 0.6], [0.3, 0.5])) == "reproduced"
    assert report.verdict("aco", aco([0.1, 0.3], [0.4, 0.5], [0.3, 0.5])) == "holds in kind"
    assert report.verdict("aco", aco([0.1, 0.2], [0.4, 0.5], [0.3, 0.5])) == "holds in kind"
    # a largest saving below half the paper's 25.56 % is not the same claim in kind
    assert report.verdict("aco", aco([0.05, 0.12], [0.4, 0.5], [0.3, 0.5])) == "not reproduced"
    assert report.verdict("aco", aco([-0.1, -0.05, 0.3], [0.4, 0.5], [0.3, 0.5])) == "not reproduced"
    assert report.judge("aco", aco([0.1, 0.3], [0.5, 0.6], [0.0, 0.0, 0.5]))[1].startswith("The median mission does not fly")


def test_the_gate_is_strict_at_both_ends():
    assert report.verdict("tdo", tdo([0.5, 0.6], [0.0, 1e-3, 1e-3])) == "reproduced"
    assert report.verdict("tdo", tdo([0.5, 0.6], [0.0, 0.0, 1e-3])) == "not reproduced"
    assert report.verdict("tdo", tdo([0.5, 0.6], [1.0, 1.0, 1 - 1e-3])) == "not reproduced"
    assert report.verdict("tdo", tdo([0.5, 0.6], [1.0, 1 - 1e-3, 1 - 1e-3])) == "reproduced"


def test_missing_numbers_give_no_data():
    assert report.judge("tdo", {"tdo_vs_ca": spread([0.5])}) == ("no data", "No TDO stop fractions.")
    assert report.verdict("tdo", tdo([], [0.5])) == "no data"
    assert report.verdict("aco", {}) == "no data"


def synthetic_missions(M: float, n_runs: int = 7) -> list[StopNumbers]:
    """Missions on a staircase S(t) (an MD enters range at 60 % of the path) with flight
    cost ``M t``; t* is the first minimiser of ``L(t) = S(t) + M t`` (docs/model.md section 7)."""
    out = []
    for r in range(n_runs):
        T = 100 + 10 * r
        t = np.arange(T + 1)
        S = 40.0 - 3.0 * (t >= int(0.6 * T)) - 0.002 * t
        L = S + M * t
        i = int(np.argmin(L))
        out.append(StopNumbers(L=float(L[i]), t_stop=i, T_end=T, stop_fraction=i / T, L_start=float(L[0]),
                               L_end=float(L[-1])))
    return out


def test_no_M_wins_the_tdo_claim_without_an_interior_stop():
    """Sweep M over five decades: the saving vs CA grows towards 1 as M grows; the verdict
    is "reproduced" only where the median stop is interior, never at the large-M end; the
    saving vs the better endpoint is >= 0 (t* minimises over both endpoints) and never above
    the saving vs CA."""
    seen = []
    for M in np.geomspace(1e-4, 10, 21):
        stops = synthetic_missions(M)
        ours = {"tdo_vs_ca": spread([s.saving_vs_end() for s in stops]),
                "tdo_stop_fraction": spread([s.stop_fraction for s in stops]),
                "tdo_vs_better_endpoint": spread([s.saving_vs_better_endpoint() for s in stops])}
        verdict, why = report.judge("tdo", ours)
        med = ours["tdo_stop_fraction"]["median"]
        assert verdict != "reproduced" or 0 < med < 1
        for s in stops:
            assert -1e-12 <= s.saving_vs_better_endpoint() <= s.saving_vs_end() + 1e-12
        seen.append((ours["tdo_vs_ca"]["median"], verdict, why))
    assert seen[-1][0] > 0.9 and seen[-1][1] == "not reproduced" and seen[-1][2].startswith("The median mission does not fly")
    assert seen[0][1] == "not reproduced" and seen[0][2].startswith("The median mission flies to the end")
    # on this staircase the saving vs CA passes 45 % only once the mission no longer flies
    inflated = [(v, why) for s, v, why in seen if s > 0.45]
    assert inflated and all(v == "not reproduced" and why.startswith("The median mission does not fly") for v, why in inflated)


# --- CA and convergence: one rule at any number of runs -----------------------------------------


def test_ca_rules():
    assert report.verdict("ca", {"ca_vs_ga": spread([0.1, 0.31]), "ca_vs_pso": spread([0.2, 0.30])}) == "reproduced"
    assert report.verdict("ca", {"ca_vs_ga": spread([0.1, 0.31]), "ca_vs_pso": spread([0.2, 0.25])}) == "holds in kind"
    assert report.verdict("ca", {"ca_vs_ga": spread([0.1, 0.2]), "ca_vs_pso": spread([0.02, 0.16])}) == "holds in kind"
    # the full run's numbers (largest savings 13.3 % / 17.2 % against the paper's 30 %): not the claim in kind
    assert report.verdict("ca", {"ca_vs_ga": spread([0.01, 0.133]), "ca_vs_pso": spread([0.02, 0.172])}) == "not reproduced"
    assert report.verdict("ca", {"ca_vs_ga": spread([-0.1, 0.0, 0.2]), "ca_vs_pso": spread([0.02])}) == "not reproduced"
    assert report.verdict("ca", {"ca_vs_ga": spread([]), "ca_vs_pso": spread([0.5])}) == "no data"


def test_ca_reason_is_sentences_with_the_numbers():
    _, why = report.judge("ca", {"ca_vs_ga": spread([0.01, 0.09, 0.093]), "ca_vs_pso": spread([0.2, 0.31])})
    assert why.startswith("CA's largest saving over GA is 9.3 %, below the paper's 30.0 %; its median saving is 9.0 % (better in the typical run).")
    assert "CA's largest saving over PSO is 31.0 %, reaching the paper's 30.0 %." in why
    assert ">=" not in why and ": no" not in why


def test_convergence_rule():
    it = lambda v: {"iterations": spread(v)}  # noqa: E731
    assert report.verdict("convergence", {"pso": it([24, 25, 26]), "ga": it([34, 35, 36])}) == "reproduced"
    assert report.verdict("convergence", {"pso": it([35, 36]), "ga": it([34, 35, 36])}) == "not reproduced"
    assert report.verdict("convergence", {"pso": it([]), "ga": it([34])}) == "no data"
    # faster but the counts far from the paper's (the quick run's 47 vs 52): in kind, not reproduced
    assert report.verdict("convergence", {"pso": it([47]), "ga": it([52])}) == "holds in kind"
    assert report.verdict("convergence", {"pso": it([29]), "ga": it([42])}) == "reproduced"  # both within 20 %
    assert report.judge("convergence", {"pso": it([31]), "ga": it([42])}) == ("holds in kind", (
        "PSO stops after a median 31 iterations and GA after 42 (the paper: about 25 and 35). PSO is faster, as in the "
        "paper, but PSO's count is more than 20 % off the paper's."))


@pytest.mark.parametrize("copies", [1, 5])
def test_the_rule_does_not_depend_on_the_number_of_runs(copies):
    """The same per-run values repeated (a quick and a full run of the same distribution)
    get the same verdict for every claim."""
    it = lambda v: {"iterations": spread(v * copies)}  # noqa: E731
    assert report.verdict("convergence", {"pso": it([40, 47, 50]), "ga": it([50, 52, 60])}) == "holds in kind"
    assert report.verdict("ca", {"ca_vs_ga": spread([0.01, 0.19] * copies), "ca_vs_pso": spread([0.02, 0.2] * copies)}) == "holds in kind"
    assert report.verdict("ca", {"ca_vs_ga": spread([0.01, 0.09] * copies), "ca_vs_pso": spread([0.02, 0.1] * copies)}) == "not reproduced"
    assert report.verdict("tdo", tdo([0.02, 0.25, 0.3] * copies, [0.3, 0.5, 0.6] * copies)) == "holds in kind"
    assert report.verdict("tdo", tdo([0.02, 0.05, 0.1] * copies, [0.3, 0.5, 0.6] * copies)) == "not reproduced"


# --- the stop accessor ---------------------------------------------------------------------------


def test_stop_numbers_reads_the_flat_mission_row():
    """A mission row of the one entry point (``MissionResult.to_json``): the stop numbers are
    the row's own; TDO's L is <= both endpoints (t* minimises L over every slot, both ends
    included), so both savings are >= 0; without TDO the stop is the path's end."""
    from formulations.core.scenario import generate, preset_params
    from formulations.mission.request import MissionSpec
    from tests.support import fly

    scen = generate(preset_params("small", {"L": 8.0}), 3, preset="small")
    for tdo_on in (True, False):
        spec = MissionSpec(planner="straight", assign="ca", stop="search" if tdo_on else "end")
        row = fly(scen, spec, seed=5).to_json()
        s = stop_numbers(row)
        assert (s.L, s.t_stop, s.T_end, s.L_start, s.L_end) == (row["L"], row["t_stop"], row["T_end"], row["L_start"], row["L_end"])
        assert s.stop_fraction == pytest.approx(s.t_stop / s.T_end)
        if tdo_on:
            assert s.L <= min(s.L_start, s.L_end) and s.saving_vs_better_endpoint() >= 0 and s.saving_vs_end() >= 0
        else:
            assert (s.t_stop, s.stop_fraction, s.L) == (s.T_end, 1.0, s.L_end) and s.saving_vs_end() == 0
    flat = {"L": 8.0, "t_stop": 30, "T_end": 120, "stop_fraction": 0.25, "L_start": 10.0, "L_end": 12.0, "stop_kind": "search"}
    s = stop_numbers(flat)
    assert s.saving_vs_end() == pytest.approx(1 / 3) and s.saving_vs_better_endpoint() == pytest.approx(0.2)


# --- the regime tables --------------------------------------------------------------------------


def stop(L, t, T, L0, LT):
    return StopNumbers(L=L, t_stop=t, T_end=T, stop_fraction=t / T, L_start=L0, L_end=LT)


def test_mass_tables_and_rotary_equivalent():
    values = {"M x 1": {0: {"tdo": stop(9, 50, 100, 10, 12), "aco": stop(8, 40, 80, 10, 11), "S_start": 10.0, "S_end": 9.0}},
              "rotary": {0: {"tdo": stop(10, 0, 100, 10, 600), "aco": stop(10, 0, 80, 10, 500)}}}
    table = fig_mass.summarise(values)
    assert table["M x 1"]["tdo_vs_ca"]["median"] == pytest.approx(0.25)
    assert table["M x 1"]["aco_vs_ca"]["median"] == pytest.approx(1 - 8 / 12)
    assert table["M x 1"]["tdo_vs_better_endpoint"]["median"] == pytest.approx(0.1)
    assert table["M x 1"]["G_over_S"]["median"] == pytest.approx(0.1)
    assert table["rotary"]["tdo_stop_fraction"]["median"] == 0.0 and "G_over_S" not in table["rotary"]


def test_rotary_equivalent_mass_flies_like_the_rotary_uav():
    """At ``M x factor`` the paper's flight costs per slot what the rotary one does, at any
    slot length (both are proportional to L, so the factor is not)."""
    from dataclasses import replace

    from compare.figures import PROFILES, Context
    from formulations.core import flight

    factors = []
    for L in (None, 8.0):
        ctx = Context(profile=replace(PROFILES["tiny"], mission_L=L))
        rot = fig_mass.rotary_equivalent(ctx)
        rotary = fig_mass.variant_spec(ctx, 0, "rotary").build().params
        paper = fig_mass.variant_spec(ctx, 0, "M x 1").build().params
        equivalent = replace(paper, M=paper.M * rot["factor"])
        assert rot["available"] and flight.slot_energy(equivalent) == pytest.approx(rot["E_u_J"])
        assert rot["E_u_J"] == pytest.approx(flight.propulsion_power(rotary, rotary.v_max) * rotary.L)
        factors.append(rot["factor"])
    assert factors[0] == pytest.approx(factors[1]) and factors[0] > 1


def batch(n_c, sum_c, exact, ca, pso, ga):
    return channels.with_savings({"run": 0, "N_c": n_c, "R_comm": 3000, "sum_C": sum_c,
                                  "exact": exact, "ca": ca, "pso": pso, "ga": ga})


def test_channel_regime_binding_and_comparison():
    assert batch(5, 5 * (1 - 1e-7), 60, 66, 62, 61)["binds"]
    assert not batch(5, 5 * (1 - 1e-5), 60, 66, 62, 61)["binds"]
    worse = [batch(5, 5.0, 60, 63, 61, 62), batch(10, 10.0, 50, 52, 51, 53), batch(40, 22.5, 57, 57.5, 60, 61)]
    pooled = channels.cell(worse)
    assert (pooled["n"], pooled["n_binding"]) == (3, 2) and pooled["binding_share"] == pytest.approx(2 / 3)
    assert pooled["ca_vs_pso_binding"]["mean"] < 0 < pooled["ca_vs_pso"]["max"]
    cmp = channels.comparison(pooled)
    assert not cmp["ca_better_than_pso_where_binding"] and not cmp["paper_30pct_reachable"]
    assert cmp["exact_vs_pso_max"] == pytest.approx(1 - 57 / 60)
    better = channels.comparison(channels.cell([batch(5, 5.0, 60, 61, 62, 62)]))
    assert better["ca_better_than_pso_where_binding"] and not better["paper_30pct_reachable"]
    assert not channels.comparison(channels.cell([batch(40, 20.0, 60, 61, 62, 62)]))["available"]
    far = channels.comparison(channels.cell([batch(5, 5.0, 40, 62, 61, 62)]))
    assert far["paper_30pct_reachable"] and far["exact_vs_pso_max"] == pytest.approx(1 - 40 / 61)


def test_the_report_quotes_no_number_it_did_not_measure():
    """report.md had an unsourced "Independent measurement (B = 1 MHz)" with its own
    numbers, undefined "within xi of final" and "OURS": every number of the channel sentence
    is ours, xi and every mission name are defined."""
    summary = json.loads((ROOT / "docs" / "fullrun" / "summary.json").read_text())
    md = report.markdown(summary)
    assert "ndependent" not in md and "B = 1 MHz" not in md
    cmp = summary["channels"]["comparison"]
    sentence = md.split("The paper's 'up to 30 %' of CA over PSO:")[1].split("\n")[0]
    numbers = [float(x) for x in re.findall(r"-?\d+\.\d+(?= %)", sentence)]
    assert numbers == pytest.approx([100 * cmp["ca_vs_pso_binding_mean"], 100 * cmp["exact_vs_pso_max"]], abs=0.05)
    assert "xi is PSO's and GA's termination tolerance (`termination.xi`" in md
    assert "OURS = planner exact, assignment best, stop by the stop search" in md
    assert md == (ROOT / "docs" / "fullrun" / "report.md").read_text()  # the committed report is this code's


# --- summary.json and report.md from synthetic figure results ----------------------------------------


def test_summary_and_markdown_from_synthetic_figures():
    inflated = {**tdo([0.6, 0.7, 0.8], [0.0, 0.0, 0.1], endpoint=[0.0, 0.0, 0.01]), "tdo_vs_pso": spread([0.6])}
    values = {"M x 1": {0: {"tdo": stop(9, 50, 100, 10, 12), "aco": stop(8, 40, 80, 10, 11), "S_start": 10.0, "S_end": 9.0}}}
    mass = {"M_preset": 0.002, "factors": [1.0], "M": {"M x 1": 0.002}, "by_variant": fig_mass.summarise(values),
            "rotary": {"available": False}, "layout": {"uniform": fig_mass.summarise(values)["M x 1"], "clustered": {}},
            "rejected": {"md_layout='clustered'": "--set: unknown parameter 'md_layout'"}, "runs": 1, "mission_L": 5.0}
    bs = [batch(5, 5.0, 60, 63, 61, 62)]
    ch = {"runs": 1, "bind_tol": 1e-6, "grid": {"5/3000": {"N_c": 5, "R_comm": 3000, **channels.cell(bs)}},
          "pooled": channels.cell(bs), "comparison": channels.comparison(channels.cell(bs))}
    results = {"fig8": FigureResult(name="fig8", title="Fig. 8", claims={"tdo": inflated, "aco": aco([0.3], [0.6], [0.4])}),
               "mass": FigureResult(name="mass", title="mass", tables={"mass": mass}),
               "channels": FigureResult(name="channels", title="channels", tables={"channels": ch})}
    profile = SimpleNamespace(name="synthetic", runs=3, preset="paper", sensitivity_runs=1, channel_runs=1)
    stats = SimpleNamespace(total=0, resumed=0, done=0, failed=0, first_failure=None)
    summary = report.build_summary(results, profile=profile, stats=stats, wall_time_s=0.0, db="x", compute_time_s=0.0)
    claims = {c["id"]: c for c in summary["claims"]}
    assert claims["tdo"]["verdict"] == "not reproduced" and claims["tdo"]["why"].startswith("The median mission does not fly")
    assert claims["aco"]["verdict"] == "reproduced"
    assert not claims["ca"]["available"] and not claims["convergence"]["available"]
    assert summary["mass"]["available"] and summary["channels"]["available"] and not summary["channels"]["comparison"]["paper_30pct_reachable"]
    md = report.markdown(summary)
    assert "mission does not fly" in md and "issue" not in md and "md_layout='clustered'" in md and "out of reach of any allocation" in md
    empty = report.build_summary({}, profile=profile, stats=stats, wall_time_s=0.0, db="x", compute_time_s=0.0)
    assert empty["mass"] == {"available": False, "reason": "not run"} and "Not available: not run" in report.markdown(empty)
