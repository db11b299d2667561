"""The CLI contract (docs/interface.md): JSON on stdout, exit codes, one-line errors."""

import json

import pytest

from compare.cli import main
from tests.support import run_cli



def test_quick_start_pipeline(tmp_path):
    scen = tmp_path / "s.json"
    code, out, err = run_cli("scenario", "--preset", "paper", "--seed", "1", "--out", str(scen), "--json")
    assert code == 0, err
    code, out, err = run_cli("solve", str(scen), "--method", "ran", "--seed", "2", "--json")
    assert code == 0, err
    result = json.loads(out)
    assert set(result) >= {"method", "status", "objective", "lower_bound", "decision", "iterations", "history",
                           "solve_time_s", "seed"}
    assert result["status"] == "feasible" and result["seed"] == 2
    res_file = tmp_path / "r.json"
    res_file.write_text(out)
    code, out, err = run_cli("evaluate", str(scen), str(res_file), "--json")
    assert code == 0, err
    ev = json.loads(out)
    assert ev["feasible"] and ev["violations"] == []
    assert ev["objective"] == pytest.approx(result["objective"], rel=1e-12)
    assert sum(t["cost"] for t in ev["per_task"]) == pytest.approx(ev["objective"], rel=1e-12)


def test_solve_at_position_and_seed_reproducibility(tmp_path, capsys):
    scen = tmp_path / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "3", "--out", str(scen)]) == 0
    outs = []
    for _ in range(2):
        capsys.readouterr()
        assert main(["solve", str(scen), "--method", "ran", "--seed", "5", "--at", "900,900", "--json"]) == 0
        outs.append(json.loads(capsys.readouterr().out))
    outs[0].pop("solve_time_s"), outs[1].pop("solve_time_s")
    assert outs[0] == outs[1]


@pytest.mark.parametrize("args, code, needle", [
    (["solve", "{scen}", "--method", "nope"], 2, "--method"),
    (["solve", "{missing}", "--method", "ran"], 2, "cannot read"),
    (["solve", "{scen}", "--method", "ran", "--at", "abc"], 2, "--at"),
    (["solve", "{scen}", "--method", "ran", "--at", "99999,1"], 2, "--at"),
    (["scenario", "--preset", "huge", "--seed", "1", "--out", "{tmp}/x.json"], 2, "--preset"),
    (["scenario", "--preset", "small", "--seed", "1", "--set", "K", "--out", "{tmp}/x.json"], 2, "--set"),
    (["evaluate", "{scen}", "{scen}"], 2, "decision"),
    (["frobnicate"], 2, "invalid choice"),
])
def test_bad_input_exit_codes(tmp_path, capsys, args, code, needle):
    scen = tmp_path / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "3", "--out", str(scen)]) == 0
    capsys.readouterr()
    filled = [a.format(scen=scen, missing=tmp_path / "none.json", tmp=tmp_path) for a in args]
    assert main(filled) == code
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err, err


def test_blocked_position_is_rejected(tmp_path, capsys):
    from formulations.core import scenario as sc

    scen_path = tmp_path / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "3", "--out", str(scen_path)]) == 0
    scen = sc.load(scen_path)
    x, y = (scen.grid.blocked.nonzero()[0][0] + 0.5) * 100, (scen.grid.blocked.nonzero()[1][0] + 0.5) * 100
    capsys.readouterr()
    assert main(["solve", str(scen_path), "--method", "ran", "--at", f"{x},{y}"]) == 2
    assert "obstacle" in capsys.readouterr().err


def test_json_flag_prints_exactly_one_object(tmp_path):
    scen = tmp_path / "s.json"
    code, out, _ = run_cli("scenario", "--preset", "small", "--seed", "1", "--out", str(scen), "--json")
    assert code == 0
    assert isinstance(json.loads(out), dict) and out.count("\n") == 1
