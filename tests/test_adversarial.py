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
    info = site / "advx_pkg-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: advx-pkg\nVersion: 0.1\n")
    eps = ["[uavfog.methods]", "bad = advx_pkg.specs:SPECS"]
    if broken:
        eps += [f"{name} = {value}" for name, value in BROKEN_ENTRY_POINTS.items()]
    (info / "entry_points.txt").write_text("\n".join(eps) + "\n")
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


@pytest.mark.parametrize("argv", [["mission", "{path}", "--assign", "advx_low_objective", "--no-tdo"],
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
