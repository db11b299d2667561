"""Trust nothing from outside: plug-ins that misbehave in every way the gate
knows (formulations.gate), broken entry points, parameters at the edges of their documented
ranges, a corrupt results store, bad map inputs, and time limits on large inputs.

Every case runs the CLI and asserts the documented exit code and a single stderr line
(docs/interface.md section 1); the plug-in cases run in-process (``compare.cli.main``) and,
for the process-level ones (``SystemExit``, a broken entry point at start-up), as
``python -m compare`` subprocesses. Wall-clock checks are ``slow``.
"""

from __future__ import annotations

import json
import os
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from formulations import registry
from formulations.core import scenario as sc
from formulations.core.model import MD, Decision, evaluate
from tests.support import installed_package, run_cli, run_process


# ---------------------------------------------------------------------------------------
# A distribution of misbehaving methods, found through importlib.metadata
# ---------------------------------------------------------------------------------------

COMMON = '''
import numpy as np
from formulations.core.model import Decision, links
from formulations.core.result import SolveResult, certified


def local(scenario, n=None):
    """Every task on its MD at the maximum frequency: feasible by construction."""
    n = scenario.n_tasks if n is None else n
    K, p = scenario.K, scenario.params
    return Decision(site=np.zeros(n, dtype=int), channels=np.zeros(n), p_md=np.zeros(K),
                    f_md=np.full(K, p.f_md_max), p_uav=np.zeros(n), f_uav=np.zeros(n))


def answer(scenario, at, decision, **fields):
    objective, _ = certified(scenario, decision, links(scenario, at))
    return SolveResult(**{"method": "bad", "status": "feasible", "objective": objective, "decision": decision, **fields})
'''

#: module name -> body of ``solve(scenario, *, at=None, settings=None, rng=None, callback=None)``.
BAD_SOLVES = {
    # every task at the UAV with no channel: the model prices it at inf (and rejects it)
    "inf_optimal": "n = scenario.n_tasks\n"
                   "d = local(scenario)\n"
                   "d = Decision(site=np.ones(n, dtype=int), channels=np.zeros(n), p_md=d.p_md, f_md=d.f_md,\n"
                   "             p_uav=np.zeros(n), f_uav=np.zeros(n))\n"
                   "return SolveResult(method='bad', status='optimal', objective=0.5, decision=d)",
    "low_objective": "a = answer(scenario, at, local(scenario))\n"
                     "return answer(scenario, at, local(scenario), objective=a.objective / 10)",
    "high_bound": "a = answer(scenario, at, local(scenario))\n"
                  "return answer(scenario, at, local(scenario), lower_bound=a.objective * 10)",
    "undeclared_bound": "a = answer(scenario, at, local(scenario))\n"
                        "return answer(scenario, at, local(scenario), lower_bound=a.objective / 2)",
    "short_decision": "return SolveResult(method='bad', status='feasible', objective=1.0, decision=local(scenario, 1))",
    "returns_none": "return None",
    "string_objective": "return answer(scenario, at, local(scenario), objective='12.5')",
    "raises": "raise ValueError('factory of answers broke')",
    "exits": "raise SystemExit(7)",
}
#: Which of them declare the ``lower_bound`` capability.
DECLARES_BOUND = {"high_bound"}

BROKEN_ENTRY_POINTS = {
    "no_module": "advx_pkg.does_not_exist:SPEC",
    "forty_two": "advx_pkg.broken:FORTY_TWO",
    "factory_raises": "advx_pkg.broken:factory_raises",
    "factory_none": "advx_pkg.broken:factory_none",
}
BROKEN_MODULE = '''
FORTY_TWO = 42


def factory_raises():
    raise ValueError("factory failed")


def factory_none():
    return None
'''


def _write_site(root: Path, *, broken: bool) -> Path:
    modules = {"common": COMMON, "broken": BROKEN_MODULE}
    specs = []
    for name, body in BAD_SOLVES.items():
        modules[name] = ("from advx_pkg.common import *  # noqa: F403\n\n\n"
                         "def solve(scenario, *, at=None, settings=None, rng=None, callback=None):\n"
                         + textwrap.indent(body, "    ") + "\n")
        caps = "frozenset({'lower_bound'})" if name in DECLARES_BOUND else "frozenset()"
        specs.append(f"    MethodSpec(name='advx_{name}', kind='assignment', module='advx_pkg.{name}', capabilities={caps}),")
    modules["specs"] = "from formulations.registry import MethodSpec\n\nSPECS = (\n" + "\n".join(specs) + "\n)\n"
    eps = ["[uavfog.methods]", "bad = advx_pkg.specs:SPECS"]
    if broken:
        eps += [f"{name} = {value}" for name, value in BROKEN_ENTRY_POINTS.items()]
    return installed_package(root / "site", "advx_pkg", modules, "advx-pkg", entry_points="\n".join(eps) + "\n")


def _site_fixture(tmp_path, monkeypatch, *, broken: bool):
    site = _write_site(tmp_path, broken=broken)
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(registry, "_ENTRY_POINTS_LOADED", False)
    monkeypatch.setattr(registry, "BROKEN", {})
    return site


@pytest.fixture
def bad_site(tmp_path, monkeypatch):
    site = _site_fixture(tmp_path, monkeypatch, broken=False)
    yield site
    _forget_plugins()


@pytest.fixture
def broken_site(tmp_path, monkeypatch):
    site = _site_fixture(tmp_path, monkeypatch, broken=True)
    yield site
    _forget_plugins()


def _forget_plugins():
    for name in BAD_SOLVES:
        registry.unregister("assignment", f"advx_{name}")
    for name in [m for m in sys.modules if m.startswith("advx_pkg")]:
        del sys.modules[name]


@pytest.fixture(scope="module")
def small_path(tmp_path_factory):
    scen = sc.generate(sc.preset_params("small"), 1, preset="small")
    path = tmp_path_factory.mktemp("adv") / "s.json"
    sc.save(scen, path)
    return scen, path



def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("uavfog: error: ") and "Traceback" not in err, err
    return lines[0]



# ---------------------------------------------------------------------------------------
# The gate: a wrong answer is the method's error (exit 2), never a printed objective
# ---------------------------------------------------------------------------------------

GATE_FAILURES = {
    "inf_optimal": "model rejects",
    "low_objective": "reported objective",
    "high_bound": "exceeds the certified objective",
    "short_decision": "decision.channels must be 5 numbers",
    "returns_none": "returned NoneType, not a SolveResult",
    "string_objective": "objective must be a number",
    "raises": "raised ValueError: factory of answers broke",
    "exits": "called exit(7)",
}


@pytest.mark.parametrize("name", sorted(GATE_FAILURES))
def test_a_misbehaving_plugin_is_its_own_one_line_error(bad_site, small_path, capsys, name):
    scen, path = small_path
    assert scen.n_tasks == 5
    code, out, err = run_cli("solve", path, "--method", f"advx_{name}", "--json")
    assert code == 2 and out == ""
    line = _one_error_line(err)
    assert f"'advx_{name}'" in line and GATE_FAILURES[name] in line, line


def test_an_undeclared_lower_bound_is_dropped_and_the_answer_certified(bad_site, small_path, capsys):
    scen, path = small_path
    code, out, err = run_cli("solve", path, "--method", "advx_undeclared_bound", "--json")
    assert code == 0, err
    res = json.loads(out)
    n, K = scen.n_tasks, scen.K
    local = Decision(site=np.full(n, MD), channels=np.zeros(n), p_md=np.zeros(K), f_md=np.full(K, scen.params.f_md_max),
                     p_uav=np.zeros(n), f_uav=np.zeros(n))
    assert res["lower_bound"] is None and res["method"] == "advx_undeclared_bound"
    assert res["objective"] == pytest.approx(float(evaluate(scen, local).objective), rel=1e-12)


def test_a_plugin_that_exits_is_one_line_in_a_fresh_process(tmp_path, small_path):
    site = _write_site(tmp_path, broken=False)
    _, path = small_path
    proc = run_process("-m", "compare", "solve", path, "--method", "advx_exits", paths=[site], timeout=600)
    assert proc.returncode == 2 and proc.stdout == ""
    assert "'advx_exits'" in _one_error_line(proc.stderr)


@pytest.mark.parametrize("argv", [["mission", "{path}", "--assign", "advx_low_objective", "--stop", "end"],
                                  ["mission", "{path}", "--assign", "advx_high_bound", "--method", "global"]])
def test_missions_see_only_vetted_answers(bad_site, small_path, capsys, argv):
    _, path = small_path
    code, out, err = run_cli(*[a.format(path=path) for a in argv])
    assert code == 2 and out == ""
    assert "'advx_" in _one_error_line(err)


def test_the_gate_passes_our_methods_unchanged(small_path):
    """Every built-in answer passes the gate with its own objective (they certify theirs)."""
    from formulations.core.model import links
    from formulations.core.result import certified

    scen, _ = small_path
    for name in ("ran", "pso", "relax", "best"):
        spec = registry.get("assignment", name)
        raw = spec.raw_entry()(scen, settings=None, rng=3)
        vetted = spec.entry(scen, settings=None, rng=3)
        assert vetted.status == raw.status and vetted.lower_bound == raw.lower_bound
        if raw.decision is not None:
            assert vetted.objective == certified(scen, raw.decision, links(scen))[0]


def test_a_planner_answer_is_re_scored_and_checked(small_path):
    """A path that cuts through an obstacle, or ends elsewhere, fails the planner gate."""
    from formulations import gate
    from formulations.core.errors import MethodError
    from formulations.paths.graph import PathResult

    scen, _ = small_path
    grid = scen.grid
    spec = registry.get("planner", "exact")
    free = np.argwhere(~grid.blocked)
    start, goal = tuple(free[0]), tuple(free[-1])
    good = spec.entry(grid, start, goal)
    assert good.R == pytest.approx(gate.vet_path(spec, grid, start, goal, good).R, rel=1e-12)
    blocked = np.argwhere(grid.blocked)[0]
    through = np.vstack([good.path[0], grid.centre(blocked), good.path[-1]])
    for path, why in ((through, "blocked cell"), (good.path[:-1], "is not in cell")):
        bad = PathResult(planner="x", status="feasible", R=1.0, length=1.0, turns=0, path=path, lower_bound=None,
                         solve_time_s=0.0)
        with pytest.raises(MethodError, match=why):
            gate.vet_path(spec, grid, start, goal, bad)


# ---------------------------------------------------------------------------------------
# Broken entry points: one warning naming the distribution, only that method fails
# ---------------------------------------------------------------------------------------


def test_broken_entry_points_are_warnings_and_the_rest_works(broken_site, small_path, capsys):
    _, path = small_path
    code, out, err = run_cli("solve", path, "--method", "ran", "--seed", "1", "--json")
    assert code == 0 and json.loads(out)["status"] == "feasible"
    warned = [line for line in err.splitlines() if "warning" in line]
    assert len(warned) == len(BROKEN_ENTRY_POINTS), err
    for name in BROKEN_ENTRY_POINTS:
        assert sum(f"entry point '{name}'" in w and "'advx-pkg'" in w for w in warned) == 1, err
    assert "advx_raises" in registry.names("assignment")  # the working entry point of the same distribution


@pytest.mark.parametrize("name", sorted(BROKEN_ENTRY_POINTS))
def test_asking_for_a_broken_entry_point_names_the_reason(broken_site, small_path, capsys, name):
    _, path = small_path
    code, out, err = run_cli("solve", path, "--method", name)
    assert code == 2 and out == ""
    error = [line for line in err.splitlines() if line.startswith("uavfog: error:")]
    assert len(error) == 1 and f"'{name}'" in error[0] and "broken" in error[0] and "advx-pkg" in error[0], err


@pytest.mark.parametrize("argv", [["--help"], ["scenario", "--preset", "small", "--seed", "1", "--out", "{tmp}/s.json"]])
def test_help_and_scenario_survive_broken_entry_points(tmp_path, argv):
    site = _write_site(tmp_path, broken=True)
    proc = run_process("-m", "compare", *[a.format(tmp=tmp_path) for a in argv], paths=[site], timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert len([line for line in proc.stderr.splitlines() if "warning" in line]) == len(BROKEN_ENTRY_POINTS)


# ---------------------------------------------------------------------------------------
# Parameters at the ends of their documented ranges
# ---------------------------------------------------------------------------------------


def _edge_values():
    """Every numeric parameter at each end of its range (a tiny positive for an open 0)."""
    for name, r in sc.RANGES.items():
        if r.choices:
            continue
        for v in (1e-300 if r.lo_open and r.lo == 0 else r.lo, r.hi):
            yield name, v


def test_no_parameter_end_makes_a_nan():
    """Each parameter alone at either end of its range (rotary constants under the rotary
    model): the scenario is generated or refused with an InputError, and then the
    all-local decision (always feasible) has a finite-or-inf, never NaN, objective and a
    feasible verdict, and the flight terms of 0 and 3 slots are never NaN (0 of 0 slots)."""
    import warnings

    from formulations.core.errors import InputError
    from formulations.core.feasibility import all_local
    from formulations.core.flight import flight_energy

    rotary = {"P0", "P_i", "U_tip", "v0_hover", "d0", "rho_air", "rotor_solidity", "rotor_area"}
    checked = 0
    for name, value in _edge_values():
        over = {name: value, **({"flight_model": "rotary"} if name in rotary else {})}
        try:
            scen = sc.generate(sc.preset_params("small", over), 1, preset="small")
        except InputError:
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            ev = evaluate(scen, all_local(scen))
            f0, f3 = flight_energy(scen.params, 0), flight_energy(scen.params, 3)
        assert bool(ev.feasible) and not np.isnan(float(ev.objective)), (name, value)
        assert f0 == 0.0 and not np.isnan(f3), (name, value)
        checked += 1
    assert checked > 60


def test_rotary_with_a_vanishing_tip_speed_stops_at_once(tmp_path, capsys):
    """U_tip = 1e-200: E_u is inf, so flying is never worth it: the mission stops at slot 0
    with L = S there (it exited 3 "no feasible assignment" on NaN)."""
    scen = sc.generate(sc.preset_params("small", {"flight_model": "rotary", "U_tip": 1e-200}), 1, preset="small")
    path = tmp_path / "rotary.json"
    sc.save(scen, path)
    code, out, err = run_cli("mission", path, "--assign", "ran", "--seed", "1", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert res["t_stop"] == 0 and res["flight_energy"] == 0.0 and res["L"] == pytest.approx(res["S_at_stop"])


@pytest.mark.parametrize("sigma", [1e7, 1e-300])
def test_clustered_mds_at_the_ends_of_cluster_sigma(sigma):
    """Every MD of a clustered layout lies in the square and in a free cell, at both ends."""
    scen = sc.generate(sc.preset_params("small", {"md_layout": "clustered", "cluster_sigma": sigma}), 1, preset="small")
    S = scen.params.S
    assert np.all((scen.mds >= 0) & (scen.mds < S))
    assert np.all(scen.grid.is_free(scen.grid.cell_of(scen.mds)))


def test_truncated_normal_is_the_conditional_normal():
    """The clustered sampler's fallback: moments of the standard normal truncated to [2, 3]
    (a known closed form) and a tail so deep its CDF underflows (its nearest end)."""
    from scipy.stats import truncnorm

    from formulations.core.scenario import _truncated_normal

    z = _truncated_normal(np.random.default_rng(0), np.array([2.0, -3.0]), np.array([3.0, -2.0]), (200_000, 2))
    assert z[:, 0].mean() == pytest.approx(truncnorm.mean(2, 3), abs=5e-3)
    assert z[:, 1].mean() == pytest.approx(truncnorm.mean(-3, -2), abs=5e-3)
    deep = _truncated_normal(np.random.default_rng(0), np.array([60.0]), np.array([61.0]), (3, 1))
    assert np.all(deep == 60.0)


def test_same_seed_comparison_takes_nan_for_nan():
    from compare.testing import _first_difference

    assert _first_difference({"x": [float("nan")]}, {"x": [float("nan")]}) is None
    assert _first_difference({"x": [1.0]}, {"x": [float("nan")]}) is not None


# ---------------------------------------------------------------------------------------
# Inputs: maps, results stores, --jobs, the Euclidean planner's trivial case
# ---------------------------------------------------------------------------------------


def _map(tmp_path, header: str, rows: list[str]) -> Path:
    path = tmp_path / "m.map"
    path.write_text(header + "map\n" + "".join(r + "\n" for r in rows))
    return path


@pytest.mark.parametrize("header,rows,reason", [
    ("type octile\nheight 3\nwidth 3\n", ["...", ".@.", "..."], "3000 obstacles do not fit in a 3x3 grid"),
    ("type hex\nheight 3\nwidth 3\n", ["...", "...", "..."], "map type 'hex' is not supported"),
    ("type octile\nheight -3\nwidth 3\n", [], "height must be a positive integer, got -3"),
])
def test_scenario_refuses_a_map_at_write_time(tmp_path, capsys, header, rows, reason):
    out = tmp_path / "s.json"
    code, stdout, err = run_cli("scenario", "--preset", "paper", "--seed", "1", "--map", _map(tmp_path, header, rows),
                              "--out", out)
    assert code == 2 and stdout == "" and not out.exists()
    assert reason in _one_error_line(err)


def _store_with_a_bad_page(path: Path) -> None:
    from compare.store import Store

    with Store(path) as store:
        for i in range(300):
            store.add(f"k{i:04d}", "solve", "pso", {"pad": "x" * 200}, {"o": i}, 0.1)
    db = sqlite3.connect(path)
    page = db.execute("PRAGMA page_size").fetchone()[0]
    db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    db.close()
    data = bytearray(path.read_bytes())
    data[2 * page: 2 * page + 64] = b"\xff" * 64  # a table page; the file header (page 1) intact
    path.write_bytes(bytes(data))
    assert data[:16] == b"SQLite format 3\x00"


def test_a_store_with_one_corrupt_page_is_a_one_line_input_error(tmp_path, capsys):
    db = tmp_path / "results.sqlite"
    _store_with_a_bad_page(db)
    code, out, err = run_cli("reproduce", "--tiny", "--only", "gap", "--no-report", "--db", db, "--out", tmp_path / "r")
    assert code == 2 and out == ""
    assert str(db) in _one_error_line(err)


def test_jobs_beyond_the_cap_are_refused(tmp_path, capsys):
    from formulations.core.jobs import max_jobs

    code, out, err = run_cli("reproduce", "--tiny", "--jobs", 10**9, "--out", tmp_path)
    assert code == 2 and out == ""
    assert f"[1, {max_jobs()}]" in _one_error_line(err)


def test_euclid_with_start_equal_goal_is_optimal_at_zero(tmp_path, capsys):
    path = _map(tmp_path, "type octile\nheight 3\nwidth 3\n", ["...", ".@.", "..."])
    code, out, err = run_cli("plan", path, "--planner", "euclid", "--from", "0,0", "--to", "0,0", "--json")
    assert code == 0, err
    res = json.loads(out)
    assert (res["status"], res["R"], res["lower_bound"], res["path"]) == ("optimal", 0.0, 0.0, [[0.5, 0.5]])


# ---------------------------------------------------------------------------------------
# Limits on large inputs (wall clock: slow)
# ---------------------------------------------------------------------------------------


def test_a_set_up_that_cannot_fit_is_refused_before_it_starts():
    """relax at 3,000 MDs with a limit far below its measured set-up: one InputError, raised
    after timing a 256-task sample (not after the set-up)."""
    from formulations.core.errors import InputError

    scen = sc.generate(sc.preset_params("paper", {"K": 3000, "R_comm": 8000.0}), 1, preset="paper")
    spec = registry.get("assignment", "relax")
    with pytest.raises(InputError, match="cannot hold the set-up"):
        spec.entry(scen, settings=spec.make_settings(time_limit=1e-3), rng=0)


@pytest.fixture(scope="module")
def k100k():
    return sc.generate(sc.preset_params("paper", {"K": 100_000}), 1, preset="paper")


@pytest.mark.slow
@pytest.mark.parametrize("method", ["ga", "pso", "ca", "relax", "exact", "nlp", "best"])
def test_every_method_at_100000_mds_keeps_a_5_s_limit(k100k, method):
    """A 5 s limit at K = 100,000 (70,000 tasks) bounds the whole call, set-up and gate
    included, within the limit + 2 s: an answer with status time_limit (certified by the
    gate), or a one-line refusal up front when the set-up cannot fit (InputError).
    (Reading the 9 MB scenario and printing a 70,000-task decision are the CLI's, not the
    method's.)"""
    from formulations.core.errors import InputError

    spec = registry.get("assignment", method)
    started = time.perf_counter()
    try:
        res = spec.entry(k100k, settings=spec.make_settings(time_limit=5.0), rng=0)
        assert res.status in ("time_limit", "feasible", "bound", "optimal")
    except InputError as exc:
        assert "cannot hold the set-up" in str(exc)
    assert time.perf_counter() - started <= 5 + 2, method


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["bitstar", "rrtstar", "informedrrtstar"])
def test_ompl_keeps_its_limit_on_a_1024_map_corner_to_corner(planner):
    """BIT* at --time-limit 2 on Boston_0_1024 ran 15.8 s (its post-processing ignored the
    deadline); every planner now ends within the limit + 2 s."""
    from formulations.core.grid import load_movingai
    from formulations.data import movingai_dir

    grid = load_movingai(movingai_dir() / "Boston_0_1024.map")
    spec = registry.get("planner", "ompl")
    for seed in range(3):
        started = time.perf_counter()
        res = spec.entry(grid, (0, 0), (1023, 1023), settings=spec.make_settings({"planner": planner}, time_limit=2.0),
                         rng=seed)
        assert time.perf_counter() - started <= 4.0, (planner, seed)
        assert res.status in ("time_limit", "feasible")


@pytest.fixture(scope="module")
def limited_inputs(tmp_path_factory):
    """The paper batch of seed 3 at K = 5,000 MDs (3,573 tasks) and the Boston map, with
    every kernel compiled (a cold compile cannot be cut)."""
    from formulations.data import movingai_map

    folder = tmp_path_factory.mktemp("limited")
    paths = {"k5000": folder / "k5000.json", "boston": movingai_map("Boston_0_256")}
    sc.save(sc.generate(sc.preset_params("paper", {"K": 5000}), 3, preset="paper"), paths["k5000"])
    assert run_process("-m", "compare", "cache", "--warm", timeout=600).returncode == 0
    return paths


#: Commands whose uncut runs take several times their --time-limit (a K = 5,000 stop
#: search; an ACO iteration of about 20 s at the lowest heuristic weight; 200 iterations at
#: the largest pheromone and exponent; 100 extra NLP starts on 3,573 tasks), as (argv,
#: limit, whether an answer is sure): a mission whose method cannot set up within the time
#: left has no answer (exit 2, one line saying so); a plan cut before it found a path
#: answers an empty one.
LIMITED_CALLS = {
    "tdo": (["mission", "{k5000}", "--method", "tdo", "--seed", "1"], 10.0, True),
    "best": (["mission", "{k5000}", "--assign", "best", "--seed", "1"], 5.0, False),
    "ours": (["mission", "{k5000}", "--method", "ours", "--seed", "1"], 10.0, False),
    "aco pheromone": (["plan", "{boston}", "--planner", "aco", "--from", "4,4", "--to", "200,200", "--option", "ph0=1e6",
                       "--option", "alpha=10"], 8.0, True),
    "aco heuristic": (["plan", "{boston}", "--planner", "aco", "--from", "4,4", "--to", "200,200", "--option",
                       "heuristic_weight=1"], 8.0, True),
    "nlp starts": (["solve", "{k5000}", "--method", "nlp", "--option", "extra_starts=100"], 8.0, True),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(LIMITED_CALLS))
def test_a_limited_process_ends_within_its_limit_plus_a_second(limited_inputs, name):
    """The process's wall clock, start-up and exit included, within the limit plus 1 s: the
    best answer so far with status ``time_limit``, or (where no answer is sure) the one-line
    refusal of a call whose time ran out before it had one."""
    argv, limit, sure = LIMITED_CALLS[name]
    argv = [a.format(**limited_inputs) for a in argv]
    started = time.monotonic()
    proc = run_process("-m", "compare", *argv, "--time-limit", limit, "--json", timeout=600)
    wall = time.monotonic() - started
    assert wall <= limit + 1.0, f"{name}: {wall:.2f} s for a {limit:g} s limit (load {os.getloadavg()[0]:.1f})"
    if proc.returncode == 0:
        assert json.loads(proc.stdout)["status"] == "time_limit", name
    else:
        assert not sure and proc.returncode == 2, (name, proc.stderr)
        assert "has no answer" in _one_error_line(proc.stderr) or "cannot hold the set-up" in proc.stderr, proc.stderr


def test_a_plugins_wrong_answers_never_reach_the_gap_figure(bad_site, tmp_path, capsys):
    """``reproduce --extra-method`` with a plug-in that reports 10x below the model: its
    runs fail the gate (recorded as failed, exit 1), none is drawn, and no gap is negative
    (it drew -81.7 %)."""
    import csv

    out = tmp_path / "gap"
    code, _, err = run_cli("reproduce", "--tiny", "--only", "gap", "--no-report", "--methods", "ca",
                         "--extra-method", "advx_low_objective", "--out", out, "--json")
    assert code == 1 and "advx_low_objective" in err
    with open(out / "fig_gap.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {r["method"] for r in rows} == {"ca"}
    assert all(float(r["gap"]) >= 0 for r in rows)


# ---------------------------------------------------------------------------------------
# Limits of the whole process: what the CLI spends before the method, and how fast it reads
# ---------------------------------------------------------------------------------------


def test_the_method_gets_what_is_left_of_the_limit():
    """``Deadline.left``: the limit less the time since ``since``; nothing left (or less
    than nothing) is one InputError naming the input; no limit, no arithmetic."""
    from formulations.core.deadline import Deadline
    from formulations.core.errors import InputError

    now = time.monotonic()
    left = Deadline(5.0, since=now - 3.0).left("--time-limit")
    assert 2.0 - (time.monotonic() - now) - 1e-9 <= left <= 2.0
    assert Deadline(None, since=now - 100.0).left("--time-limit") is None
    for spent in (5.0, 6.0):
        with pytest.raises(InputError, match="^--time-limit: the 5 s were spent before the method could start"):
            Deadline(5.0, since=now - spent).left("--time-limit")


def test_the_limit_starts_when_the_process_started():
    """In a fresh process, ``process_start`` lies before the first line of the program ran
    (the interpreter's start-up counts against a limit) and not before the parent started it."""
    code = ("import time; first = time.monotonic()\n"
            "from compare.cli import process_start\n"
            "print(first - process_start())")
    launched = time.monotonic()
    proc = run_process("-c", code, ok=True)
    assert 0.0 <= float(proc.stdout) <= time.monotonic() - launched


class _Int(int):
    """A JSON integer of another type than the parser's: the bulk checks leave it to the
    entry-by-entry ones, which accept it."""


class _Float(float):
    """A JSON number of another type than the parser's (see ``_Int``)."""


def _retyped(value):
    """``value`` with every int and float replaced by ``_Int``/``_Float`` (bools kept)."""
    if isinstance(value, dict):
        return {k: _retyped(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_retyped(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    return _Int(value) if isinstance(value, int) else _Float(value)


SCENARIO_FIELDS = ("mds", "uav_start", "task_md", "s", "o", "c")


@pytest.mark.parametrize("preset", ["small", "paper"])
def test_the_bulk_load_is_the_entry_by_entry_load(preset):
    """The bulk checks of mds, obstacles and tasks (the parser's own types) and the
    entry-by-entry ones (any other number type) give the same scenario, field by field,
    and both give back the generated one (round trip)."""
    scen = sc.generate(sc.preset_params(preset), 3, preset=preset)
    obj = json.loads(sc.dumps(scen))
    bulk, by_entry = sc.from_json_dict(obj), sc.from_json_dict(_retyped(obj))
    for other in (by_entry, scen):
        assert other.params == bulk.params and (other.preset, other.seed) == (bulk.preset, bulk.seed)
        assert np.array_equal(other.grid.blocked, bulk.grid.blocked)
        for name in SCENARIO_FIELDS:
            mine, theirs = getattr(bulk, name), getattr(other, name)
            assert mine.dtype == theirs.dtype and np.array_equal(mine, theirs), name


#: A bad entry that is not the first one, and the one line naming it (docs/interface.md).
BAD_ENTRIES = [
    (lambda o: o["mds"][1].__setitem__(0, True), "mds[1]: must be a pair of numbers [x, y] in metres"),
    (lambda o: o["mds"][2].__setitem__(1, 2000.0), "mds[2]: point [{x}, 2000.0] outside the area [0, 2000)^2"),
    (lambda o: o["obstacles"][3].__setitem__(0, 1.0), "obstacles[3]: must be a pair of integers [col, row]"),
    (lambda o: o["obstacles"][4].__setitem__(1, 20), "obstacles[4]: cell [{c}, 20] outside the 20x20 grid"),
    (lambda o: o["obstacles"].append(list(o["obstacles"][0])), "obstacles: a cell is listed twice"),
    (lambda o: o["tasks"][2].__setitem__("md", 3), "tasks[2].md: MD 3 does not exist (K = 3)"),
    (lambda o: o["tasks"][2].__setitem__("md", 10**30), f"tasks[2].md: MD {10**30} does not exist (K = 3)"),
    (lambda o: o["tasks"][1].__setitem__("s", 0), "tasks[1].s: must be in (0, 1e15], got 0"),
    (lambda o: o["tasks"][1].__setitem__("o", "1"), "tasks[1].o: must be a finite number, got '1'"),
    (lambda o: o["tasks"][1].pop("c"), "tasks[1].c: missing field"),
    (lambda o: o["tasks"].__setitem__(1, [1, 2]), "tasks[1]: must be an object with md, s, o, c"),
]


@pytest.mark.parametrize("case", range(len(BAD_ENTRIES)))
def test_a_bad_entry_is_named_as_before(case):
    scen = sc.generate(sc.preset_params("small"), 1, preset="small")
    obj = json.loads(sc.dumps(scen))
    obj["tasks"] = obj["tasks"] * 2  # at least 3 tasks, so the bad one is not the first
    from formulations.core.errors import InputError

    mutate, message = BAD_ENTRIES[case]
    mutate(obj)
    expected = message.format(x=obj["mds"][2][0], c=obj["obstacles"][4][0])
    with pytest.raises(InputError) as info:
        sc.from_json_dict(obj)
    assert str(info.value) == expected


def test_a_file_not_read_within_its_limit_is_refused_naming_it(small_path):
    """``load(path, time_limit=)``: past the limit while parsing, one InputError naming the
    file and the limit; within it, the same scenario as without one."""
    from formulations.core.deadline import OutOfTime

    scen, path = small_path
    with pytest.raises(OutOfTime, match=f"^{path}: the scenario could not be read within 1e-09 s$"):
        sc.load(path, time_limit=1e-9)
    assert sc.dumps(sc.load(path, time_limit=600.0)) == sc.dumps(scen)


def _json_value_by_element(obj):
    """The element-by-element conversion ``json_value`` replaced, as the oracle."""
    if isinstance(obj, np.ndarray):
        return _json_value_by_element(obj.tolist())
    if isinstance(obj, np.generic):
        return _json_value_by_element(obj.item())
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _json_value_by_element(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_value_by_element(v) for v in obj]
    return obj


def test_json_value_in_bulk_is_the_element_by_element_value():
    from formulations.core.result import json_value

    rng = np.random.default_rng(0)
    floats = rng.normal(size=(6, 5))
    floats[rng.random(floats.shape) < 0.3] = np.inf
    floats[0, 0], floats[1, 2] = np.nan, -np.inf
    cases = [floats, floats[0], floats.astype(np.float32), rng.integers(-5, 5, size=(3, 4)), rng.random(4) < 0.5,
             floats.tolist(), floats[0].tolist(), [1, 2.5, "a", None, True, np.inf], (1.5, -np.inf), [np.float64(2.0)],
             {"a": floats[1], 3: [np.int64(4), float("nan")]}, np.zeros((0, 3)), [], np.array(["x", "y"])]
    for case in cases:
        assert json.dumps(json_value(case)) == json.dumps(_json_value_by_element(case))


def _random_map(seed: int, side: int = 48):
    """A seeded random obstacle grid (a fresh object: no cached graphs) with two far free cells."""
    from formulations.core.grid import Grid

    blocked = np.random.default_rng(seed).random((side, side)) < 0.2
    blocked[:2, :2] = blocked[-2:, -2:] = False
    return Grid(blocked, 1.0), (0, 0), (side - 1, side - 1)


def test_exact_cut_before_the_heading_search_returns_the_octile_path(monkeypatch):
    """A heading search predicted not to fit: the octile-optimal path, status time_limit,
    certified by the gate, and never better than the R optimum of the same call unlimited."""
    from formulations.paths import exact
    from formulations.paths.graph import cell_centres, score

    grid, start, goal = _random_map(1)
    spec = registry.get("planner", "exact")
    best = spec.entry(grid, start, goal, settings=spec.make_settings())
    monkeypatch.setattr(exact, "HEADING_COST", 1e12)
    cut = spec.entry(grid, start, goal, settings=spec.make_settings(time_limit=60.0))
    octile = score(grid, cell_centres(grid, exact.octile_path(grid, start, goal)), 2.0)
    assert best.status == "optimal" and cut.status == "time_limit"
    assert cut.R == pytest.approx(octile.R) and cut.R >= best.R - 1e-9


def test_euclid_cut_by_its_limit_is_the_straight_line_bound():
    """The graph build cut by the deadline: the straight-line distance between the cell
    centres, status time_limit, no path; a valid bound (below the full one), and nothing cached."""
    from formulations.paths import euclid

    spec = registry.get("planner", "euclid")
    spec.entry(*_random_map(2), settings=spec.make_settings())  # the kernels compiled in this process
    grid, start, goal = _random_map(3)
    cut = spec.entry(grid, start, goal, settings=spec.make_settings(time_limit=1e-9))
    assert grid not in euclid._GRAPHS
    full = spec.entry(grid, start, goal, settings=spec.make_settings())
    assert (cut.status, cut.R, len(cut.path)) == ("time_limit", None, 0)
    assert cut.lower_bound == pytest.approx(np.hypot(goal[0] - start[0], goal[1] - start[1]))
    assert cut.lower_bound <= full.lower_bound + 1e-9


def test_a_kernel_that_must_compile_first_is_refused_under_a_short_limit(monkeypatch):
    """Compiling cannot be cut: below the compile time, kernels not cached are refused up
    front naming the planner; a long enough limit, no limit or cached kernels are not."""
    from formulations.core import cache
    from formulations.core.errors import InputError
    from formulations.paths import exact

    exact.octile_path(*_random_map(4))  # compiled in this process
    assert cache.kernels_cached(exact._astar)
    cache.refuse_unless_compiled("exact", 1.0, exact.COMPILE_S, exact._astar)
    monkeypatch.setattr(cache, "kernels_cached", lambda *kernels: False)
    cache.refuse_unless_compiled("exact", None, exact.COMPILE_S, exact._astar)
    cache.refuse_unless_compiled("exact", exact.COMPILE_S, exact.COMPILE_S, exact._astar)
    with pytest.raises(InputError, match="^exact: --time-limit 1 s cannot hold compiling its kernels"):
        cache.refuse_unless_compiled("exact", 1.0, exact.COMPILE_S, exact._astar)


# ---------------------------------------------------------------------------------------
# Whole processes under --time-limit on large inputs (wall clock: slow; the assert leaves
# 4 s of slack for a loaded machine, the documented bound is 2 s: docs/interface.md)
# ---------------------------------------------------------------------------------------

SLACK_S = 4.0


def _timed(argv, **env) -> tuple[subprocess.CompletedProcess, float]:
    started = time.monotonic()
    proc = run_process("-m", "compare", *argv, env=env, timeout=600)
    return proc, time.monotonic() - started


def _answer_or_refusal(proc: subprocess.CompletedProcess, as_json: bool, statuses) -> None:
    """Exit 0 with a status of ``statuses``, or exit 2 with one error line."""
    if proc.returncode == 2:
        assert proc.stdout == "" and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
        return
    assert proc.returncode == 0, proc.stderr
    status = json.loads(proc.stdout)["status"] if as_json else \
        next(line.split()[1] for line in proc.stdout.splitlines() if line.startswith("status"))
    assert status in statuses, proc.stdout[:500]


@pytest.fixture(scope="module")
def k100k_file(k100k, tmp_path_factory):
    path = tmp_path_factory.mktemp("k100k") / "k100k.json"
    sc.save(k100k, path)
    return path


@pytest.mark.slow
@pytest.mark.parametrize("as_json", [False, True], ids=["text", "json"])
@pytest.mark.parametrize("method", ["ga", "pso", "ca", "relax", "exact", "nlp", "best", "ran"])
def test_a_solve_process_keeps_a_5_s_limit_at_100000_mds(k100k_file, method, as_json):
    """``uavfog solve`` at K = 100,000 (70,000 tasks), --time-limit 5, as a whole process:
    start-up, reading 9 MB and printing the decision included (they took 14 s and 8 s)."""
    proc, wall = _timed(["solve", k100k_file, "--method", method, "--time-limit", 5, "--seed", 1,
                         *(["--json"] if as_json else [])])
    assert wall <= 5 + SLACK_S, (method, wall)
    _answer_or_refusal(proc, as_json, ("time_limit", "feasible", "bound", "optimal"))


@pytest.mark.slow
@pytest.mark.parametrize("as_json", [False, True], ids=["text", "json"])
def test_a_mission_process_keeps_a_5_s_limit_at_100000_mds(k100k_file, as_json):
    """The default mission at K = 100,000 ran 50-80 s and 22 GB (the links of 6,176 slots
    in one call)."""
    proc, wall = _timed(["mission", k100k_file, "--time-limit", 5, "--seed", 1, *(["--json"] if as_json else [])])
    assert wall <= 5 + SLACK_S, wall
    _answer_or_refusal(proc, as_json, ("time_limit", "feasible", "optimal"))


@pytest.mark.slow
def test_a_file_of_2_5_million_tasks_is_refused_within_the_limit(k100k, tmp_path):
    """pso on 2.5 M tasks (a 200 MB file; reading it alone takes 15 s or more): one line,
    exit 2, within the limit (it ran past 60 s)."""
    obj = sc.to_json_dict(k100k)
    obj["tasks"] = obj["tasks"] * 36
    path = tmp_path / "big.json"
    path.write_text(json.dumps(obj))
    proc, wall = _timed(["solve", path, "--method", "pso", "--time-limit", 5, "--seed", 1])
    assert wall <= 5 + SLACK_S, wall
    assert proc.returncode == 2 and "could not be read within" in _one_error_line(proc.stderr)


@pytest.mark.slow
@pytest.mark.parametrize("limit", [2, 5])
@pytest.mark.parametrize("planner", ["exact", "euclid", "aco"])
def test_a_plan_process_keeps_its_limit_on_a_1024_map_corner_to_corner(planner, limit, tmp_path):
    """Boston_0_1024 corner to corner with a cold map cache (``UAVFOG_CACHE_DIR`` empty;
    numba's kernels where they are, ``NUMBA_CACHE_DIR``): the answer so far (status
    time_limit), the full answer, or a one-line refusal up front (kernels to compile)."""
    from formulations.core import cache
    from formulations.data import movingai_dir

    numba_dir = os.environ.get("NUMBA_CACHE_DIR") or str(cache.cache_root() / "numba")
    proc, wall = _timed(["plan", movingai_dir() / "Boston_0_1024.map", "--planner", planner, "--from", "0,0",
                         "--to", "1023,1023", "--time-limit", limit, "--seed", 1, "--json"],
                        UAVFOG_CACHE_DIR=str(tmp_path), NUMBA_CACHE_DIR=numba_dir)
    assert wall <= limit + SLACK_S, (planner, limit, wall)
    _answer_or_refusal(proc, True, ("time_limit", "optimal", "feasible", "bound"))
