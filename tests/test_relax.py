"""The relaxation and its pieces: agreement with the model, validity, solver stack."""

import cvxpy as cp
import numpy as np
import pytest

from formulations.assignment import percell, relax
from formulations.core.model import DC, MD, UAV, Decision, evaluate, links, site_costs
from formulations.core.feasibility import random_decisions
from compare.testing import make_scenario
from tests.solver_helpers import PROBLEMS, applicable_solvers, solve_with


@pytest.mark.parametrize("kind", sorted(PROBLEMS))
def test_known_problems_on_every_applicable_solver(kind):
    mixed = kind == "mixed_integer"
    for known in PROBLEMS[kind]:
        solvers = applicable_solvers(known, mixed)
        assert solvers, f"no installed solver for {known.name}"
        for name in solvers:
            status, value = solve_with(known.build(), name)
            assert status == cp.OPTIMAL, (known.name, name, status)
            assert value == pytest.approx(known.optimum, rel=known.rel_tol), (known.name, name)


def test_golden_bracket_contains_the_minimiser():
    rng = np.random.default_rng(0)
    centre = rng.uniform(-1, 3, 200)
    u, v, x = percell.golden_bracket(lambda t: np.abs(t - centre) ** 1.5, np.zeros(200), np.full(200, 2.0))
    target = np.clip(centre, 0, 2)
    assert np.all(u <= target + 1e-12) and np.all(target <= v + 1e-12)
    assert np.all(v - u < 1e-8)


def _one_hot_decision(scen, site, i, pt, k, f_uav):
    """Decision putting task i at ``site`` with the per-task optimal variables at level k."""
    n, K = scen.n_tasks, scen.K
    p_md = np.full(K, scen.params.p_md_max)
    j = scen.task_md[i]
    p_md[j] = pt.p_up[i, k] if np.isfinite(pt.p_up[i, k]) else p_md[j]
    f_md = np.full(K, scen.params.f_md_max)
    f_md[j] = pt.f_md[i]
    return Decision(site=np.full(n, site), channels=np.full(n, pt.levels[k]), p_md=p_md, f_md=f_md,
                    p_uav=np.where(np.isfinite(pt.p_down[:, k]), pt.p_down[:, k], 0.0), f_uav=f_uav)


def test_per_task_pieces_agree_with_the_model():
    scen = make_scenario("paper", 4, R_comm=8000.0)
    link = links(scen, np.array([5000.0, 5000.0]))
    pt = percell.per_task(scen, link, 40)
    eps = scen.params.eps
    _, f_uav = percell.uav_compute_min(scen)
    checked = 0
    for i in np.flatnonzero(pt.can)[:5]:
        for k in (0, 17, 40):
            costs = site_costs(scen, _one_hot_decision(scen, UAV, i, pt, k, f_uav), link)
            model = costs.delay[i] + eps * costs.energy[i]
            uav = percell.uav_compute_cost(scen, f_uav)[i]
            assert model[UAV] == pytest.approx(pt.offload_ub[i, k] + uav, rel=1e-12)
            assert model[DC] == pytest.approx(pt.offload_ub[i, k] + pt.dc[i], rel=1e-12)
            assert pt.md[i] <= model[MD] <= pt.md[i] * (1 + 1e-6)  # certified bracket is 1e-7 wide
            assert pt.offload[i, k] <= pt.offload_ub[i, k]
            checked += 1
    assert checked == 15


def test_offload_cost_is_nonincreasing_in_channels_and_powers_are_optimal():
    scen = make_scenario("paper", 5)
    link = links(scen, scen.mds[scen.task_md[0]])
    pt = percell.per_task(scen, link, 100)
    rows = np.flatnonzero(pt.can)
    assert np.all(np.diff(pt.offload_ub[rows], axis=1) <= 1e-12 * pt.offload_ub[rows, :-1])
    # no grid power beats the golden-section power (brute force over 2001 powers)
    p = scen.params
    i, k = rows[0], 50
    grid = np.linspace(p.p_md_min, p.p_md_max, 2001)
    from formulations.core.model import rate
    vals = scen.s[i] * (1 + p.eps * grid) / rate(pt.levels[k], grid, pt.gain[i], p)
    _, up_val, _ = percell._radio_min(scen.s[i], pt.gain[i], pt.levels[k], p.p_md_min, p.p_md_max, p.eps, p)
    assert up_val <= vals.min() * (1 + 1e-12)


def test_refined_price_is_a_lower_bound_and_tighter_than_the_staircase():
    scen = make_scenario("paper", 6)
    link = links(scen, scen.mds[scen.task_md[-1]])
    pt = percell.per_task(scen, link, 60)
    rows = np.flatnonzero(pt.can)
    fine = np.geomspace(scen.params.C_min, scen.params.C_max, 20001)
    for lam in (0.0, 0.05, 0.5):
        coarse, _ = percell.offload_price(pt, lam)
        refined = percell.refined_offload_price(scen, pt, lam)
        _, val = percell.offload_at(scen, pt, np.repeat(rows, len(fine)), np.tile(fine, len(rows)))
        true_min = np.min(val.reshape(len(rows), -1) + lam * fine, axis=1)
        assert np.all(coarse[rows] <= refined[rows] + 1e-12)
        assert np.all(refined[rows] <= true_min * (1 + 1e-12))


@pytest.mark.parametrize("seed", range(6))
def test_relax_bound_is_below_random_decisions_and_matches_the_solver(seed):
    scen = make_scenario("paper", seed)
    q = scen.mds[seed % scen.K]
    link = links(scen, q)
    res = relax.solve(scen, at=q)
    assert res.status == "bound" and res.objective is None
    pop = random_decisions(scen, link, np.random.default_rng(seed), 50)
    ev = evaluate(scen, pop, link=link)
    assert np.all(ev.feasible)
    assert res.lower_bound <= ev.objective.min()
    # the certified weak-duality value agrees with Clarabel's optimum of the cut model
    assert res.lower_bound == pytest.approx(res.info["solver_objective"], rel=1e-3)


def test_lower_bound_is_valid_at_any_multipliers():
    scen = make_scenario("paper", 2, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    link = links(scen, q)
    pt = percell.per_task(scen, link, 200)
    best = relax.relaxation(scen, link).bound.value
    pop = random_decisions(scen, link, np.random.default_rng(1), 100)
    floor = evaluate(scen, pop, link=link).objective.min()
    for lam in (0.0, 0.01, 0.1, 1.0, 10.0):
        for mu in (0.0, 1e-11, 1e-10, 1e-9):
            b = percell.lagrangian(scen, pt, lam, mu).value
            assert b <= floor
            assert b <= best * (1 + 1e-6)  # the solver's multipliers are (near) the best ones


def test_solver_failure_still_reports_its_valid_bound(monkeypatch):
    """A Clarabel failure (seen at eps = 0) leaves a proven bound at zero
    multipliers: status "bound", the failure in info, never "error" with exit 0."""
    scen = make_scenario("paper", 1)

    def fail(self, *a, **k):
        raise cp.error.SolverError("injected failure")

    monkeypatch.setattr(cp.Problem, "solve", fail)
    res = relax.solve(scen, at=scen.mds[0])
    assert res.status == "bound" and res.info["solver_status"].startswith("solver_error")
    link = links(scen, scen.mds[0])
    pop = random_decisions(scen, link, np.random.default_rng(0), 20)
    assert res.lower_bound <= evaluate(scen, pop, link=link).objective.min()


def test_eps_zero_bound_is_reported_and_valid():
    """The instance where Clarabel failed: paper seed 1 at eps = 0, its bound reported and valid."""
    from formulations.core import scenario as sc

    scen = sc.generate(sc.preset_params("paper"), 1, eps=0.0)
    res = relax.solve(scen)
    assert res.status == "bound"
    link = links(scen)
    pop = random_decisions(scen, link, np.random.default_rng(0), 50)
    assert res.lower_bound <= evaluate(scen, pop, link=link).objective.min()


@pytest.mark.parametrize("method, key", [("relax", "solver"), ("exact", "relax.solver"), ("best", "relax.solver")])
@pytest.mark.parametrize("solver", ["NOSUCH", "GUROBI", "HIGHS"])
def test_a_solver_that_cannot_take_the_relaxation_is_bad_input(capsys, tmp_path, method, key, solver):
    """``--option solver=NOSUCH`` (or GUROBI, not installed; or HiGHS, installed but with no
    cone support) is bad input, not a bound at zero multipliers: exit 2 in one line naming
    the installed solvers that can take the program, which do give the bound."""
    from compare.cli import main
    from formulations.core import scenario as sc

    path = tmp_path / "s.json"
    sc.save(make_scenario("small", seed=1), path)
    assert main(["solve", str(path), "--method", method, "--option", f"{key}={solver}", "--json"]) == 2
    out, err = capsys.readouterr()
    usable = relax.conic_solvers()
    assert out == "" and err.count("\n") == 1 and f"{key.split('.')[-1]}: must be" in err and repr(solver) in err
    assert f"(installed: {', '.join(usable)})" in err
    assert solver not in usable


def test_every_solver_named_as_usable_gives_a_bound_in_any_case():
    scen = make_scenario("small", seed=1)
    assert "CLARABEL" in relax.conic_solvers()
    for name in relax.conic_solvers():
        res = relax.solve(scen, settings=relax.RelaxSettings(solver=name.lower()))
        assert res.status == "bound" and res.info["solver_status"] in ("optimal", "optimal_inaccurate"), name
