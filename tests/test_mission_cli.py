"""``uavfog mission`` (docs/interface.md "Mission"): JSON fields, the paper's combinations,
exit codes."""

import dataclasses
import json

import numpy as np
import pytest

from compare.cli import main
from formulations.core import scenario as sc
from formulations.core.grid import grid_from_cells
from formulations.mission import tdo
from compare.testing import make_scenario
from tests.support import run_cli_json, run_process


def _write(tmp_path, scen, name="s.json"):
    path = tmp_path / name
    sc.save(scen, path)
    return str(path)



@pytest.mark.parametrize("method", ["ca", "tdo", "aco", "ours"])
def test_mission_json_is_consistent(tmp_path, capsys, method):
    scen = make_scenario("small", 3, L=2.0)
    path = _write(tmp_path, scen)
    code, out, err = run_cli_json("mission", path, "--method", method, "--seed", "1")
    assert code == 0, err
    for key in ("L", "t_stop", "stop", "S_at_stop", "flight_energy", "path_R", "method", "solve_time_s"):
        assert key in out
    assert out["method"] == method
    # term by term: L = S + eps t E_u, with E_u = 0.5 M L v_max^2
    p = scen.params
    assert out["flight_energy"] == p.eps * out["t_stop"] * (0.5 * p.M * p.L * p.v_max**2)
    assert out["L"] == out["S_at_stop"] + out["flight_energy"]
    # the stop is the slot position on the flown path; without TDO it is the end (the target)
    if method == "ca":
        assert out["t_stop"] == out["T_end"]
        np.testing.assert_allclose(out["stop"], scen.mds[sc.target_md(scen)])
    assert 0 <= out["t_stop"] <= out["T_end"]
    assert out["T_end"] == int(np.ceil(out["path_length_m"] / (p.v_max * p.L) * (1 - 1e-12)))
    # the stop decision evaluates to S_at_stop at the stop
    code = main(["evaluate", path, _decision(tmp_path, out), "--at", f"{out['stop'][0]!r},{out['stop'][1]!r}", "--json"])
    ev = json.loads(capsys.readouterr().out)
    assert code == 0 and ev["feasible"]
    assert ev["objective"] == pytest.approx(out["S_at_stop"], rel=1e-12)


def _decision(tmp_path, out):
    f = tmp_path / "d.json"
    f.write_text(json.dumps(out["decision"]))
    return str(f)


def test_tdo_is_no_worse_than_flying_to_the_end_or_staying(tmp_path, capsys):
    scen = make_scenario("small", 5, L=2.0)
    path = _write(tmp_path, scen)
    _, with_tdo, _ = run_cli_json("mission", path, "--planner", "straight", "--assign", "ca", "--stop", "search", "--seed", "4")
    _, end, _ = run_cli_json("mission", path, "--planner", "straight", "--assign", "ca", "--stop", "end", "--seed", "4")
    assert with_tdo["L"] <= end["L"]
    assert end["t_stop"] == end["T_end"]
    # L(0): the same seeded method at the start
    from heuristics.assignment import ca
    S0 = ca.solve(scen, at=scen.uav_start, rng=4).objective
    assert with_tdo["L"] <= tdo.stop_cost(scen, S0, 0)


def test_scan_and_bound_search_agree_on_the_cli(tmp_path, capsys):
    scen = make_scenario("small", 2, L=4.0)
    path = _write(tmp_path, scen)
    _, fast, _ = run_cli_json("mission", path, "--assign", "pso", "--seed", "2")
    _, brute, _ = run_cli_json("mission", path, "--assign", "pso", "--seed", "2", "--search", "scan")
    assert (fast["t_stop"], fast["L"]) == (brute["t_stop"], brute["L"])
    assert brute["n_assignment_solves"] == brute["T_end"] + 1
    assert fast["n_assignment_solves"] <= brute["n_assignment_solves"]
    assert brute["n_replayed"] == 0 and fast["n_replayed"] + fast["n_assignment_solves"] <= fast["T_end"] + 1
    _, parallel, _ = run_cli_json("mission", path, "--assign", "pso", "--seed", "2", "--jobs", "2")
    assert (parallel["t_stop"], parallel["L"], parallel["decision"]) == (fast["t_stop"], fast["L"], fast["decision"])


def _enclosed(seed):
    """A small scenario whose target MD's cell is walled in by its 8 neighbours."""
    scen = make_scenario("small", seed)
    g = scen.grid
    tc = g.cell_of(scen.mds[sc.target_md(scen)])
    ring = [tc + (dx, dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if (dx, dy) != (0, 0)]
    ring = [c for c in ring if g.in_bounds(c)]
    others = [g.cell_of(q).tolist() for q in [scen.uav_start, *scen.mds]]
    if any(c.tolist() in others for c in ring):
        return None
    cells = np.vstack([np.argwhere(g.blocked), np.array(ring)])
    return dataclasses.replace(scen, grid=grid_from_cells(g.width, g.height, np.unique(cells, axis=0), g.cell))


def test_enclosed_target_exits_3(tmp_path, capsys):
    scen = next(s for s in map(_enclosed, range(50)) if s is not None)
    path = _write(tmp_path, scen)
    proc = run_process("-m", "compare", "mission", path, "--planner", "exact", "--json", timeout=120)
    assert proc.returncode == 3
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "not reachable" in lines[0]
    # the straight planner ignores obstacles (the paper's obstacle-free setting) and says so
    code = main(["mission", path, "--planner", "straight", "--stop", "end", "--seed", "0", "--json"])
    assert code == 0
    assert json.loads(capsys.readouterr().out)["crosses_obstacles"] is True  # it flies through the ring


@pytest.mark.parametrize("args", [["--planner", "teleport"], ["--assign", "oracle"], ["--method", "magic"], ["--search", "guess"],
                                  ["--jobs", "0"], ["--method", "global", "--jobs", "2"]])
def test_bad_options_exit_2(tmp_path, capsys, args):
    path = _write(tmp_path, make_scenario("small", 1))
    assert main(["mission", path, *args, "--json"]) == 2
    assert capsys.readouterr().out == ""


@pytest.mark.parametrize("name, flag", [("pso", "--assign"), ("best", "--assign"), ("ompl", "--planner")])
def test_a_method_that_is_a_missions_part_points_at_its_option(tmp_path, capsys, name, flag):
    """``mission --method pso`` listed the combinations and no hint at ``--assign``; the
    hint's command is one that runs."""
    path = _write(tmp_path, make_scenario("small", 3))
    code, _, err = run_cli_json("mission", path, "--method", name)
    assert code == 2 and err.count("\n") == 1
    assert f"give it as {flag} {name}" in err and f"e.g. --method tdo {flag} {name}" in err
    code, out, err = run_cli_json("mission", path, "--method", "tdo", flag, name, "--seed", "1",
                              *(["--planner-option", "termination.max_iterations=500"] if name == "ompl" else []))
    assert code == 0, err
    assert out[flag.removeprefix("--")] == name or out["planner"].startswith(name)


def test_an_unknown_method_gets_no_part_hint(tmp_path, capsys):
    path = _write(tmp_path, make_scenario("small", 3))
    code, _, err = run_cli_json("mission", path, "--method", "nosuch")
    assert code == 2 and "give it as" not in err
