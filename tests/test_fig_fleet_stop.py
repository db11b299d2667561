"""The fleet placement figure of the reproduction: its ratios to the certified placement with
one UAV and with the same fleet, its invariant (the placement's bound below every grid
placement) and the report's section, on synthetic rows (the tiny profile's end-to-end run
is test_reproduce's)."""

from __future__ import annotations

import pytest

from compare import report, sweep
from compare.figures import PROFILES, FigureResult
from compare.figures import fig_fleet_stop as fig


def answer(L, lb=None, status="feasible") -> dict:
    return {"L": L, "LB": lb, "status": status}


def values() -> dict:
    """Two scenarios, U = 1 and 2: the certified placement and two baselines, its bound below them."""
    return {(0, 1): {"global": answer(10.0, 9.99, "optimal"), "kmeans": answer(10.5), "tdo": answer(9.8)},
            (0, 2): {"global": answer(8.0, 7.99, "optimal"), "kmeans": answer(8.8), "stay": answer(9.0)},
            (1, 1): {"global": answer(20.0, 19.9, "optimal"), "stay": answer(21.0)},
            (1, 2): {"global": answer(16.0, 15.0, "time_limit"), "stay": answer(20.0)}}


def test_every_ratio_is_over_the_certified_placement_of_the_same_scenario():
    table = fig.relative(values())
    ratio = {(r, U, m): (over_single, over_same, lb) for r, U, m, L, _, _, over_single, over_same, lb in table}
    assert ratio[(0, 2, "global")] == (8.0 / 10.0, 1.0, 7.99 / 10.0)
    assert ratio[(0, 2, "kmeans")] == (8.8 / 10.0, 8.8 / 8.0, None)
    assert ratio[(1, 2, "stay")] == (20.0 / 20.0, 20.0 / 16.0, None)
    assert len(table) == 10


def test_a_scenario_without_a_certified_placement_is_left_out():
    no_single = values() | {(1, 1): {"stay": answer(21.0)}}
    assert {row[0] for row in fig.relative(no_single)} == {0}
    no_fleet = values() | {(1, 2): {"stay": answer(20.0)}}
    assert {(row[0], row[1]) for row in fig.relative(no_fleet)} == {(0, 1), (0, 2), (1, 1)}


def test_a_bound_above_a_grid_placement_is_a_violation_and_tdo_may_be_below():
    assert fig.bound_violations(values()) == []  # tdo's 9.8 lies below the single UAV's bound 9.99
    above = values() | {(0, 2): {"global": answer(8.0, 8.9, "optimal"), "kmeans": answer(8.8), "stay": answer(9.0)}}
    assert fig.bound_violations(above) == [(0, 2, "global"), (0, 2, "kmeans")]


def test_the_summary_counts_the_certified_placements():
    by_size = fig.summarise(fig.relative(values()))
    assert by_size["2"]["global"]["certified"] == 1 and by_size["2"]["global"]["n"] == 2
    assert by_size["2"]["stay"]["excess"]["median"] == pytest.approx((9.0 / 8.0 - 1 + 20.0 / 16.0 - 1) / 2)
    assert "certified" not in by_size["2"]["kmeans"]


def summary_of(vals) -> dict:
    result = FigureResult(name=fig.NAME, title=fig.TITLE, files=["fig_fleet_stop.png", "fig_fleet_stop.csv"], tables={
        "fleet_stop": {"runs": 2, "sizes": [1, 2], "preset": fig.PRESET, "iterations": 100_000,
                       "by_size": fig.summarise(fig.relative(vals)), "bound_violations": fig.bound_violations(vals)}})
    stats = sweep.SweepStats(total=1, resumed=0, done=1, failed=0, wall_time_s=1.0)
    return report.build_summary({fig.NAME: result}, profile=PROFILES["quick"], stats=stats, wall_time_s=1.0, db="x",
                                compute_time_s=1.0)


def section_of(md: str) -> str:
    return md.split("## Where a fleet should stand")[1].split("\n## ")[0]


def test_report_section_reads_the_largest_fleet():
    section = section_of(report.markdown(summary_of(values())))
    assert "| 2 | stay | 0.9500 [0.9250, 0.9750] | 18.8 % |  |" in section  # medians of 0.9, 1.0 and of 12.5 %, 25 %
    assert "| 2 | global | 0.8000 [0.8000, 0.8000] | 0.0 % | 1 / 2 |" in section
    assert ("With 2 UAVs the certified placement costs a median 80.0 % of one UAV's optimum (its bound 77.5 %; "
            "1 of 2 certified within the budget)") in section
    assert "kmeans 10.0 %, stay 18.8 %" in section
    assert section.rstrip().endswith("holds in every run")


def test_report_names_a_violated_bound():
    above = values() | {(0, 2): {"global": answer(8.0, 8.9, "optimal"), "kmeans": answer(8.8), "stay": answer(9.0)}}
    assert "VIOLATED in 2 runs" in section_of(report.markdown(summary_of(above)))


def test_report_section_says_why_it_is_missing():
    stats = sweep.SweepStats(total=0, resumed=0, done=0, failed=0, wall_time_s=0.0)
    summary = report.build_summary({}, profile=PROFILES["quick"], stats=stats, wall_time_s=0.0, db="x", compute_time_s=0.0)
    assert summary["fleet_stop"] == {"available": False, "reason": "not run"}
    assert "Not available: not run" in section_of(report.markdown(summary))
