"""Hostile inputs to the command line and the library: each is refused with a one-line
error and its exit code, or computes, never a crash, a hang or a silently wrong answer."""

import json
import re
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from formulations.core import scenario as sc
from formulations.core.grid import Grid
from formulations.core.model import Scenario, any_task_of_md, evaluate, links
from formulations.core.feasibility import random_decisions
from compare.testing import make_scenario
from tests.support import run_cli, run_process




def assert_input_error(code, err, *fragments):
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("uavfog: error: "), err
    for fragment in fragments:
        assert fragment in err, err


# ----- item 6: bad input exits 2 -------------------------------------------------------


@pytest.fixture
def small_file(tmp_path, capsys):
    path = tmp_path / "s.json"
    assert main(["scenario", "--preset", "small", "--seed", "1", "--out", str(path)]) == 0
    capsys.readouterr()
    return path


def test_deep_nesting_is_an_input_error(tmp_path, small_file, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    assert_input_error(*run_cli("solve", deep, "--method", "ran")[::2], "nested too deeply")
    assert_input_error(*run_cli("evaluate", small_file, deep)[::2], "nested too deeply")


def test_non_utf8_scenario_and_map_are_input_errors(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_bytes(b'\xff\xfe{"a": 1}')
    assert_input_error(*run_cli("solve", bad, "--method", "ran")[::2], "not UTF-8")
    bad_map = tmp_path / "bad.map"
    bad_map.write_bytes(b"type octile\nheight 2\nwidth 2\nmap\n\xff.\n..\n")
    assert_input_error(*run_cli("plan", bad_map, "--planner", "exact", "--from", "0,0", "--to", "1,1")[::2], "not UTF-8")


def test_duplicate_json_key_is_rejected_by_name(small_file, tmp_path, capsys):
    text = small_file.read_text().replace('"preset":', '"seed": 5, "preset":', 1)
    dup = tmp_path / "dup.json"
    dup.write_text(text)
    assert_input_error(*run_cli("solve", dup, "--method", "ran")[::2], "'seed' appears twice")


@pytest.mark.parametrize("literal", ["1" + "0" * 400, "9" * 5000])
def test_integer_literal_beyond_float64_is_a_range_error(literal, small_file, tmp_path, capsys):
    """Found by the fuzz suite: a 400-digit integer overflowed math.isfinite, a 5000-digit one
    hit Python's int-parsing limit (both exit 1)."""
    text = re.sub(r'"S": ?[0-9.]+', f'"S": {literal}', small_file.read_text(), count=1)
    path = tmp_path / "big.json"
    path.write_text(text)
    assert_input_error(*run_cli("solve", path, "--method", "ran")[::2], "params.S")
    code, _, err = run_cli("scenario", "--preset", "small", "--seed", "1", "--set", f"S={literal}",
                       "--out", tmp_path / "x.json")
    assert_input_error(code, err, "S")


def test_nan_constant_in_decision_is_rejected(small_file, tmp_path, capsys):
    code, out, _ = run_cli("solve", small_file, "--method", "ran", "--seed", "1", "--json")
    assert code == 0
    decision = json.loads(out)["decision"]
    decision["site"] = [[0.5, 0.5, 0.0]] * len(decision["site"])
    text = json.dumps(decision).replace("0.5", "NaN", 1)
    path = tmp_path / "d.json"
    path.write_text(text)
    assert_input_error(*run_cli("evaluate", small_file, path)[::2], "NaN")


@pytest.mark.parametrize("argv, fragment", [
    (["--seed=-1"], "--seed"),
    (["--seed", "1", "--eps", "inf"], "--eps"),
    (["--seed", "1", "--eps", "-1"], "--eps"),
    (["--seed", "1", "--set", "s_mean=1e308"], "s_mean"),
    (["--seed", "1", "--set", "o_mean=1e308"], "o_mean"),
    (["--seed", "1", "--set", "cycles_per_bit=1e308"], "cycles_per_bit"),
    (["--seed", "1", "--set", "lam=1e308"], "lam"),
    (["--seed", "1", "--set", "G=1000000"], "G"),
    (["--seed", "1", "--set", "G=100000000000000000000"], "G"),
    (["--seed", "1", "--set", "G=1e12"], "G"),
    (["--seed", "1", "--set", "K=1e12"], "K"),
    (["--seed", "1", "--set", "K=100000", "--set", "lam=100"], "K lam"),
    (["--seed", "1", "--set", "N0_dBm_Hz=1e308"], "N0_dBm_Hz"),
    (["--seed", "1", "--set", "h=1e308"], "h"),
    (["--seed", "1", "--set", "N_c=1e308"], "N_c"),
    (["--seed", "1", "--set", "f_uav_min=1e-300"], "f_uav_min"),
    (["--seed", "1", "--set", "f_md_max=1e308"], "f_md_max"),
    (["--seed", "1", "--set", "L=1e-300"], "L"),
    (["--seed", "1", "--set", "v_max=1e-300"], "v_max"),
    (["--seed", "1", "--set", "S=1e12"], "S"),
])
def test_scenario_arguments_out_of_range_exit_2(argv, fragment, tmp_path, capsys):
    """Out-of-range scenario values (one that would crash or hang) are rejected with their range."""
    code, _, err = run_cli("scenario", "--preset", "small", *argv, "--out", tmp_path / "x.json")
    assert_input_error(code, err, fragment)


def test_mission_with_too_many_slots_is_an_input_error(tmp_path, capsys):
    """The largest S with the smallest v_max and L would need ~1e10 slots."""
    path = tmp_path / "s.json"
    args = ["--set", "S=1e7", "--set", "v_max=0.001", "--set", "L=0.001", "--set", "K=2"]
    assert main(["scenario", "--preset", "small", "--seed", "1", *args, "--out", str(path)]) == 0
    capsys.readouterr()
    assert_input_error(*run_cli("mission", path, "--seed", "1")[::2], "slots")


# ----- item 7: ranges, documented -------------------------------------------------------


@pytest.mark.parametrize("name", sorted(sc.RANGES))
def test_range_edges_are_accepted_and_beyond_rejected(name):
    rng = sc.RANGES[name]
    if rng.choices:
        assert rng.check(rng.choices[0], name) == rng.choices[0]
        with pytest.raises(sc.InputError):
            rng.check("nope", name)
        return
    rng.check(rng.hi, name)
    with pytest.raises(sc.InputError, match=re.escape(rng.text())):
        rng.check(rng.hi * 2 if rng.hi > 0 else rng.hi + 1, name)
    if rng.lo_open:
        with pytest.raises(sc.InputError):
            rng.check(rng.lo, name)
    else:
        rng.check(rng.lo, name)
    for bad in (float("inf"), float("nan"), True, "1") + (() if rng.null else (None,)):
        with pytest.raises(sc.InputError):
            rng.check(bad, name)
    if rng.null:
        assert rng.check(None, name) is None and rng.text().endswith(f"or null ({rng.null})")


def test_any_task_of_md_matches_a_loop_and_stays_linear():
    """Item 7: memory grows with tasks + MDs, not tasks x MDs (K = 100000 took 52 GiB)."""
    rng = np.random.default_rng(0)
    task_md = rng.integers(0, 7, size=40)
    mask = rng.random((3, 2, 40)) < 0.3
    expected = np.array([[[np.any(m[task_md == j]) for j in range(7)] for m in row] for row in mask])
    assert np.array_equal(any_task_of_md(mask, task_md, 7), expected)
    K, n = 100_000, 70_000
    task_md = rng.integers(0, K, size=n)
    tracemalloc.start()
    any_task_of_md(rng.random(n) < 0.5, task_md, K)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 50e6


def test_random_decision_for_100000_mds_fits_in_memory():
    rng = np.random.default_rng(1)
    params = sc.preset_params("paper", {"K": 100_000, "N_o_min": 0, "N_o_max": 0})
    K, n = params.K, 70_000
    scen = Scenario(params=params, grid=Grid(np.zeros((params.G, params.G), dtype=bool), params.a),
                    mds=rng.uniform(0, params.S, (K, 2)), uav_start=np.array([1.0, 1.0]),
                    task_md=rng.integers(0, K, n), s=np.full(n, 1e6), o=np.full(n, 1e5), c=np.full(n, 1e9))
    tracemalloc.start()
    random_decisions(scen, links(scen), rng, 1)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 500e6


# ----- item 8: an explicit eps is kept ---------------------------------------------------


def test_set_eps_is_kept_and_equals_eps_option(tmp_path, capsys):
    a, b, c = (tmp_path / f"{k}.json" for k in "abc")
    assert main(["scenario", "--preset", "small", "--seed", "3", "--set", "eps=0.3", "--out", str(a)]) == 0
    assert main(["scenario", "--preset", "small", "--seed", "3", "--eps", "0.3", "--out", str(b)]) == 0
    assert main(["scenario", "--preset", "small", "--seed", "3", "--out", str(c)]) == 0
    capsys.readouterr()
    fa, fb, fc = (json.loads(p.read_text()) for p in (a, b, c))
    assert fa["params"]["eps"] == 0.3 and fa == fb
    assert fc["params"]["eps"] != 0.3
    assert fa["tasks"] == fc["tasks"] and fa["mds"] == fc["mds"]  # fixing the weight keeps the world
    code, _, err = run_cli("scenario", "--preset", "small", "--seed", "3", "--set", "eps=0.3", "--eps", "0.4",
                       "--out", tmp_path / "d.json")
    assert_input_error(code, err, "--eps")


def test_sweep_overrides_keep_eps():
    from compare.sweep import scenario_spec

    assert scenario_spec("small", 3, eps=0.25).build().params.eps == 0.25


# ----- item 2: C_min == C_max ----------------------------------------------------------


def test_equal_channel_bounds_bound_below_exact_below_heuristic():
    """Item 2: C_min == C_max (one channel level) used to divide by zero in percell.cuts."""
    from formulations.assignment import exact
    from heuristics.assignment import ga

    scen = make_scenario("small", 1, C_min=2.5)
    ex = exact.solve(scen)
    heuristic = ga.solve(scen, rng=0)
    assert ex.status == "optimal"
    assert ex.lower_bound <= ex.objective * (1 + 1e-9) <= heuristic.objective * (1 + 1e-9)
    assert ex.info["relax_bound"] <= ex.objective
    assert np.all(ex.decision.channels[ex.decision.site != 0] == 2.5)


# ----- item 1: start and goal in one cell ----------------------------------------------


@pytest.mark.parametrize("planner", ["aco", "ompl", "exact"])
def test_one_cell_plan_is_the_trivial_path(planner, capsys):
    from formulations.data import movingai_map

    code, out, err = run_cli("plan", movingai_map("Boston_0_256"), "--planner", planner, "--from", "3,0",
                         "--to", "3,0", "--seed", "1", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["path"] == [[3.5, 0.5]] and res["R"] == 0.0 and res["length"] == 0.0
    assert res["status"] == "optimal"


def _uav_in_target_cell(tmp_path) -> Path:
    scen = make_scenario("small", 2)
    target = sc.target_md(scen)
    start = scen.grid.centre(scen.grid.cell_of(scen.mds[target])[None])[0] + 1.0
    moved = Scenario(params=scen.params, grid=scen.grid, mds=scen.mds, uav_start=start, task_md=scen.task_md,
                     s=scen.s, o=scen.o, c=scen.c, preset=scen.preset, seed=scen.seed)
    path = tmp_path / "same_cell.json"
    sc.save(moved, path)
    return path


@pytest.mark.parametrize("planner", ["aco", "ompl"])
def test_mission_starting_in_the_target_cell(planner, tmp_path, capsys):
    path = _uav_in_target_cell(tmp_path)
    code, out, err = run_cli("mission", path, "--planner", planner, "--assign", "ran", "--seed", "1", "--json")
    assert code == 0, err
    res = json.loads(out)
    cell = make_scenario("small", 2).grid.cell
    assert res["path_R"] == 0.0 and res["path_length_m"] <= 2 * np.sqrt(2) * cell


def test_mission_without_a_planned_path_exits_3(tmp_path, capsys):
    """OMPL with a budget of one termination check returns no path: `mission` exits 3 with
    one line, and does not fly an unplanned path."""
    path = tmp_path / "paper.json"
    sc.save(make_scenario("paper", 3), path)
    code, out, err = run_cli("mission", path, "--planner", "ompl", "--stop", "end", "--seed", "1",
                         "--planner-option", "termination.max_iterations=1", "--json")
    assert code == 3 and out == "", err
    assert err.count("\n") == 1 and err.startswith("uavfog: error: ") and "no path" in err, err


# ----- items 3 and 4: OMPL reproducible by default, wall clock bounded ---------------------


_OMPL_RUN = (
    "import json, sys; import numpy as np; from formulations.core.grid import load_movingai;"
    "from formulations.data import movingai_map; from heuristics.paths import ompl;"
    "from formulations.core.termination import Termination;"
    "g = load_movingai(movingai_map('Boston_0_256'));"
    "r = ompl.plan(g, (0, 0), (120, 90), settings=ompl.OmplSettings(termination=Termination(max_iterations=600)), rng=int(sys.argv[1]));"
    "print(json.dumps([r.status, r.path.tolist()]))"
)


def _ompl_in_fresh_process(seed: int):
    return json.loads(run_process("-c", _OMPL_RUN, seed, ok=True).stdout)


def test_ompl_same_seed_same_path_in_fresh_processes():
    first, again = _ompl_in_fresh_process(7), _ompl_in_fresh_process(7)
    assert first[0] == "feasible" and first == again
    assert _ompl_in_fresh_process(8)[1] != first[1]


def test_ompl_defaults_are_an_iteration_budget():
    from heuristics.paths import ompl

    stop = ompl.OmplSettings().termination
    assert stop.time_limit is None and stop.max_iterations >= 1


def test_ompl_time_limit_stops_the_call_and_is_reported():
    import time

    from formulations.core.grid import load_movingai
    from formulations.data import movingai_map
    from formulations.core.termination import Termination
    from heuristics.paths import ompl

    grid = load_movingai(movingai_map("Berlin_0_512"))
    free = np.argwhere(~grid.blocked)
    start, goal = tuple(free[0]), tuple(free[-1])
    for limit in (0.01, 0.3):  # how closely the limit holds is measured in benchmarks/bench_limits.py
        clock = time.perf_counter()
        res = ompl.plan(grid, start, goal, settings=ompl.OmplSettings(termination=Termination(max_iterations=10**9, time_limit=limit)), rng=1)
        elapsed = time.perf_counter() - clock
        # 10^9 termination checks would run for hours: only the limit can have stopped it
        assert res.status == "time_limit" and res.solve_time_s <= elapsed


@pytest.mark.parametrize("command", ["plan", "solve"])
@pytest.mark.parametrize("limit", ["inf", "nan", "0", "-1"])
def test_non_finite_time_limit_is_an_input_error(command, limit, small_file, capsys):
    extra = ["--planner", "ompl"] if command == "plan" else ["--method", "ga"]
    code, _, err = run_cli(command, small_file, *extra, f"--time-limit={limit}")
    assert_input_error(code, err, "--time-limit")


# ----- item 4: every limit is reported ----------------------------------------------------


@pytest.mark.parametrize("method", ["ga", "pso", "ca"])
def test_swarm_cut_by_the_limit_says_time_limit(method):
    from formulations import registry

    spec = registry.get("assignment", method)
    scen = make_scenario("small", 1)
    res = spec.entry(scen, settings=spec.make_settings(time_limit=1e-9), rng=0)
    assert res.status == "time_limit" and res.info["stop_reason"] == "time_limit"
    ev = evaluate(scen, res.decision, res.at)  # still a certified decision
    assert ev.feasible and res.objective == pytest.approx(float(ev.objective), rel=1e-12)
    unlimited = spec.entry(scen, settings=spec.make_settings({"termination": {"max_iterations": 3}}), rng=0)
    assert unlimited.status == "feasible"


@pytest.mark.parametrize("method", ["ga", "pso", "ca", "relax", "exact", "nlp", "best"])
def test_every_limited_method_takes_a_time_limit(method):
    from formulations import registry

    assert registry.get("assignment", method).make_settings(time_limit=2.0) is not None


def test_relax_cut_before_the_solver_keeps_a_valid_bound():
    from formulations.assignment import exact, relax
    from formulations.core.termination import Termination

    scen = make_scenario("small", 1)
    cut = relax.solve(scen, settings=relax.RelaxSettings(termination=Termination(time_limit=1e-9)))
    assert cut.status == "time_limit"
    assert cut.lower_bound <= exact.solve(scen).objective


def _timed(method: str, scen, limit: float):
    import time

    from formulations import registry

    spec = registry.get("assignment", method)
    clock = time.perf_counter()
    res = spec.entry(scen, settings=spec.make_settings(time_limit=limit), rng=0)
    return res, time.perf_counter() - clock


@pytest.mark.slow
@pytest.mark.parametrize("method", ["relax", "exact", "best"])
def test_limit_holds_at_3000_mds(method):
    """Item 4: at K = 3000 (--set R_comm=8000) a 5 s limit overran to 11.7-17.5 s. The
    per-task setup cannot be interrupted, so this checks 10 % + 0.5 s plus that setup."""
    import time

    from formulations.assignment import percell

    scen = make_scenario("paper", 1, K=3000, R_comm=8000.0)
    clock = time.perf_counter()
    percell.cuts(scen, percell.per_task(scen, links(scen)))
    setup = time.perf_counter() - clock
    res, elapsed = _timed(method, scen, 5.0)
    assert elapsed <= 1.1 * 5.0 + 0.5 + setup, (elapsed, setup)
    assert res.status in ("time_limit", "optimal", "bound")


# ----- item 10: best is never worse than exact -------------------------------------------------


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_best_never_worse_than_exact_on_small_batches(seed):
    from formulations.assignment import best, exact

    scen = make_scenario("small", seed, K=4)
    ex, bs = exact.solve(scen), best.solve(scen, rng=seed)
    assert bs.objective <= ex.objective + 1e-12 * abs(ex.objective)


@pytest.mark.slow
def test_best_never_worse_than_exact_reported_case():
    """The reported batch: K = 500, R_comm = 8000, seed 11 (best 499.433 vs exact 499.426)."""
    from formulations.assignment import best, exact

    scen = make_scenario("paper", 11, K=500, R_comm=8000.0)
    ex, bs = exact.solve(scen), best.solve(scen, rng=11)
    assert bs.objective <= ex.objective + 1e-12 * abs(ex.objective)


# ----- item 11: cosmetics -----------------------------------------------------------------------


def test_far_point_is_a_range_error_not_a_wrapped_cell(small_file, capsys):
    code, _, err = run_cli("plan", small_file, "--planner", "exact", "--from", "1e300,0", "--to", "0,0")
    assert_input_error(code, err, "outside the area")
    assert "9223372036854775808" not in err


def test_broken_pipe_exits_quietly(small_file):
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "compare", "solve", str(small_file), "--method", "ran", "--seed", "1",
                             "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away before the answer is written
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert proc.returncode == 0 and b"Traceback" not in err and b"BrokenPipe" not in err, err


def test_warnings_are_one_line(capsys):
    from compare import cli as cli_module

    cli_module._one_line_warning(RuntimeWarning("overflow\nencountered"), RuntimeWarning, "x.py", 3)
    assert capsys.readouterr().err == "uavfog: warning: RuntimeWarning: overflow encountered\n"


@pytest.mark.parametrize("argv", [["--db", "DB"], ["--out-file"], ["--out", "/proc/no/such"]])
def test_reproduce_bad_outputs_exit_2(argv, tmp_path, capsys):
    db = tmp_path / "not.sqlite"
    db.write_text("hello")
    out_file = tmp_path / "a_file"
    out_file.write_text("")
    args = {"--db": ["--db", str(db), "--out", str(tmp_path / "o")], "--out-file": ["--out", str(out_file)],
            "--out": argv}[argv[0]]
    code, _, err = run_cli("reproduce", "--tiny", "--only", "fig3", *args)
    assert_input_error(code, err, argv[0][:5])
