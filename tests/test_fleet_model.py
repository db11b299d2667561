"""The model for a fleet (docs/model.md section 12): costs from each task's UAV, budgets and
links per UAV, the 2U + 1 sites, the repair, against the one-UAV model and brute checks."""

from dataclasses import replace

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations.core import feasibility
from formulations.core.errors import InputError
from formulations.core.model import (DC, MD, UAV, Decision, budget_use, decision_from_json, evaluate, fleet_site_index,
                                     fleet_sites, links, scored_objective, task_costs)


def _random_decisions(scen, rng, P, *, sites=(MD, UAV, DC), uavs=None):
    n, K, p = scen.n_tasks, scen.K, scen.params
    U = scen.n_uav if uavs is None else uavs
    return Decision(site=rng.choice(sites, (P, n)), uav=rng.integers(0, U, (P, n)),
                    channels=rng.uniform(p.C_min, p.C_max, (P, n)) / 4, p_md=rng.uniform(p.p_md_min, p.p_md_max, (P, K)),
                    f_md=rng.uniform(p.f_md_min, p.f_md_max, (P, K)), p_uav=rng.uniform(p.p_uav_min, p.p_uav_max, (P, n)),
                    f_uav=rng.uniform(p.f_uav_min, p.f_uav_max, (P, n)))


def _fleet(seed=1, U=3, **changes):
    return make_scenario("paper", seed, n_uav=U, R_comm=6000.0, **changes)


@pytest.mark.parametrize("seed", range(3))
def test_each_task_costs_what_one_uav_at_its_serving_position_charges(seed):
    """A fleet's per-task delay, energy and cost are the one-UAV model's at the position of
    the task's UAV (the one-UAV scenario of the same seed, the decision without ``uav``)."""
    fleet = _fleet(seed, link_model="nlos")
    one = make_scenario("paper", seed, R_comm=6000.0, link_model="nlos")
    d = _random_decisions(fleet, np.random.default_rng(seed), 6)
    ev = evaluate(fleet, d)
    for u in range(fleet.n_uav):
        alone = evaluate(one, Decision(**{k: getattr(d, k) for k in ("site", "channels", "p_md", "f_md", "p_uav", "f_uav")}),
                         at=fleet.uav_starts[u])
        served = (d.uav == u) | (d.site == MD)
        for name in ("delay", "energy", "cost"):
            assert np.array_equal(getattr(ev, name)[served], getattr(alone, name)[served])
    assert np.array_equal(ev.objective, np.sum(ev.cost, axis=-1))


def test_budgets_and_links_are_per_uav_and_violations_name_the_uav():
    scen = _fleet(2, U=2)
    p, n = scen.params, scen.n_tasks
    link = links(scen)
    can = link.can_offload[:, scen.task_md]
    both = np.flatnonzero(can[0] & can[1])
    assert len(both) >= 4
    half = both[:2], both[2:4]
    base = feasibility.all_local(scen)

    def offload(channels, uav):
        site, C, u = base.site.copy(), base.channels.copy(), base.uav.copy()
        for tasks, c, k in zip(half, channels, uav):
            site[tasks], C[tasks], u[tasks] = DC, c, k
        return Decision(site=site, uav=u, channels=C, p_md=np.full(scen.K, p.p_md_max), f_md=base.f_md,
                        p_uav=np.full(n, p.p_uav_max), f_uav=np.zeros(n))

    # 2.5 + 2.5 channels on each UAV: 10 in all, over one UAV's budget of N_c = 6, but 5 on each
    tight = replace(scen, params=scen.params.with_(N_c=6.0))
    shared = evaluate(tight, offload((2.5, 2.5), (0, 1)), link=link)
    assert shared.feasible and shared.violations() == []
    assert np.allclose(shared.channels_used, [5.0, 5.0])
    alone = evaluate(tight, offload((2.5, 2.5), (1, 1)), link=link)
    assert alone.violations() == ["channel_budget[1]"] and np.allclose(alone.channels_used, [0.0, 10.0])
    # a UAV index outside the fleet on an offloaded task: uav[k]; on a local task: ignored
    bad = offload((1.0, 1.0), (0, 1))
    u = bad.uav.copy()
    u[half[0][0]] = 2
    local = int(np.flatnonzero(bad.site == MD)[0])
    u[local] = 7
    ev = evaluate(scen, replace(bad, uav=u), link=link)
    assert ev.violations() == [f"uav[{half[0][0]}]"]


def test_a_task_offloads_only_to_a_uav_that_reaches_its_md():
    scen, k = next((s, int(np.flatnonzero(c[0] & ~c[1])[0])) for s, c in (
        (s, links(s).can_offload[:, s.task_md]) for s in (make_scenario("paper", seed, n_uav=2) for seed in range(50)))
        if np.any(c[0] & ~c[1]))
    p, n = scen.params, scen.n_tasks
    link = links(scen)
    base = feasibility.all_local(scen)
    site, u = base.site.copy(), base.uav.copy()
    site[k], u[k] = UAV, 1
    d = Decision(site=site, uav=u, channels=np.where(site == UAV, 1.0, 0.0), p_md=np.full(scen.K, p.p_md_max),
                 f_md=base.f_md, p_uav=np.full(n, p.p_uav_max), f_uav=np.where(site == UAV, p.f_uav_max, 0.0))
    assert evaluate(scen, d, link=link).violations() == [f"link[{k}]"]
    assert evaluate(scen, replace(d, uav=np.zeros(n, np.int64)), link=link).feasible


def test_one_uav_budgets_keep_their_names():
    scen = make_scenario("small", 0, N_c=0.1)
    d = feasibility.all_local(scen)
    site = np.full(scen.n_tasks, DC)
    d = replace(d, site=site, channels=np.full(scen.n_tasks, 1.0), p_uav=np.full(scen.n_tasks, scen.params.p_uav_max),
                p_md=np.full(scen.K, scen.params.p_md_max))
    assert "channel_budget" in evaluate(scen, d).violations()


@pytest.mark.parametrize("seed", range(3))
def test_a_fleet_population_is_scored_in_one_call_with_the_same_floats(seed):
    """Row by row, the full table (``site_costs``, through one-hot fractions), and the
    heuristics' score agree float for float, also on raw candidates (sites and UAVs out of
    range, nan, channels far over the budgets)."""
    scen = _fleet(seed, U=4, link_model="blocked")
    rng = np.random.default_rng(seed)
    n, K, P = scen.n_tasks, scen.K, 25
    raw = Decision(site=rng.integers(-1, 4, (P, n)), uav=rng.integers(-1, 5, (P, n)), channels=rng.uniform(0, 3, (P, n)),
                   p_md=rng.uniform(0, 0.1, (P, K)), f_md=rng.uniform(0, 3e9, (P, K)), p_uav=rng.uniform(0, 0.1, (P, n)),
                   f_uav=rng.uniform(0, 3e9, (P, n)))
    raw.channels[0, 0] = np.nan
    repaired = feasibility.repair(scen, links(scen), raw, rng)
    link = links(scen)
    for pop in (raw, repaired, _random_decisions(scen, rng, P)):
        ev = evaluate(scen, pop, link=link)
        assert np.array_equal(scored_objective(scen, pop, link), np.where(ev.feasible, ev.objective, np.inf))
        for r in range(P):
            one = evaluate(scen, pop[r], link=link)
            assert np.array_equal(one.objective, ev.objective[r], equal_nan=True) and one.feasible == ev.feasible[r]
            assert one.violations() == ev.violations(r)
        valid = (pop.site >= 0) & (pop.site <= 2) & (pop.uav >= 0) & (pop.uav < scen.n_uav)
        one_hot = replace(pop, site=pop.fractions)  # the partial path: the full table (site_costs), weighted
        for mine, table in zip(task_costs(scen, pop, link), task_costs(scen, one_hot, link)):
            assert np.array_equal(mine[valid], table[valid])
    assert np.all(evaluate(scen, repaired, link=link).feasible)


def test_budget_use_is_each_uavs_sum():
    scen = _fleet(3, U=3)
    d = _random_decisions(scen, np.random.default_rng(3), 4)
    channels, cpu = budget_use(scen, d)
    for u in range(3):
        off = ((d.site == UAV) | (d.site == DC)) & (d.uav == u)
        assert np.allclose(channels[:, u], np.sum(np.where(off, d.channels, 0), axis=-1), rtol=1e-15, atol=0)
        assert np.allclose(cpu[:, u], np.sum(np.where((d.site == UAV) & (d.uav == u), d.f_uav, 0), axis=-1), rtol=1e-15,
                           atol=0)


@pytest.mark.parametrize("U", [1, 2, 5])
def test_the_2u_plus_1_sites_round_trip_and_one_uav_keeps_its_codes(U):
    k = np.arange(2 * U + 1)
    site, uav = fleet_sites(k)
    assert site[0] == MD and np.all(site[1::2] == UAV) and np.all(site[2::2] == DC)
    assert np.array_equal(uav[1:], np.repeat(np.arange(U), 2)) and uav[0] == 0
    assert np.array_equal(fleet_site_index(site, uav), k)
    if U == 1:
        assert np.array_equal(site, [MD, UAV, DC])


@pytest.mark.parametrize("seed", range(4))
def test_the_repair_keeps_each_uav_within_its_caps(seed):
    scen = _fleet(seed, U=3, F_U=2.5e9, N_c=1.0)
    link = links(scen)
    rng = np.random.default_rng(seed)
    k = rng.integers(0, 7, (30, scen.n_tasks))
    site, uav = fleet_sites(k)
    raw = Decision(site=site, uav=uav, channels=rng.uniform(0, 3, k.shape), p_md=rng.uniform(0, 0.1, (30, scen.K)),
                   f_md=rng.uniform(0, 3e9, (30, scen.K)), p_uav=rng.uniform(0, 0.1, k.shape),
                   f_uav=rng.uniform(0, 3e9, k.shape))
    rep = feasibility.repair(scen, link, raw, rng)
    assert np.all(evaluate(scen, rep, link=link).feasible)
    for u in range(3):
        assert np.all(np.sum((rep.site == UAV) & (rep.uav == u), axis=-1) <= feasibility.max_uav_tasks(scen))
        assert np.all(np.sum((rep.site != MD) & (rep.uav == u), axis=-1) <= feasibility.max_offloaded_tasks(scen))
    moved = (raw.site != rep.site) & (rep.site != MD)
    assert np.array_equal(rep.uav[moved], raw.uav[moved]), "an excess UAV task goes to the DC via its own UAV"
    assert np.all(rep.uav[rep.site == MD] == 0)


def test_fleet_decisions_read_and_write_uav():
    scen = _fleet(1, U=2)
    d = feasibility.random_decisions(scen, links(scen), np.random.default_rng(0), 1)[0]
    obj = d.to_json()
    back = decision_from_json(obj, scen)
    assert np.array_equal(back.uav, d.uav) and np.array_equal(back.site, d.site)
    with pytest.raises(InputError, match=r"^decision: decision.uav: missing field \(the fleet has n_uav = 2"):
        decision_from_json({k: v for k, v in obj.items() if k != "uav"}, scen)
    with pytest.raises(InputError, match=r"decision.uav: must hold integer UAV indices \(0 to 1\)"):
        decision_from_json({**obj, "uav": [0.5] * scen.n_tasks}, scen)
    one = make_scenario("paper", 1)
    single = feasibility.all_local(one).to_json()
    assert single["uav"] == [0] * one.n_tasks
    assert np.array_equal(decision_from_json({k: v for k, v in single.items() if k != "uav"}, one).uav,
                          np.zeros(one.n_tasks))
