"""``uavfog plan`` (docs/interface.md): JSON output on maps and scenarios, exit codes 2 and 3."""

from __future__ import annotations

import json

import numpy as np
import pytest

import compare.cli as cli
from tests.support import MOVINGAI, run_process

BERLIN = str(MOVINGAI / "Berlin_0_256.map")
BOSTON_1024 = str(MOVINGAI / "Boston_0_1024.map")


def run(capsys, *argv):
    code = cli.main(["plan", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_exact_on_a_map_prints_the_plan_json(capsys):
    code, out, err = run(capsys, BERLIN, "--planner", "exact", "--from", "10,10", "--to", "60,40", "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert {"planner", "status", "R", "length", "turns", "path", "lower_bound", "solve_time_s"} <= obj.keys()
    assert obj["status"] == "optimal" and obj["path"][0] == [10.5, 10.5] and obj["path"][-1] == [60.5, 40.5]
    assert obj["R"] >= obj["length"] >= np.hypot(50, 30)


def test_octile_flag_matches_a_movingai_row(capsys):
    from formulations.core.grid import load_movingai_scen

    row = load_movingai_scen(BERLIN + ".scen")[-1]
    code, out, _ = run(
        capsys, BERLIN, "--planner", "exact", "--octile", "--json",
        "--from", "%d,%d" % row.start, "--to", "%d,%d" % row.goal,
    )
    assert code == 0
    assert json.loads(out)["length"] == pytest.approx(row.optimal_length, abs=1e-6)


def test_euclid_is_a_bound_below_aco(capsys):
    args = (BERLIN, "--from", "10,10", "--to", "40,30", "--json")
    _, out_e, _ = run(capsys, *args, "--planner", "euclid")
    _, out_a, _ = run(capsys, *args, "--planner", "aco", "--seed", "3")
    bound, aco_obj = json.loads(out_e), json.loads(out_a)
    assert bound["status"] == "bound" and bound["lower_bound"] == bound["length"]
    assert bound["lower_bound"] <= aco_obj["R"]


def test_scenario_defaults_to_uav_start_and_target_md(capsys, tmp_path):
    from formulations.core import scenario as sc

    scen = sc.generate(sc.preset_params("small"), 4, preset="small")
    path = tmp_path / "s.json"
    sc.save(scen, path)
    code, out, err = run(capsys, str(path), "--planner", "exact", "--json")
    assert code == 0, err
    obj = json.loads(out)
    a = scen.params.a
    start_cell, goal_cell = scen.grid.cell_of(scen.uav_start), scen.grid.cell_of(scen.mds[sc.target_md(scen)])
    np.testing.assert_allclose(obj["path"][0], (start_cell + 0.5) * a)
    np.testing.assert_allclose(obj["path"][-1], (goal_cell + 0.5) * a)


def _first_blocked(map_path: str) -> np.ndarray:
    from formulations.core.grid import load_movingai

    return np.argwhere(load_movingai(map_path).blocked)[0]


def _one_line_error(err: str):
    assert err.count("\n") == 1 and err.startswith("uavfog: error:") and "Traceback" not in err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--from", "{blocked}", "--to", "10,10"], "start cell ({blocked}) is blocked"),
        (["--from", "10,10", "--to", "10,300"], "goal cell (10, 300) is outside"),
        (["--from", "10,10"], "give both"),
        (["--from", "1.5,2", "--to", "10,10"], "--from"),
    ],
)
def test_bad_endpoints_exit_2(capsys, argv, fragment):
    blocked = "%d, %d" % tuple(_first_blocked(BERLIN))
    argv = [a.format(blocked=blocked.replace(" ", "")) for a in argv]
    fragment = fragment.format(blocked=blocked)
    code, out, err = run(capsys, BERLIN, "--planner", "exact", *argv, "--json")
    assert code == 2 and out == ""
    _one_line_error(err)
    assert fragment in err


def test_unreachable_goal_exits_3_quickly(capsys, tmp_path):
    rows = ["." * 8] * 3 + ["@@@@@@@@"] + ["..@@@@.."] + ["..@..@.."] + ["..@@@@.."] + ["." * 8]
    path = tmp_path / "enclosed.map"
    path.write_text("type octile\nheight 8\nwidth 8\nmap\n" + "\n".join(rows) + "\n")
    code, _, err = run(capsys, str(path), "--planner", "aco", "--from", "0,0", "--to", "3,5", "--json")
    assert code == 3
    _one_line_error(err)
    assert "not reachable" in err


@pytest.mark.parametrize("planner", ["exact", "euclid", "ompl", "aco"])
def test_blocked_endpoint_on_a_1024_map_exits_2(capsys, planner):
    """(How fast: benchmarks/bench_limits.py.)"""
    blocked = "%d,%d" % tuple(_first_blocked(BOSTON_1024))
    code, _, err = run(capsys, BOSTON_1024, "--planner", planner, "--from", "500,500", "--to", blocked, "--json")
    assert code == 2 and "blocked" in err
    _one_line_error(err)


def test_unreachable_on_a_1024_map_exits_3(capsys):
    """(How fast: benchmarks/bench_limits.py.)"""
    from formulations.core.grid import load_movingai
    from formulations.paths.graph import components

    grid = load_movingai(BOSTON_1024)
    labels = components(grid)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    small = np.argwhere(labels == np.argmin(np.where(sizes > 0, sizes, np.inf)))[0]
    big = np.argwhere(labels == np.argmax(sizes))[0]
    code, _, err = run(capsys, BOSTON_1024, "--planner", "exact", "--from", "%d,%d" % tuple(big), "--to", "%d,%d" % tuple(small))
    assert code == 3, err
    _one_line_error(err)
    assert "not reachable" in err


def test_malformed_map_exits_2(capsys, tmp_path):
    path = tmp_path / "bad.map"
    path.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n..\n....\n")
    code, _, err = run(capsys, str(path), "--planner", "exact", "--from", "0,0", "--to", "1,1")
    assert code == 2
    _one_line_error(err)
    assert "bad.map" in err


def test_octile_is_only_for_the_exact_planner(capsys):
    code, _, err = run(capsys, BERLIN, "--planner", "aco", "--octile", "--from", "10,10", "--to", "12,12")
    assert code == 2 and "--octile" in err


def test_console_entry_point_exit_code_and_one_line_message(tmp_path):
    path = tmp_path / "walled.map"
    path.write_text("type octile\nheight 3\nwidth 3\nmap\n.@.\n.@.\n.@.\n")
    done = run_process("-m", "compare", "plan", path, "--planner", "exact", "--from", "0,0", "--to", "2,2", "--json",
                       timeout=60)
    assert done.returncode == 3 and done.stdout == ""
    _one_line_error(done.stderr)


def test_scenario_endpoints_are_metres(capsys, tmp_path):
    from formulations.core import scenario as sc

    scen = sc.generate(sc.preset_params("small"), 4, preset="small")
    path = tmp_path / "s.json"
    sc.save(scen, path)
    a = scen.params.a
    from formulations.paths.graph import components

    labels = components(scen.grid)
    blocked = np.argwhere(scen.grid.blocked)[0]
    free = np.argwhere(labels == np.bincount(labels[labels > 0]).argmax())[[0, -1]]
    to_m = lambda c: "%g,%g" % tuple((c + 0.25) * a)  # noqa: E731
    code, out, err = run(capsys, str(path), "--planner", "euclid", "--from", to_m(free[0]), "--to", to_m(free[1]), "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert obj["path"][0] == list((free[0] + 0.5) * a) and obj["path"][-1] == list((free[1] + 0.5) * a)
    code, _, err = run(capsys, str(path), "--planner", "exact", "--from", to_m(blocked), "--to", to_m(free[0]))
    assert code == 2 and "blocked" in err


# ---------------------------------------------------------------------------------------
# Shipped maps by name
# ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["Berlin_0_256", "Berlin_0_256.map"])
def test_a_shipped_map_can_be_named_where_a_map_file_is_taken(capsys, tmp_path, monkeypatch, name):
    """``plan Boston_0_256`` said "cannot read scenario", ``plan Boston_0_256.map`` "cannot
    read map": a shipped map's name (with or without ``.map``) is that map, for ``plan``,
    ``scenario --map`` and ``uavfog.plan``, when no such file is in the working folder."""
    import uavfog

    monkeypatch.chdir(tmp_path)
    argv = ["--planner", "exact", "--from", "10,10", "--to", "60,40", "--json"]
    by_name = run(capsys, name, *argv)
    by_file = run(capsys, BERLIN, *argv)
    assert by_name[0] == 0 and json.loads(by_name[1])["path"] == json.loads(by_file[1])["path"]
    assert uavfog.plan(name, "exact", start=(10, 10), goal=(60, 40)).R == json.loads(by_file[1])["R"]
    assert cli.main(["scenario", "--map", name, "--seed", "1", "--out", "a.json"]) == 0
    assert cli.main(["scenario", "--map", BERLIN, "--seed", "1", "--out", "b.json"]) == 0
    capsys.readouterr()
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


def test_a_file_in_the_working_folder_comes_before_a_shipped_name(capsys, tmp_path, monkeypatch):
    """A scenario file named like a map is the scenario; a name no map has is still an error."""
    from compare.testing import make_scenario
    from formulations.core import scenario as sc

    monkeypatch.chdir(tmp_path)
    sc.save(make_scenario("small", seed=1), tmp_path / "Berlin_0_256")
    code, out, _ = run(capsys, "Berlin_0_256", "--planner", "exact", "--json")
    assert code == 0 and json.loads(out)["path"][0] != [0.5, 0.5]  # metres of the scenario, not map cells
    code, _, err = run(capsys, "Nowhere_0_256", "--planner", "exact")
    assert code == 2 and "cannot read" in err


def test_solve_given_a_shipped_map_name_says_it_is_a_map(capsys):
    assert cli.main(["solve", "Boston_0_256", "--method", "ran"]) == 2
    assert "this is a Moving AI map, not a scenario" in capsys.readouterr().err


def test_maps_lists_every_shipped_map_with_its_size(capsys):
    from formulations.core.grid import load_movingai
    from formulations.data import MAPS

    assert cli.main(["maps", "--json"]) == 0
    listed = json.loads(capsys.readouterr().out)["maps"]
    assert [m["name"] for m in listed] == list(MAPS)
    for m in listed:
        grid = load_movingai(m["file"])
        assert (m["width"], m["height"], m["blocked"]) == (grid.width, grid.height, int(grid.blocked.sum()))
        assert m["scenarios"] > 0
