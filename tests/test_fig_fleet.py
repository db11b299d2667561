"""The fleet-size figure of the reproduction: its ratios to the single UAV's answer, its
invariant (a fleet's bound below every answer with the first UAV alone) and the report's
section, on synthetic rows (the tiny profile's end-to-end run is test_reproduce's)."""

from __future__ import annotations

from compare import report, sweep
from compare.figures import PROFILES, FigureResult
from compare.figures import fig_fleet


def answer(S, lb=None, sites=("MD", "UAV")) -> dict:
    return {"S": S, "LB": lb, "share": fig_fleet.offloaded_share({"site": list(sites)})}


def values() -> dict:
    """Two scenarios, U = 1 and 2: best and PSO, best's bound below everything."""
    return {(0, 1): {"best": answer(10.0, 9.99), "pso": answer(11.0)},
           (0, 2): {"best": answer(8.0, 7.99, ("UAV", "DC")), "pso": answer(9.0)},
           (1, 1): {"best": answer(20.0, 19.9), "pso": answer(20.0)},
           (1, 2): {"best": answer(20.0, 19.9), "pso": answer(25.0)}}


def test_offloaded_share_counts_the_tasks_not_on_their_md():
    assert fig_fleet.offloaded_share({"site": ["MD", "UAV", "DC", "MD"]}) == 0.5
    assert fig_fleet.offloaded_share({"site": []}) == 0.0


def test_every_ratio_is_over_best_with_one_uav_of_the_same_scenario():
    table = fig_fleet.relative(values())
    ratio = {(r, U, m): (S_over, lb_over) for r, U, m, S, lb, share, S_over, lb_over in table}
    assert ratio[(0, 2, "best")] == (8.0 / 10.0, 7.99 / 10.0)
    assert ratio[(0, 2, "pso")] == (9.0 / 10.0, None)
    assert ratio[(1, 2, "pso")] == (25.0 / 20.0, None)
    assert len(table) == 8


def test_a_scenario_without_the_single_uav_answer_is_left_out():
    table = fig_fleet.relative(values() | {(1, 1): {"pso": answer(20.0)}})
    assert {row[0] for row in table} == {0}


def test_a_bound_above_an_answer_with_the_first_uav_alone_is_a_violation():
    assert fig_fleet.bound_violations(values()) == []
    above_single = values() | {(0, 2): {"best": answer(8.0, 10.5), "pso": answer(11.5)}}
    assert fig_fleet.bound_violations(above_single) == [(0, 2, "best with U = 1"), (0, 2, "best with U = 2")]
    above_fleet = values() | {(1, 2): {"best": answer(20.0, 19.9), "pso": answer(19.0)}}
    assert fig_fleet.bound_violations(above_fleet) == [(1, 2, "pso with U = 2")]


def test_best_above_its_single_uav_answer_is_counted():
    table = fig_fleet.relative(values() | {(1, 2): {"best": answer(20.5, 19.9), "pso": answer(25.0)}})
    assert fig_fleet.above_single(table) == 1
    assert fig_fleet.above_single(fig_fleet.relative(values())) == 0


def summary_of(vals) -> dict:
    table = fig_fleet.relative(vals)
    fig = FigureResult(name="fleet", title=fig_fleet.TITLE, files=["fig_fleet.png", "fig_fleet.csv"], tables={
        "fleet": {"runs": 2, "sizes": [1, 2], "reference": "best", "by_size": fig_fleet.summarise(table),
                  "above_single": fig_fleet.above_single(table)},
        "fleet_bound_violations": fig_fleet.bound_violations(vals)})
    stats = sweep.SweepStats(total=1, resumed=0, done=1, failed=0, wall_time_s=1.0)
    return report.build_summary({"fleet": fig}, profile=PROFILES["quick"], stats=stats, wall_time_s=1.0, db="x",
                                compute_time_s=1.0)


def test_report_section_reads_the_largest_fleet():
    md = report.markdown(summary_of(values()))
    section = md.split("## A fleet: the cost of one batch")[1].split("\n## ")[0]
    assert "| 2 | BEST | 0.9000 [0.8500, 0.9500] | 75.0 % |" in section  # medians of 0.8, 1.0 and of 100 %, 50 %
    assert "With 2 UAVs, `best`'s certified cost is a median 90.0 % of the single UAV's" in section
    assert "first alone in 0 runs" in section
    invariant = next(line for line in md.splitlines() if line.startswith("- a fleet's certified lower bound"))
    assert invariant.endswith("holds in every run")


def test_report_names_a_violated_fleet_bound():
    vals = values() | {(0, 2): {"best": answer(8.0, 10.5), "pso": answer(11.5)}}
    md = report.markdown(summary_of(vals))
    invariant = next(line for line in md.splitlines() if line.startswith("- a fleet's certified lower bound"))
    assert "VIOLATED in 2 cases" in invariant


def test_report_section_says_why_it_is_missing():
    stats = sweep.SweepStats(total=0, resumed=0, done=0, failed=0, wall_time_s=0.0)
    summary = report.build_summary({}, profile=PROFILES["quick"], stats=stats, wall_time_s=0.0, db="x", compute_time_s=0.0)
    assert summary["fleet"] == {"available": False, "reason": "not run"}
    assert "Not available: not run" in report.markdown(summary).split("## A fleet")[1]
