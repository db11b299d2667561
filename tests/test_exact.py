"""The exact MILP: brute force agreement on small batches, bounds, time limits, failures."""

import itertools

import numpy as np
import pytest

from formulations.assignment import exact, nlp, relax
from formulations.core.model import evaluate, links
from formulations.core.feasibility import allowed_sites, max_uav_tasks
from formulations.core.termination import Termination
from compare.testing import make_scenario


def _brute_force(scen, link):
    """min over every allowed site vector (each polished by the NLP) of the model objective."""
    allowed = allowed_sites(scen, link)
    best = np.inf
    for site in itertools.product(*[np.flatnonzero(a) for a in allowed]):
        site = np.array(site)
        if np.sum(site == 1) > max_uav_tasks(scen):
            continue
        rep = nlp.polish_report(scen, site, link, rng=0)
        if rep.feasible:
            best = min(best, rep.objective)
    return best


def _small_batches(count, max_tasks=4):
    out, seed = [], 0
    while len(out) < count:
        scen = make_scenario("small", seed)
        if 1 <= scen.n_tasks <= max_tasks:
            out.append(scen)
        seed += 1
    return out


@pytest.mark.parametrize("scen", _small_batches(6, max_tasks=3), ids=lambda s: f"seed{s.seed}")
def test_exact_agrees_with_brute_force_on_small_batches(scen):
    link = links(scen)
    res = exact.solve(scen)
    brute = _brute_force(scen, link)
    assert res.status == "optimal"
    assert res.lower_bound <= brute
    assert res.objective >= brute * (1 - 1e-9)
    # within exact's stated tolerance: its own certified gap, which is at most optimality_gap
    assert res.objective - brute <= res.objective - res.lower_bound + 1e-12
    assert (res.objective - res.lower_bound) / res.lower_bound <= exact.ExactSettings().optimality_gap
    assert relax.solve(scen).lower_bound <= res.objective


def test_exact_with_tight_budgets_agrees_with_brute_force():
    # budgets that bind: 2 channels and 3 GHz of UAV CPU for 4 tasks
    scen = next(s for s in (make_scenario("small", k, N_c=2.0, F_U=3e9) for k in range(100)) if s.n_tasks == 4)
    link = links(scen)
    res = exact.solve(scen)
    brute = _brute_force(scen, link)
    assert res.lower_bound <= brute <= res.objective * (1 + 1e-9)
    assert (res.objective - brute) / brute <= exact.ExactSettings().optimality_gap


@pytest.mark.parametrize("seed", range(3))
def test_exact_is_feasible_and_bounded_on_paper_batches(seed):
    scen = make_scenario("paper", seed, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    res = exact.solve(scen, at=q)
    ev = evaluate(scen, res.decision, q)
    assert ev.feasible
    assert res.objective == pytest.approx(float(ev.objective), rel=1e-15)
    assert res.lower_bound <= res.objective
    assert res.info["milp_bound"] <= res.info["milp_objective"] * (1 + 1e-9)


def test_time_limit_is_reported_never_as_optimal():
    scen = make_scenario("paper", 1, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    res = exact.solve(scen, at=q, settings=exact.ExactSettings(termination=Termination(time_limit=1e-3)))
    assert res.status == "time_limit"
    # the limit may strike before or after an incumbent: either no answer at all, or a certified one
    if res.decision is None:
        assert res.objective is None
    else:
        ev = evaluate(scen, res.decision, q)
        assert ev.feasible and res.objective == pytest.approx(float(ev.objective), rel=1e-12)
        assert res.lower_bound <= res.objective
    js = res.to_json()
    assert js["status"] == "time_limit"


def test_milp_failure_is_reported_as_error(monkeypatch):
    scen = make_scenario("paper", 1)

    class Failed:
        status, x, fun, message, mip_dual_bound = 4, None, None, "injected failure", None

    monkeypatch.setattr(exact, "milp", lambda *a, **k: Failed())
    res = exact.solve(scen, at=scen.mds[0])
    assert res.status == "error" and res.objective is None
    assert res.lower_bound == pytest.approx(res.info["relax_bound"])
