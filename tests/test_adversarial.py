"""Trust nothing from outside (issue 26): plug-ins that misbehave in every way the gate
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

from compare.cli import main as cli_main
from formulations import registry
from formulations.core import scenario as sc
from formulations.core.model import MD, UAV, Decision, evaluate
from tests.support import dist_info

ROOT = Path(__file__).resolve().parents[1]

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
    site = root / "site"
    pkg = site / "advx_pkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "common.py").write_text(COMMON)
    specs = []
    for name, body in BAD_SOLVES.items():
        (pkg / f"{name}.py").write_text(
            "from advx_pkg.common import *  # noqa: F403\n\n\n"
            "def solve(scenario, *, at=None, settings=None, rng=None, callback=None):\n"
            + textwrap.indent(body, "    ") + "\n")
        caps = "frozenset({'lower_bound'})" if name in DECLARES_BOUND else "frozenset()"
        specs.append(f"    MethodSpec(name='advx_{name}', kind='assignment', module='advx_pkg.{name}', capabilities={caps}),")
    (pkg / "specs.py").write_text("from formulations.registry import MethodSpec\n\nSPECS = (\n" + "\n".join(specs) + "\n)\n")
    (pkg / "broken.py").write_text(BROKEN_MODULE)
    eps = ["[uavfog.methods]", "bad = advx_pkg.specs:SPECS"]
    if broken:
        eps += [f"{name} = {value}" for name, value in BROKEN_ENTRY_POINTS.items()]
    dist_info(site, "advx-pkg", entry_points="\n".join(eps) + "\n")
    return site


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


def _cli(argv, capsys) -> tuple[int, str, str]:
    code = cli_main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("uavfog: error: ") and "Traceback" not in err, err
    return lines[0]


def _subprocess(argv, site: Path | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    paths = [str(site)] if site else []
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([*paths, str(ROOT)])}
    return subprocess.run([sys.executable, "-m", "compare", *map(str, argv)], check=False, capture_output=True,
                          text=True, env=env, timeout=timeout)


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
    code, out, err = _cli(["solve", path, "--method", f"advx_{name}", "--json"], capsys)
    assert code == 2 and out == ""
    line = _one_error_line(err)
    assert f"'advx_{name}'" in line and GATE_FAILURES[name] in line, line


def test_an_undeclared_lower_bound_is_dropped_and_the_answer_certified(bad_site, small_path, capsys):
    scen, path = small_path
    code, out, err = _cli(["solve", path, "--method", "advx_undeclared_bound", "--json"], capsys)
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
    proc = _subprocess(["solve", path, "--method", "advx_exits"], site)
    assert proc.returncode == 2 and proc.stdout == ""
    assert "'advx_exits'" in _one_error_line(proc.stderr)


@pytest.mark.parametrize("argv", [["mission", "{path}", "--assign", "advx_low_objective", "--stop", "end"],
                                  ["mission", "{path}", "--assign", "advx_high_bound", "--method", "global"]])
def test_missions_see_only_vetted_answers(bad_site, small_path, capsys, argv):
    _, path = small_path
    code, out, err = _cli([a.format(path=path) for a in argv], capsys)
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
    code, out, err = _cli(["solve", path, "--method", "ran", "--seed", "1", "--json"], capsys)
    assert code == 0 and json.loads(out)["status"] == "feasible"
    warned = [line for line in err.splitlines() if "warning" in line]
    assert len(warned) == len(BROKEN_ENTRY_POINTS), err
    for name in BROKEN_ENTRY_POINTS:
        assert sum(f"entry point '{name}'" in w and "'advx-pkg'" in w for w in warned) == 1, err
    assert "advx_raises" in registry.names("assignment")  # the working entry point of the same distribution


@pytest.mark.parametrize("name", sorted(BROKEN_ENTRY_POINTS))
def test_asking_for_a_broken_entry_point_names_the_reason(broken_site, small_path, capsys, name):
    _, path = small_path
    code, out, err = _cli(["solve", path, "--method", name], capsys)
    assert code == 2 and out == ""
    error = [line for line in err.splitlines() if line.startswith("uavfog: error:")]
    assert len(error) == 1 and f"'{name}'" in error[0] and "broken" in error[0] and "advx-pkg" in error[0], err


@pytest.mark.parametrize("argv", [["--help"], ["scenario", "--preset", "small", "--seed", "1", "--out", "{tmp}/s.json"]])
def test_help_and_scenario_survive_broken_entry_points(tmp_path, argv):
    site = _write_site(tmp_path, broken=True)
    proc = _subprocess([a.format(tmp=tmp_path) for a in argv], site)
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
    code, out, err = _cli(["mission", path, "--assign", "ran", "--seed", "1", "--json"], capsys)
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
    code, stdout, err = _cli(["scenario", "--preset", "paper", "--seed", "1", "--map", _map(tmp_path, header, rows),
                              "--out", out], capsys)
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
    code, out, err = _cli(["reproduce", "--tiny", "--only", "gap", "--no-report", "--db", db, "--out", tmp_path / "r"],
                          capsys)
    assert code == 2 and out == ""
    assert str(db) in _one_error_line(err)


def test_jobs_beyond_the_cap_are_refused(tmp_path, capsys):
    from formulations.core.jobs import max_jobs

    code, out, err = _cli(["reproduce", "--tiny", "--jobs", 10**9, "--out", tmp_path], capsys)
    assert code == 2 and out == ""
    assert f"[1, {max_jobs()}]" in _one_error_line(err)


def test_euclid_with_start_equal_goal_is_optimal_at_zero(tmp_path, capsys):
    path = _map(tmp_path, "type octile\nheight 3\nwidth 3\n", ["...", ".@.", "..."])
    code, out, err = _cli(["plan", path, "--planner", "euclid", "--from", "0,0", "--to", "0,0", "--json"], capsys)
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


def test_a_plugins_wrong_answers_never_reach_the_gap_figure(bad_site, tmp_path, capsys):
    """``reproduce --extra-method`` with a plug-in that reports 10x below the model: its
    runs fail the gate (recorded as failed, exit 1), none is drawn, and no gap is negative
    (it drew -81.7 %)."""
    import csv

    out = tmp_path / "gap"
    code, _, err = _cli(["reproduce", "--tiny", "--only", "gap", "--no-report", "--methods", "ca",
                         "--extra-method", "advx_low_objective", "--out", out, "--json"], capsys)
    assert code == 1 and "advx_low_objective" in err
    with open(out / "fig_gap.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and {r["method"] for r in rows} == {"ca"}
    assert all(float(r["gap"]) >= 0 for r in rows)
