"""The global stop in the reproduction: the sweep's ``global`` mission, ``fig_global``'s
differences to L_glob and the report's section (synthetic summaries and the tiny profile)."""

from __future__ import annotations

import csv
import math
from dataclasses import replace

import numpy as np
import pytest

from compare import report
from compare.figures import reproduce as rep
from compare import sweep
from compare.figures import PROFILES, Context, FigureResult
from compare.figures import fig_global
from formulations.mission import global_stop as gs


def missions(L_glob, lb, **L) -> dict:
    """One scenario's rows: the global stop and the missions' L (``ca`` rides on ``tdo``'s L_end)."""
    out = {"global": {"L": L_glob, "lower_bound": lb, "n_candidates": 100, "n_assignment_solves": 3}}
    if "tdo" in L:
        out["tdo"] = {"L": L["tdo"], "L_end": L["ca"], "crosses_obstacles": L.get("crosses", False)}
    for m in ("aco", "ours"):
        if m in L:
            out[m] = {"L": L[m], "crosses_obstacles": False}
    return out


def test_differences_take_ca_from_the_tdo_rows_end_and_skip_runs_without_a_global_stop():
    rows = fig_global.differences({("uniform", 0): missions(10.0, 9.99, ca=12.0, tdo=11.0, aco=10.5, ours=10.0),
                                   ("uniform", 1): {"tdo": {"L": 1.0, "L_end": 2.0}}})
    assert len(rows) == 1
    r = rows[0]
    assert (r["ca"], r["tdo"], r["aco"], r["ours"]) == pytest.approx((2.0, 1.0, 0.5, 0.0))
    assert r["ca_rel"] == pytest.approx(0.2) and r["tdo_rel"] == pytest.approx(0.1)


def test_summarize_counts_shortfalls_and_those_through_obstacles():
    table = {("uniform", 0): missions(10.0, 9.9, ca=11.0, tdo=9.0, crosses=True),
             ("uniform", 1): missions(10.0, 9.9, ca=11.0, tdo=9.8, crosses=False),
             ("uniform", 2): missions(10.0, 9.9, ca=11.0, tdo=10.0 + 1e-12),
             ("clustered", 0): missions(5.0, 4.9, ca=6.0, tdo=5.5)}
    out = fig_global.summarize(fig_global.differences(table), methods=("ca", "tdo"))
    u = out["uniform"]["tdo"]
    assert (u["n"], u["n_below"], u["n_below_crossing"]) == (3, 2, 1)
    assert u["max_below_rel"] == pytest.approx(-0.1)
    assert out["uniform"]["ca"]["n_below"] == 0 and out["uniform"]["ca"]["max_below_rel"] == 0.0
    assert out["clustered"]["tdo"]["n_below"] == 0 and out["clustered"]["tdo"]["rel"]["median"] == pytest.approx(0.1)


def test_lower_bound_above_L_glob_is_flagged():
    rows = fig_global.differences({("uniform", 0): missions(10.0, 10.5, ca=11.0, tdo=10.0),
                                   ("uniform", 1): missions(10.0, 9.0, ca=11.0, tdo=10.0)})
    assert fig_global.lb_above_L(rows) == [("uniform", 0)]


def synthetic_summary(table_missions) -> dict:
    rows = fig_global.differences(table_missions)
    fig = FigureResult(name="global", title=fig_global.TITLE, files=["fig_global.png"], tables={"global": {
        "runs": 2, "mission_L": 5.0, "by_layout": fig_global.summarize(rows), "lb_above_L": fig_global.lb_above_L(rows),
        "solved_share": {"n": 0}}})
    stats = sweep.SweepStats(total=1, resumed=0, done=1, failed=0, wall_time_s=1.0)
    return report.build_summary({"global": fig}, profile=PROFILES["quick"], stats=stats, wall_time_s=1.0, db="x", compute_time_s=1.0)


def test_report_section_gives_every_mission_and_the_shortfalls():
    summary = synthetic_summary({("uniform", 0): missions(10.0, 9.9, ca=12.0, tdo=9.5, aco=10.2, ours=10.0, crosses=True),
                                 ("uniform", 1): missions(20.0, 19.9, ca=22.0, tdo=21.0, aco=20.4, ours=20.0),
                                 ("clustered", 0): missions(8.0, 7.9, ca=9.0, tdo=8.4, aco=8.1, ours=8.0)})
    assert summary["global"]["available"]
    md = report.markdown(summary)
    section = md.split("## Every mission against the global stop")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| uniform |") or line.startswith("| clustered |")]
    assert len(rows) == 8
    tdo_uniform = next(line for line in rows if line.startswith("| uniform | TDO |"))
    # TDO below L_glob in 1 of 2 uniform runs, by 5 %, through an obstacle
    assert "| 1 of 2 | -5.0 % | 1 |" in tdo_uniform
    assert "holds in every run" in section


def test_report_section_says_why_it_is_missing():
    stats = sweep.SweepStats(total=0, resumed=0, done=0, failed=0, wall_time_s=0.0)
    summary = report.build_summary({}, profile=PROFILES["quick"], stats=stats, wall_time_s=0.0, db="x", compute_time_s=0.0)
    assert summary["global"] == {"available": False, "reason": "not run"}
    assert "Every mission against the global stop" in report.markdown(summary)


def test_a_global_mission_run_is_the_global_stop_with_the_runs_seed():
    ctx = Context(profile=PROFILES["tiny"])
    spec = ctx.mission_spec(0, N_o_min=6, N_o_max=6, G=5, S=1000.0)
    run = sweep.make_run("mission", "ran", spec, root=ctx.root, where={"stop": "global"})
    tdo_run = sweep.make_run("mission", "ran", spec, root=ctx.root, where={"stop": "search"})
    assert run.key != tdo_run.key and set(run.settings) == {"assign", "global"}
    out = sweep.execute(run)
    assert out.error is None, out.error
    scen = spec.build()
    L, index, _ = gs.brute_force(scen, assign="ran", seed=sweep.run_seed(run.root, run.key))
    assert out.outputs["L"] == L and out.outputs["method"] == "ran+global" and out.outputs["stop_kind"] == "global"
    cell = out.outputs["stop_cell"]
    assert (-1 if cell is None else cell[0] * scen.grid.height + cell[1]) == index


#: The tiny profile on 80 m slots: its straight-path CA missions then take seconds, not minutes.
TINY = replace(PROFILES["tiny"], mission_L=8.0)


@pytest.fixture(scope="module")
def tiny_global(tmp_path_factory):
    from compare import figures

    out = tmp_path_factory.mktemp("global")
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(figures.PROFILES, "tiny", TINY)
        return out, rep.reproduce(out, profile="tiny", only=["global"], progress=False)


def test_tiny_reproduction_draws_the_field_and_every_lattice_value_is_above_the_certified_bound(tiny_global):
    out, summary = tiny_global
    assert summary["figures"]["global"]["status"] == "ok"
    assert set(summary["figures"]["global"]["files"]) == {"fig_global.png", "fig_global_field.csv", "fig_global_differences.csv"}
    g = summary["global"]
    assert g["available"] and g["lb_above_L"] == [] and set(g["by_layout"]) == {"uniform", "clustered"}
    with open(out / "fig_global_differences.csv") as fh:
        diffs = list(csv.DictReader(fh))
    uniform0 = next(r for r in diffs if r["layout"] == "uniform" and r["run"] == "0")
    with open(out / "fig_global_field.csv") as fh:
        field = list(csv.DictReader(fh))
    lattice = [r for r in field if r["source"] == "lattice"]
    assert len(lattice) >= 4
    lb = float(uniform0["lower_bound"])
    # every lattice L = S_best(q) + eps T(q) E_u >= S*(q) + eps T(q) E_u >= the certified bound on L_glob
    assert all(float(r["L"]) >= lb for r in lattice)
    # and its T is the flight field's (one independent Dijkstra per cell: octile_path's length)
    from compare.figures.fig_mass import variant_spec

    scen = variant_spec(Context(profile=TINY), 0, "M x 1").build()
    field_ = gs.flight_field(scen)
    for r in lattice:
        cell = (int(r["x"]), int(r["y"]))
        path = scen.grid.centre(np.asarray(gs.octile_path(scen.grid, field_.start_cell, cell)))
        length = math.hypot(*(scen.uav_start - scen.grid.centre(np.array(field_.start_cell)))) + float(
            np.hypot(*np.diff(path, axis=0).T).sum())
        assert int(r["T"]) == int(gs.slots_for_length(length, scen.params.v_max, scen.params.L))
