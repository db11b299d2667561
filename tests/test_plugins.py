"""Outside methods (docs/plugins.md): the ``uavfog.methods`` entry-point group for real, and
the failure messages of ``compare.testing`` on methods that are wrong by construction."""

from __future__ import annotations

import csv
import json
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

import compare.testing as t
from compare.cli import main as cli_main
from formulations import registry
from formulations.assignment import best
from formulations.core import scenario as sc
from formulations.core.model import MD, Decision, evaluate, links
from formulations.core.result import SolveResult
from heuristics.assignment import ran
from tests.support import installed_package, run_process


# ---------------------------------------------------------------------------------------
# A distribution on disk declaring [uavfog.methods], found through importlib.metadata
# ---------------------------------------------------------------------------------------

TOY_MODULE = '''
"""All tasks local, every MD at its maximum frequency: feasible by construction."""
from dataclasses import dataclass

import numpy as np

from formulations.core.model import Decision, links
from formulations.core.result import SolveResult, certified, make_rng
from formulations.registry import MethodSpec


@dataclass(frozen=True, kw_only=True)
class ToySettings:
    pass


def solve(scenario, *, at=None, settings=None, rng=None, callback=None):
    _, seed = make_rng(rng)
    link = links(scenario, at)
    n, K, p = scenario.n_tasks, scenario.K, scenario.params
    decision = Decision(site=np.zeros(n, dtype=int), channels=np.zeros(n), p_md=np.zeros(K),
                        f_md=np.full(K, p.f_md_max), p_uav=np.zeros(n), f_uav=np.zeros(n))
    objective, feasible = certified(scenario, decision, link)
    return SolveResult(method="byo_toy", status="feasible" if feasible else "error", objective=objective,
                       decision=decision, seed=seed, at=tuple(link.q.tolist()))


SPEC = MethodSpec(name="byo_toy", kind="assignment", module="byo_toy_pkg.toy", settings="ToySettings")


def more_specs():
    return (MethodSpec(name="byo_toy_b", kind="assignment", module="byo_toy_pkg.toy", settings="ToySettings"),)
'''

ENTRY_POINTS = """\
[uavfog.methods]
toy = byo_toy_pkg.toy:SPEC
more = byo_toy_pkg.toy:more_specs
"""


@pytest.fixture
def toy_site(tmp_path, monkeypatch):
    """A site directory holding package ``byo_toy_pkg`` and its ``.dist-info`` (METADATA and
    entry_points.txt), on sys.path, with the registry's entry points to be read afresh."""
    site = installed_package(tmp_path / "site", "byo_toy_pkg", {"toy": textwrap.dedent(TOY_MODULE)}, "byo-toy-pkg",
                             entry_points=ENTRY_POINTS)
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setattr(registry, "_ENTRY_POINTS_LOADED", False)
    yield site
    for name in ("byo_toy", "byo_toy_b"):
        registry.unregister("assignment", name)
    for name in [m for m in sys.modules if m.startswith("byo_toy_pkg")]:
        del sys.modules[name]


@pytest.fixture
def small_file(tmp_path):
    scen = t.make_scenario("small", 1)
    path = tmp_path / "s.json"
    sc.save(scen, path)
    return scen, path


def _all_local_check(scen, out):
    """The toy's answer: every task local, and its objective is the model's."""
    assert out["method"] == "byo_toy" and out["status"] == "feasible"
    assert out["decision"]["site"] == ["MD"] * scen.n_tasks
    decision = Decision(site=np.full(scen.n_tasks, MD), channels=np.zeros(scen.n_tasks), p_md=np.zeros(scen.K),
                        f_md=np.full(scen.K, scen.params.f_md_max), p_uav=np.zeros(scen.n_tasks), f_uav=np.zeros(scen.n_tasks))
    assert out["objective"] == pytest.approx(float(evaluate(scen, decision).objective), rel=1e-12)


def test_entry_point_methods_are_registered(toy_site):
    assert {"byo_toy", "byo_toy_b"} <= set(registry.names("assignment"))
    assert registry.get("assignment", "byo_toy").module == "byo_toy_pkg.toy"


def test_solve_finds_entry_point_method_in_process(toy_site, small_file, capsys):
    scen, path = small_file
    assert cli_main(["solve", str(path), "--method", "byo_toy", "--seed", "1", "--json"]) == 0
    _all_local_check(scen, json.loads(capsys.readouterr().out))


def test_solve_finds_entry_point_method_in_subprocess(toy_site, small_file):
    scen, path = small_file
    proc = run_process("-m", "compare", "solve", path, "--method", "byo_toy_b", "--json", paths=[toy_site])
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    out["method"] = "byo_toy"  # the second spec names the same module, whose result says byo_toy
    _all_local_check(scen, out)


def test_mission_assigns_with_entry_point_method(toy_site, small_file, capsys):
    scen, path = small_file
    assert cli_main(["mission", str(path), "--assign", "byo_toy", "--stop", "end", "--seed", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["assign"] == "byo_toy" and out["status"] == "feasible" and out["t_stop"] == out["T_end"]
    assert out["decision"]["site"] == ["MD"] * scen.n_tasks
    assert out["L"] == pytest.approx(out["S_at_stop"] + out["flight_energy"], rel=1e-12)


def test_gap_figure_includes_entry_point_method(toy_site, tmp_path, capsys):
    out = tmp_path / "gap"
    argv = ["reproduce", "--tiny", "--only", "gap", "--no-report", "--methods", "ca", "--extra-method", "byo_toy",
            "--out", str(out), "--json"]
    assert cli_main(argv) == 0
    assert json.loads(capsys.readouterr().out)["figures"]["gap"] == "ok"
    with open(out / "fig_gap.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["method"] for r in rows} == {"ca", "byo_toy"}
    for r in rows:
        S, lb, gap = float(r["objective"]), float(r["lower_bound"]), float(r["gap"])
        assert S >= lb * (1 - 1e-7) and gap == pytest.approx((S - lb) / lb)
    bound = {r["run"]: r["lower_bound"] for r in rows if r["method"] == "ca"}
    assert all(r["lower_bound"] == bound[r["run"]] for r in rows)  # one bound per scenario
    assert (out / "fig_gap.png").stat().st_size > 0


def test_unknown_extra_method_is_a_one_line_input_error(tmp_path, capsys):
    assert cli_main(["reproduce", "--tiny", "--only", "gap", "--extra-method", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--extra-method" in err and "'nope'" in err and len(err.splitlines()) == 1


def test_register_call_reaches_the_cli(small_file, capsys, monkeypatch):
    """The documented call (no entry point): a module object registered at runtime."""
    scen, path = small_file
    spec = registry.MethodSpec(name="byo_ran_alias", kind="assignment", module="heuristics.assignment.ran", settings="RanSettings")
    registry.register(spec)
    try:
        assert cli_main(["solve", str(path), "--method", "byo_ran_alias", "--seed", "4", "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
    finally:
        registry.unregister("assignment", "byo_ran_alias")
    assert out["decision"] == ran.solve(scen, rng=4).to_json()["decision"]


# ---------------------------------------------------------------------------------------
# compare.testing: failure messages on methods wrong by construction
# ---------------------------------------------------------------------------------------


def Method(name: str, solve) -> SimpleNamespace:
    """A method object for the helpers, like a module: ``__name__`` and ``solve``."""
    return SimpleNamespace(__name__=name, solve=solve)


def _everything_on_the_uav(scenario, *, at=None, settings=None, rng=None, callback=None):
    """Infeasible by construction on ``paper`` batches: every task on the UAV at ``f_uav_max``
    (more than ``F_U / f_uav_max = 5`` tasks break ``uav_cpu_budget``), task 0 with twice
    ``C_max`` channels (breaks ``channels[0]``), tasks of out-of-range MDs offloaded (``link``);
    and it claims ``feasible``."""
    p, n, K = scenario.params, scenario.n_tasks, scenario.K
    channels = np.full(n, p.C_min)
    channels[0] = 2 * p.C_max
    decision = Decision(site=np.ones(n, dtype=int), channels=channels, p_md=np.full(K, p.p_md_max),
                        f_md=np.full(K, p.f_md_max), p_uav=np.full(n, p.p_uav_max), f_uav=np.full(n, p.f_uav_max))
    objective = float(evaluate(scenario, decision, at=at).objective)
    return SolveResult(method="uav_all", status="feasible", objective=objective, decision=decision, seed=rng)


INFEASIBLE = Method("uav_all", _everything_on_the_uav)


def test_assert_feasible_names_seed_and_violated_constraints():
    scen = t.make_scenario("paper", 0)
    assert scen.n_tasks > 5
    with pytest.raises(AssertionError) as info:
        t.assert_feasible(scen, INFEASIBLE.solve(scen, rng=0))
    msg = str(info.value)
    assert "seed 0" in msg and "preset paper" in msg and "link model distance" in msg and "uav_all" in msg
    assert "uav_cpu_budget" in msg and "channels[0]" in msg
    out_of_range = np.flatnonzero(links(scen).distance[scen.task_md] > scen.params.R_comm)
    assert out_of_range.size > 0
    assert all(f"link[{k}]" in msg for k in out_of_range)
    assert "channel_budget" not in msg  # 2 C_max + (n - 1) C_min stays within N_c


def test_assert_feasible_accepts_the_cli_json_and_judges_it_the_same(small_file):
    scen, _ = small_file
    t.assert_feasible(scen, best.solve(scen, rng=0).to_json())
    paper = t.make_scenario("paper", 0)
    with pytest.raises(AssertionError, match="uav_cpu_budget"):
        t.assert_feasible(paper, INFEASIBLE.solve(paper, rng=0).to_json())


def test_assert_within_bound_stops_at_the_infeasible_seed():
    with pytest.raises(AssertionError, match=r"uav_all on seed 2 \(preset paper.*uav_cpu_budget"):
        t.assert_within_bound(INFEASIBLE, [2], 50, preset="paper", bound="relax")


def _mixed(decision: Decision, alpha: float, f_md: float) -> Decision:
    """Site fractions ``(1 - alpha) x + alpha e_MD`` (the ``partial`` variant), every MD at ``f_md``.

    With the continuous variables fixed, S is linear in the fractions (docs/model.md section
    5), and for ``alpha < 1`` the offloaded shares stay positive, so the budgets and bounds
    that held for ``decision`` still hold."""
    local = np.zeros_like(decision.fractions)
    local[..., MD] = 1.0
    return Decision(site=(1 - alpha) * decision.fractions + alpha * local, channels=decision.channels,
                    p_md=decision.p_md, f_md=np.full_like(decision.f_md, f_md), p_uav=decision.p_uav, f_uav=decision.f_uav)


def _twenty_percent_off(scenario, *, at=None, settings=None, rng=None, callback=None):
    """A decision 20 % above best's certified bound: best's decision mixed with the costly
    all-local choice at ``f_md_min``, the mixing weight solved from the model's two values."""
    ref = best.solve(scenario, at=at, rng=rng)
    slow = scenario.params.f_md_min
    s0, s1 = (float(evaluate(scenario, _mixed(ref.decision, a, slow), at=at).objective) for a in (0.0, 1.0))
    target = 1.2 * ref.lower_bound
    assert s0 < target < s1, f"construction needs S(0) < 1.2 LB < S(1): {s0}, {target}, {s1}"
    decision = _mixed(ref.decision, (target - s0) / (s1 - s0), slow)
    objective = float(evaluate(scenario, decision, at=at).objective)
    return SolveResult(method="off20", status="feasible", objective=objective, decision=decision, seed=rng,
                       at=ref.at)


OFF20 = Method("off20", _twenty_percent_off)


def test_twenty_percent_off_is_reported_with_its_gap():
    seeds = [0, 1]
    report = t.assert_within_bound(OFF20, seeds, 20.5)
    assert [r.seed for r in report.rows] == seeds
    for r in report.rows:
        scen = t.make_scenario("small", r.seed)
        assert r.lower_bound == pytest.approx(best.solve(scen, rng=r.seed).lower_bound, rel=1e-9)
        assert r.gap == pytest.approx(0.20, abs=1e-6)
    with pytest.raises(AssertionError) as info:
        t.assert_within_bound(OFF20, seeds, 19.5)
    msg = str(info.value)
    assert "off20" in msg and "2 of 2 seeds more than 19.5 %" in msg
    assert "seed 0:" in msg and "seed 1:" in msg and msg.count("gap 20.00 %") == 2


def test_a_lying_objective_is_caught():
    def flattering(scenario, *, at=None, settings=None, rng=None, callback=None):
        r = ran.solve(scenario, at=at, rng=rng)
        return SolveResult(method="flatter", status=r.status, objective=0.9 * r.objective, decision=r.decision, at=r.at)

    scen = t.make_scenario("small", 3, link_model="nlos")
    with pytest.raises(AssertionError) as info:
        t.assert_objective_reevaluated(scen, flattering(scen, rng=3))
    msg = str(info.value)
    assert "seed 3" in msg and "link model nlos" in msg and "relative difference 0.1" in msg


def test_a_method_ignoring_its_seed_is_caught():
    def unseeded(scenario, *, at=None, settings=None, rng=None, callback=None):
        return ran.solve(scenario, at=at, rng=None)

    scen = t.make_scenario("paper", 5)
    with pytest.raises(AssertionError, match=r"on seed 5 .*rng=7 twice gave different answers: decision\."):
        t.assert_same_seed_same_answer(Method("unseeded", unseeded), scen, seed=7)


@pytest.mark.parametrize("link_model", t.LINK_MODELS)
def test_builtin_methods_pass_the_helpers(link_model):
    """Positive controls: CA is feasible, re-evaluated and reproducible, and not below the bound."""
    scen = t.make_scenario("small", 2, link_model=link_model)
    result = t.solve_with("ca", scen, seed=2)
    t.assert_feasible(scen, result)
    t.assert_objective_reevaluated(scen, result)
    t.assert_same_seed_same_answer("ca", scen, seed=2, settings={"n_particles": 8})
    report = t.assert_within_bound("ca", [2], 100, link_model=link_model)
    assert report.rows[0].gap >= 0


def test_the_building_blocks_do_what_plugins_md_says():
    """docs/plugins.md's table of random_decisions, repair, all_local, allowed_sites and
    the Decision indexing a plug-in author relies on, against the model."""
    import numpy as np

    from compare.testing import make_scenario
    from formulations.core import feasibility as fz
    from formulations.core.model import Decision, evaluate, links
    from formulations.core.result import make_rng

    scen = make_scenario("paper", 1)
    link, (gen, _) = links(scen, None), make_rng(1)
    pop = fz.random_decisions(scen, link, gen, 5)
    assert pop.site.shape == (5, scen.n_tasks) and pop.p_md.shape == (5, scen.K)
    ev = evaluate(scen, pop, link=link)
    assert np.shape(ev.objective) == (5,) and bool(np.all(ev.feasible))
    assert pop[2].site.shape == (scen.n_tasks,) and pop[1:3].site.shape == (2, scen.n_tasks)
    np.testing.assert_array_equal(Decision.stack([pop[0], pop[1]]).site, pop.site[:2])
    n, K = scen.n_tasks, scen.K
    wild = Decision(site=np.full(n, 2), channels=np.full(n, 9.0), p_md=np.ones(K), f_md=np.full(K, 1e12),
                    p_uav=np.ones(n), f_uav=np.full(n, 1e12))
    kept = wild.copy()
    fixed = fz.repair(scen, link, wild, gen)
    assert bool(evaluate(scen, fixed, link=link).feasible)
    np.testing.assert_array_equal(wild.site, kept.site)  # the input is not changed
    assert bool(evaluate(scen, fz.all_local(scen), link=link).feasible)
    allowed = fz.allowed_sites(scen, link)
    assert allowed.shape == (n, 3) and allowed[:, 0].all()
    assert bool(np.all(allowed[np.arange(n), fixed.site]))
