"""The fixed-site NLP: agreement with the model, with closed forms and with a conic
derivation, and never below the certified bound."""

from dataclasses import replace

import cvxpy as cp
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from formulations.assignment import nlp, percell, relax
from formulations.core.deadline import Deadline
from formulations.core.model import DC, MD, UAV, evaluate, links
from formulations.core.result import Stopwatch
from compare.testing import make_scenario
from tests.support import PassesAfter


def _single_task(seed, **overrides):
    scen = make_scenario("small", seed, **overrides)
    return replace(scen, task_md=[0], s=[scen.params.s_mean * 1.3], o=[scen.params.o_mean * 0.7],
                   c=[scen.params.cycles_per_bit * scen.params.s_mean * 1.3])


def test_casadi_objective_agrees_with_the_model():
    scen = make_scenario("paper", 3, R_comm=8000.0)
    link = links(scen, np.array([5000.0, 5000.0]))
    rng = np.random.default_rng(0)
    site = rng.integers(0, 3, scen.n_tasks)
    problem = nlp._build(scen, site, link)
    for d in nlp.start_points(scen, site, link, rng, 3):
        z = np.clip(nlp._to_z(problem.lay, d), problem.lbx, problem.ubx)
        model = float(evaluate(scen, nlp._from_z(scen, site, problem.lay, z), link=link).objective)
        assert float(problem.objective(z)) == pytest.approx(model, rel=1e-12)


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("site", [MD, UAV, DC])
def test_single_task_matches_the_closed_form(seed, site):
    scen = _single_task(seed, eps_min=0.05, eps_max=1.0)
    link = links(scen, scen.mds[0])
    rep = nlp.polish_report(scen, [site], link, rng=seed)
    assert rep.feasible and all(rep.ipopt_success)
    pt = percell.per_task(scen, link, 10)
    uav_lb, f_star = percell.uav_compute_min(scen)
    if site == MD:
        closed = pt.md[0]
    else:  # one task: the most channels are best (T is non-increasing in C)
        lb, val = percell.offload_at(scen, pt, np.array([0]), np.array([scen.params.C_max]))
        closed = val[0] + (percell.uav_compute_cost(scen, f_star)[0] if site == UAV else pt.dc[0])
    assert rep.objective == pytest.approx(closed, rel=1e-6)


def _conic_single_md(scen, link, n_uav):
    """Independent optimum for one MD whose tasks are all on the UAV: an outer 1-D search
    over the shared power p_j around a cvxpy/Clarabel program in (C, f^U) with p^U at its
    maximum (exponential-cone rates, inverse-position delays)."""
    p = scen.params
    g = link.gain[0]
    s, o, c = np.asarray(scen.s) / 1e6, np.asarray(scen.o) / 1e6, np.asarray(scen.c) / 1e9
    kap = p.kappa_uav * 1e27
    bw = p.B / 1e6

    def channel_part(pm):
        C = cp.Variable(len(s))
        a_up = pm * g / (p.B * p.N0)
        a_dn = p.p_uav_max * g / (p.B * p.N0)
        r_up = -bw / np.log(2) * cp.rel_entr(C, C + a_up)
        r_dn = -bw / np.log(2) * cp.rel_entr(C, C + a_dn)
        obj = (1 + p.eps * pm) * cp.sum(cp.multiply(s, cp.inv_pos(r_up))) + (1 + p.eps * p.p_uav_max) * cp.sum(cp.multiply(o, cp.inv_pos(r_dn)))
        prob = cp.Problem(cp.Minimize(obj), [C >= p.C_min, C <= p.C_max, cp.sum(C) <= p.N_c])
        prob.solve(solver="CLARABEL", tol_gap_rel=1e-10, tol_gap_abs=1e-10, tol_feas=1e-10)
        return prob.value

    f = cp.Variable(len(s))
    fprob = cp.Problem(cp.Minimize(cp.sum(cp.multiply(c, cp.inv_pos(f))) + p.eps * kap * cp.sum(cp.multiply(c, cp.square(f)))),
                       [f >= p.f_uav_min / 1e9, f <= p.f_uav_max / 1e9, cp.sum(f) <= p.F_U / 1e9])
    fprob.solve(solver="CLARABEL", tol_gap_rel=1e-10, tol_gap_abs=1e-10, tol_feas=1e-10)
    outer = minimize_scalar(channel_part, bounds=(p.p_md_min, p.p_md_max), method="bounded", options={"xatol": 1e-10})
    return min(outer.fun, channel_part(p.p_md_max), channel_part(p.p_md_min)) + fprob.value


@pytest.mark.parametrize("seed", range(3))
def test_single_md_matches_the_conic_derivation(seed):
    # one MD, four UAV tasks, both budgets binding (N_c = 3 < 4 C_max, F_U = 6 GHz < 4 f_max)
    base = make_scenario("small", seed, N_c=3.0, F_U=6e9)
    rng = np.random.default_rng(seed)
    s = rng.exponential(base.params.s_mean, 4) + 1e5
    scen = replace(base, task_md=[0] * 4, s=s, o=rng.exponential(base.params.o_mean, 4) + 1e4,
                   c=base.params.cycles_per_bit * s)
    link = links(scen, scen.mds[0] + np.array([700.0, 0.0]))
    rep = nlp.polish_report(scen, [UAV] * 4, link, rng=seed)
    assert rep.feasible and all(rep.ipopt_success)
    assert rep.objective == pytest.approx(_conic_single_md(scen, link, 4), rel=1e-6)
    assert np.all(rep.decision.p_uav == pytest.approx(scen.params.p_uav_max, rel=1e-6))


@pytest.mark.parametrize("seed", range(4))
def test_ipopt_from_many_starts_never_goes_below_the_bound(seed):
    scen = make_scenario("paper", seed, R_comm=8000.0)
    q = np.array([5000.0, 5000.0])
    link = links(scen, q)
    lb = relax.solve(scen, at=q).lower_bound
    rng = np.random.default_rng(seed)
    for _ in range(3):
        site = np.where(link.can_offload[scen.task_md], rng.integers(0, 3, scen.n_tasks), MD)
        site[np.flatnonzero(site == UAV)[10:]] = DC  # at most 10 UAV tasks fit in F_U
        rep = nlp.polish_report(scen, site, link, rng=rng, extra_starts=3)
        assert rep.feasible
        assert min(rep.objectives) >= lb
        assert rep.objective >= lb


def test_polish_never_worse_than_its_start():
    scen = make_scenario("paper", 8)
    link = links(scen, scen.mds[0])
    from formulations.core.feasibility import random_decisions
    d = random_decisions(scen, link, np.random.default_rng(0), 1)[0]
    polished = nlp.polish(scen, d.site, link, d)
    assert evaluate(scen, polished, link=link).objective <= evaluate(scen, d, link=link).objective
    assert evaluate(scen, polished, link=link).feasible


def test_nlp_method_reports_ipopt_and_is_feasible():
    scen = make_scenario("paper", 2)
    res = nlp.solve(scen, at=scen.mds[1], rng=0)
    assert res.status == "feasible"
    assert all(res.info["ipopt_success"])
    assert res.objective == pytest.approx(float(evaluate(scen, res.decision, scen.mds[1]).objective), rel=1e-15)


# --- time limit -------------------------------------------------------------------------


def _offloading(seed=2):
    scen = make_scenario("paper", seed, R_comm=8000.0)
    link = links(scen, np.array([5000.0, 5000.0]))
    site = np.where(link.can_offload[scen.task_md], DC, MD)
    return scen, link, site


def test_a_deadline_that_never_passes_changes_nothing():
    scen, link, site = _offloading()
    free = nlp.polish_report(scen, site, link, rng=3, extra_starts=2)
    limited = nlp.polish_report(scen, site, link, rng=3, extra_starts=2, deadline=Deadline(3600.0))
    assert free.ipopt_status == limited.ipopt_status and free.objectives == limited.objectives
    assert free.objective == limited.objective and np.array_equal(free.decision.channels, limited.decision.channels)
    assert not limited.timed_out


def test_ipopt_stops_at_the_deadline_inside_a_start():
    """IPOPT's iteration callback looks at the deadline: passed after the build and the
    first start's look, IPOPT stops at its next iteration and no other start runs."""
    scen, link, site = _offloading()
    rep = nlp.polish_report(scen, site, link, rng=0, extra_starts=5, deadline=PassesAfter(4))
    assert rep.timed_out and rep.ipopt_status == (nlp.STOPPED,)
    assert rep.feasible and rep.objective == float(evaluate(scen, rep.decision, link=link).objective)


def test_a_build_expected_to_end_past_the_deadline_is_not_started(monkeypatch):
    """The CasADi build cannot be cut: expected (as long per task as the last one timed) to
    end past the deadline, it is not started, and the starts are the answer."""
    scen, link, site = _offloading()
    nlp.polish_report(scen, site, link, rng=0, deadline=Deadline(3600.0))
    assert 0 < nlp.BUILDS.per_task * scen.n_tasks < 3600.0  # the build just timed
    monkeypatch.setattr(nlp.BUILDS, "per_task", 7200.0 / scen.n_tasks)
    rep = nlp.polish_report(scen, site, link, rng=0, deadline=Deadline(3600.0))
    assert rep.timed_out and rep.ipopt_status == ()
    assert rep.feasible  # the best of the deterministic starts


def test_a_huge_number_of_starts_is_drawn_one_by_one_within_the_limit():
    """``extra_starts=10**12`` (``polish_report`` takes any count; the settings' range
    stops at 100): the starts are drawn as they are tried, so the limit ends the call."""
    scen, link, site = _offloading()
    clock = Stopwatch()
    rep = nlp.polish_report(scen, site, link, rng=0, extra_starts=10**12, deadline=Deadline(1.0))
    assert rep.timed_out and clock.elapsed() < 10.0
    assert rep.feasible and len(rep.ipopt_status) >= 1
