"""RAN, GA, PSO and CA for a fleet (docs/model.md section 12): the 2U + 1 sites, the Gamma
rule per UAV, feasibility and reproducibility."""

import numpy as np
import pytest

from compare.testing import make_scenario
from formulations.core.model import MD, UAV, DC, evaluate
from formulations.core.termination import Termination
from heuristics.assignment import ca, ga, pso, ran

#: Fifteen iterations each (an iteration budget, no patience).
SHORT = Termination(max_iterations=15)
FAST = {"pso": pso.PsoSettings(termination=SHORT), "ca": ca.CaSettings(termination=SHORT),
        "ga": ga.GaSettings(termination=SHORT), "pso-partial": pso.PsoSettings(termination=SHORT, partial=True),
        "ran": None}
MODULES = {"pso": pso, "ca": ca, "ga": ga, "pso-partial": pso, "ran": ran}


def _fleet(seed=3, U=3, **changes):
    return make_scenario("paper", seed, n_uav=U, **changes)


@pytest.mark.parametrize("name", list(FAST))
def test_a_fleet_heuristic_returns_a_feasible_fleet_decision_and_repeats_itself(name):
    scen = _fleet()
    res = MODULES[name].solve(scen, settings=FAST[name], rng=4)
    again = MODULES[name].solve(scen, settings=FAST[name], rng=4)
    ev = evaluate(scen, res.decision)
    assert res.status == "feasible" and bool(ev.feasible) and float(ev.objective) == res.objective
    assert res.decision.uav.shape == (scen.n_tasks,) and np.all((res.decision.uav >= 0) & (res.decision.uav < 3))
    assert np.all(np.diff(res.history) <= 0)
    assert again.objective == res.objective and np.array_equal(again.decision.uav, res.decision.uav)
    assert res.at == tuple(tuple(q) for q in scen.uav_starts.tolist())


def test_the_swarm_uses_every_uav_site_of_the_fleet():
    """Over a CA run's populations on a fleet whose MDs are all in every UAV's range, every
    one of the 2U + 1 sites is taken by some repaired candidate."""
    scen = make_scenario("small", 2, n_uav=3)
    seen = set()

    def record(decisions, fit):
        off = decisions.site != MD
        seen.update(zip(decisions.site[off].tolist(), decisions.uav[off].tolist()))

    ca.solve(scen, settings=ca.CaSettings(termination=Termination(max_iterations=5)), rng=0, on_scored=record)
    assert seen == {(site, u) for site in (UAV, DC) for u in range(3)}


@pytest.mark.parametrize("seed", range(3))
def test_the_gamma_rule_shares_each_uavs_channels_as_it_would_alone(seed):
    """CA's channels of a fleet candidate are, UAV by UAV, the one-UAV rule applied to the
    tasks offloaded through that UAV."""
    scen = _fleet(seed, U=4)
    one = make_scenario("paper", seed)
    rng = np.random.default_rng(seed)
    off = rng.random((20, scen.n_tasks)) < 0.6
    uav = rng.integers(0, 4, off.shape)
    got = ca.gamma_channels(scen, off, uav)
    for u in range(4):
        mine = off & (uav == u)
        assert np.array_equal(got[mine], ca.gamma_channels(one, mine)[mine])
    assert np.all(got[~off] == 0.0)
    for u in range(4):
        m = np.sum(off & (uav == u), axis=-1)
        full = m * scen.params.C_max >= scen.params.N_c
        total = np.sum(np.where(off & (uav == u), got, 0.0), axis=-1)
        assert np.allclose(total[full], scen.params.N_c, rtol=1e-12)
