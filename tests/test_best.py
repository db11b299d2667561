"""``best`` and the ``partial`` variant."""

from dataclasses import replace

import numpy as np
import pytest

from formulations.assignment import best, exact, relax
from formulations.core.model import MD, Decision, evaluate, links, site_costs
from formulations.core.feasibility import excess_tasks, max_uav_tasks, scale_into_budget, uniform_continuous
from formulations.core.termination import Termination
from compare.testing import make_scenario
from tests.support import random_position


@pytest.mark.parametrize("seed", range(3))
def test_best_is_certified_within_one_percent_and_not_worse_than_exact(seed):
    scen = make_scenario("paper", seed)
    q = random_position(scen, np.random.default_rng(seed))
    res = best.solve(scen, at=q, rng=seed)
    ev = evaluate(scen, res.decision, q)
    assert ev.feasible and res.objective == pytest.approx(float(ev.objective), rel=1e-15)
    assert res.lower_bound <= res.objective
    assert (res.objective - res.lower_bound) / res.lower_bound <= 0.01
    assert res.objective <= exact.solve(scen, at=q).objective * (1 + 1e-9)
    assert res.history == tuple(sorted(res.history, reverse=True))


def test_best_with_binding_budgets_is_within_one_percent():
    scen = make_scenario("paper", 1, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    res = best.solve(scen, at=q, rng=0)
    assert res.decision.channels.sum() == pytest.approx(scen.params.N_c, rel=1e-6)  # binding
    assert res.lower_bound <= res.objective <= res.lower_bound * 1.01


def test_best_time_limit_never_claims_optimality():
    scen = make_scenario("paper", 1, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    res = best.solve(scen, at=q, settings=best.BestSettings(termination=Termination(time_limit=1e-3)), rng=0)
    assert res.status == "time_limit"  # 1 ms cannot certify a paper batch with binding budgets
    ev = evaluate(scen, res.decision, q)  # best always holds an incumbent (its heuristic start)
    assert ev.feasible and res.objective == pytest.approx(float(ev.objective), rel=1e-12)
    assert res.lower_bound <= res.objective


def _random_partial(scen, link, rng, size):
    """Feasible partial decisions: random fractions on allowed sites (some exactly zero),
    continuous variables uniform in their bounds and scaled into both budgets."""
    p = scen.params
    can = link.can_offload[scen.task_md]
    frac = rng.random((size, scen.n_tasks, 3)) * (rng.random((size, scen.n_tasks, 3)) < 0.6)
    frac[..., 1:] *= can[None, :, None]
    frac[..., MD] += 1e-3 * (frac.sum(axis=-1) == 0)
    frac /= frac.sum(axis=-1, keepdims=True)
    # at most max_uav_tasks tasks may use the UAV (sum f^U <= F_U with f^U >= f_min)
    uses_uav = frac[..., 1] > 0
    drop = excess_tasks(uses_uav, max_uav_tasks(scen), rng)
    frac[..., 1] = np.where(drop, 0.0, frac[..., 1])
    frac[..., 0] += 1e-3 * (frac.sum(axis=-1) == 0)
    frac /= frac.sum(axis=-1, keepdims=True)
    v = uniform_continuous(scen, rng, size)
    off = frac[..., 1:].sum(axis=-1) > 0
    v["channels"] = scale_into_budget(v["channels"], off, p.C_min, p.N_c)
    v["f_uav"] = scale_into_budget(v["f_uav"], frac[..., 1] > 0, p.f_uav_min, p.F_U)
    return Decision(site=frac, **v)


def test_partial_optimum_is_integer_vertex_argument():
    """Moving each task to its cheapest USED site never costs more and never uses more."""
    scen = make_scenario("small", 11)
    link = links(scen)
    rng = np.random.default_rng(0)
    pop = _random_partial(scen, link, rng, 200)
    ev = evaluate(scen, pop, link=link)
    costs = site_costs(scen, pop, link)
    cost = costs.delay + scen.params.eps * costs.energy
    cheapest = np.argmin(np.where(pop.site > 0, cost, np.inf), axis=-1)
    rounded = Decision(site=cheapest, channels=pop.channels, p_md=pop.p_md, f_md=pop.f_md, p_uav=pop.p_uav, f_uav=pop.f_uav)
    er = evaluate(scen, rounded, link=link)
    ok = ev.feasible
    assert ok.sum() >= 150
    assert np.all(er.feasible[ok])
    assert np.all(er.objective[ok] <= ev.objective[ok] * (1 + 1e-12))


def test_relax_bounds_the_partial_variant():
    scen = make_scenario("paper", 3, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    link = links(scen, q)
    lb = relax.solve(scen, at=q).lower_bound
    pop = _random_partial(scen, link, np.random.default_rng(1), 100)
    ev = evaluate(scen, pop, link=link)
    assert np.any(ev.feasible)
    assert lb <= ev.objective[ev.feasible].min()


def test_relaxation_is_exact_when_the_problem_separates():
    """One task per MD and budgets that cannot bind: relax equals the optimum (partial or not)."""
    base = make_scenario("small", 5, N_c=100.0, F_U=100e9)
    scen = replace(base, task_md=np.arange(base.K), s=base.s[:1].repeat(base.K) if base.n_tasks else np.full(base.K, 1e6),
                   o=np.full(base.K, 1e5), c=np.full(base.K, 1e9) if not base.n_tasks else base.c[:1].repeat(base.K))
    lb = relax.solve(scen).lower_bound
    res = best.solve(scen, settings=best.BestSettings(variant="partial"), rng=0)
    assert res.decision.partial
    ev = evaluate(scen, res.decision)
    assert ev.feasible and float(ev.objective) == pytest.approx(res.objective, rel=1e-15)
    assert res.objective == pytest.approx(lb, rel=1e-7)
