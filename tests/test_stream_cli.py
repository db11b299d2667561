"""``uavfog stream`` and ``uavfog scenario --epoch`` (docs/interface.md "stream"): today's
batch as epoch 0, a given trajectory scored like the policy that flew it, the results store
resuming, the Python call, bad input exiting 2, and a time limit that bounds the process."""

import json
import time

import pytest

import uavfog
from compare.testing import make_scenario
from formulations.core import scenario as sc
from formulations.core.errors import InputError
from formulations.stream.model import Stream
from tests.support import run_cli_json, run_process

GRID = {"G": 8, "N_o_min": 6, "N_o_max": 6}


def _write(tmp_path, scen, name="s.json"):
    path = tmp_path / name
    sc.save(scen, path)
    return str(path)


def test_scenario_epoch_writes_that_epochs_batch_and_epoch_zero_is_todays_file(tmp_path):
    plain, zero, third = (str(tmp_path / n) for n in ("plain.json", "zero.json", "third.json"))
    base = ["scenario", "--preset", "small", "--seed", "4", "--set", "G=8"]
    assert run_cli_json(*base, "--out", plain)[0] == 0
    assert run_cli_json(*base, "--epoch", "0", "--out", zero)[0] == 0
    code, out, _ = run_cli_json(*base, "--epoch", "3", "--out", third)
    assert code == 0 and out["epoch"] == 3
    assert open(plain, "rb").read() == open(zero, "rb").read()
    expected = Stream(sc.load(plain), 4).batch(3)
    written = sc.load(third)
    assert written.task_md.tolist() == expected.task_md.tolist() and written.s.tolist() == expected.s.tolist()
    assert written.grid.blocked.tolist() == expected.grid.blocked.tolist() and written.params == expected.params


def test_one_epoch_of_staying_prints_todays_best_objective(tmp_path):
    path = _write(tmp_path, make_scenario("small", 6, **GRID))
    code, stream, err = run_cli_json("stream", path, "--epochs", "1", "--policy", "stay", "--seed", "0")
    assert code == 0, err
    code, solve, err = run_cli_json("solve", path, "--method", "best", "--seed", "0")
    assert code == 0, err
    assert stream["J"] == solve["objective"] == stream["epochs"][0]["S"] and stream["epochs"][0]["cell"] is None


def test_a_given_trajectory_costs_what_the_policy_that_flew_it_paid(tmp_path):
    path = _write(tmp_path, make_scenario("small", 7, flight_model="rotary", **GRID))
    code, flown, err = run_cli_json("stream", path, "--epochs", "4", "--policy", "patrol", "--assign", "ca", "--seed", "2")
    assert code == 0, err
    trajectory = tmp_path / "t.json"
    trajectory.write_text(json.dumps([e["cell"] for e in flown["epochs"]]))
    code, given, err = run_cli_json("stream", path, "--trajectory", str(trajectory), "--assign", "ca", "--seed", "2")
    assert code == 0, err
    assert given["J"] == flown["J"] and given["policy"] == "given" and given["n_epochs"] == 4


def test_the_results_store_resumes_a_stream(tmp_path):
    path = _write(tmp_path, make_scenario("small", 8, **GRID))
    db = str(tmp_path / "nodes.sqlite")
    args = ["stream", path, "--epochs", "4", "--assign", "ca", "--seed", "1", "--db", db]
    code, first, err = run_cli_json(*args)
    assert code == 0, err
    assert first["n_loaded"] == 0
    code, again, err = run_cli_json(*args)
    assert code == 0, err
    assert again["J"] == first["J"] and again["n_loaded"] == again["n_solved"] == first["n_solved"]


def test_the_python_call_gives_the_command_s_answer(tmp_path):
    path = _write(tmp_path, make_scenario("small", 9, **GRID))
    code, out, err = run_cli_json("stream", path, "--epochs", "3", "--policy", "greedy", "--assign", "ca", "--seed", "5")
    assert code == 0, err
    mine = uavfog.stream(path, 3, "greedy", assign="ca", seed=5).to_json()
    assert {k: v for k, v in mine.items() if k != "solve_time_s"} == {k: v for k, v in out.items() if k != "solve_time_s"}


@pytest.mark.parametrize("args, words", [
    (["--epochs", "0"], "--epochs"),
    (["--epochs", "2", "--policy", "teleport"], "unknown policy"),
    (["--epochs", "2", "--assign", "relax"], "--assign: 'relax' returns a bound, not a decision"),
    (["--epochs", "2", "--policy", "stay", "--option", "horizon=2"], "takes no settings"),
    (["--epochs", "2", "--policy", "receding", "--option", "horizon=0"], "horizon"),
    (["--epochs", "2", "--scheduler", "tcp://x:1"], "--backend dask"),
    (["--epochs", "2", "--jobs", "0"], "--jobs"),
    (["--epochs", "2", "--backend", "spark"], "--backend"),
])
def test_bad_input_exits_2_with_one_line(tmp_path, args, words):
    path = _write(tmp_path, make_scenario("small", 1, **GRID))
    code, out, err = run_cli_json("stream", path, *args)
    assert code == 2 and out is None and words in err and len(err.strip().splitlines()) == 1


def test_a_fleet_s_stream_exits_2_naming_n_uav(tmp_path):
    """A stream flies one UAV: a fleet's scenario is refused up front, by the command and
    by the Python call (before: a ValueError from the node solve's reshape, wrapped)."""
    path = _write(tmp_path, make_scenario("small", 1, n_uav=2, **GRID))
    code, out, err = run_cli_json("stream", path, "--epochs", "2", "--policy", "stay")
    assert code == 2 and out is None and "params.n_uav" in err and len(err.strip().splitlines()) == 1
    with pytest.raises(InputError, match="a stream flies one UAV"):
        uavfog.stream(path, epochs=2, policy="stay")


@pytest.mark.parametrize("cells, words", [
    ([None, [99, 99]], "trajectory[1]"),
    ([None], "1 cells for 2 epochs"),
    ({"cells": []}, "list"),
    ([None, "x"], "trajectory[1]"),
])
def test_a_bad_trajectory_exits_2_naming_it(tmp_path, cells, words):
    path = _write(tmp_path, make_scenario("small", 1, **GRID))
    trajectory = tmp_path / "t.json"
    trajectory.write_text(json.dumps(cells))
    code, out, err = run_cli_json("stream", path, "--epochs", "2", "--trajectory", str(trajectory))
    assert code == 2 and out is None and "--trajectory" in err and words in err


@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2])
def test_a_hindsight_process_ends_within_its_time_limit_and_a_second(tmp_path, jobs):
    """``uavfog stream --policy hindsight --time-limit S`` as a whole process (start-up, the
    search, its last dynamic programmes, the output and the exit) on a ``paper`` stream of
    100 epochs, far from certified at S: wall <= S + 1 s, with a valid answer."""
    path = _write(tmp_path, sc.generate(sc.preset_params("paper"), 100, preset="paper"))
    limit = 20.0
    started = time.monotonic()
    proc = run_process("-m", "uavfog", "stream", path, "--epochs", "100", "--policy", "hindsight",
                       "--time-limit", str(limit), "--jobs", str(jobs), "--seed", "0", "--json", timeout=600)
    wall = time.monotonic() - started
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    assert out["status"] == "time_limit" and out["lower_bound"] > 0 and wall <= limit + 1.0, (wall, out["status"])
    assert out["J"] is None or out["J"] >= out["lower_bound"]
