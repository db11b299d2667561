"""The exact MILP: brute force agreement on small batches, bounds, time limits, failures."""

import time

import numpy as np
import pytest

from formulations.assignment import exact, relax
from formulations.core.model import evaluate, links
from formulations.core.termination import Termination
from compare.testing import make_scenario
from heuristics.assignment import ran
from tests.support import site_brute_force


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
    res = exact.solve(scen)
    brute = site_brute_force(scen, links(scen))
    assert res.status == "optimal"
    assert res.lower_bound <= brute
    assert res.objective == pytest.approx(brute, rel=1e-6)
    assert relax.solve(scen).lower_bound <= brute


def test_exact_with_tight_budgets_agrees_with_brute_force():
    # budgets that bind: 2 channels and 3 GHz of UAV CPU for 4 tasks
    scen = next(s for s in (make_scenario("small", k, N_c=2.0, F_U=3e9) for k in range(100)) if s.n_tasks == 4)
    res = exact.solve(scen)
    brute = site_brute_force(scen, links(scen))
    assert res.lower_bound <= brute
    assert res.objective == pytest.approx(brute, rel=1e-6)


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


def test_a_limit_before_any_incumbent_is_time_limit_without_an_answer():
    """1 ms cannot hold a paper batch's relaxation and MILP: no incumbent, status
    ``time_limit``, objective and decision null, and the bound reached still below a
    feasible answer (RAN's)."""
    scen = make_scenario("paper", 1, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    res = exact.solve(scen, at=q, settings=exact.ExactSettings(termination=Termination(time_limit=1e-3)))
    assert res.status == "time_limit" and res.decision is None and res.objective is None
    assert res.lower_bound <= ran.solve(scen, at=q, rng=0).objective
    assert res.to_json()["status"] == "time_limit"


def test_a_limit_that_passes_after_the_incumbent_is_time_limit_with_it_certified(monkeypatch):
    """The limit passes while the incumbent is polished (the polish then waits past the
    deadline): status ``time_limit``, never ``optimal``, with the polished decision certified
    by the model and below it the proven bound."""
    polish = exact.polished_incumbent

    def polish_past_the_deadline(scenario, sol, link, deadline=None):
        polished = polish(scenario, sol, link, deadline)
        time.sleep((deadline.remaining() or 0.0) + 0.01)
        return polished

    monkeypatch.setattr(exact, "polished_incumbent", polish_past_the_deadline)
    scen = make_scenario("small", 3)
    q = scen.mds[0]
    settings = exact.ExactSettings(optimality_gap=0.0, termination=Termination(time_limit=3.0))
    res = exact.solve(scen, at=q, settings=settings)
    ev = evaluate(scen, res.decision, q)
    assert res.status == "time_limit" and ev.feasible
    assert res.objective == pytest.approx(float(ev.objective), rel=1e-12) and res.lower_bound <= res.objective


def test_milp_failure_is_reported_as_error(monkeypatch):
    scen = make_scenario("paper", 1)

    class Failed:
        status, x, fun, message, mip_dual_bound = 4, None, None, "injected failure", None

    monkeypatch.setattr(exact, "milp", lambda *a, **k: Failed())
    res = exact.solve(scen, at=scen.mds[0])
    assert res.status == "error" and res.objective is None
    assert res.lower_bound == pytest.approx(res.info["relax_bound"])
