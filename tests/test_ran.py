"""RAN: random, feasible, reproducible (docs/model.md section 8)."""

import numpy as np
import pytest

from formulations.core.model import MD, evaluate, links
from heuristics.assignment import ran
from compare.testing import make_scenario


@pytest.mark.parametrize("preset", ["paper", "small"])
def test_ran_is_feasible_and_certified(preset):
    for seed in range(30):
        scen = make_scenario(preset, seed)
        q = scen.mds[seed % scen.K]  # a position with at least one MD in range
        res = ran.solve(scen, at=q, rng=seed)
        ev = evaluate(scen, res.decision, q)
        assert res.status == "feasible" and ev.feasible, ev.violations()
        assert res.objective == pytest.approx(float(ev.objective), rel=1e-15)


def test_ran_uses_every_allowed_site_and_no_forbidden_one():
    scen = make_scenario("paper", 2)
    link = links(scen)
    sites = np.concatenate([ran.solve(scen, rng=s).decision.site for s in range(40)])
    allowed = np.tile(link.can_offload[scen.task_md], 40)
    assert set(np.unique(sites[allowed])) == {0, 1, 2}
    assert np.all(sites[~allowed] == MD)


def test_ran_seeded():
    scen = make_scenario("paper", 1)
    a, b, c = (ran.solve(scen, rng=s).to_json() for s in (4, 4, 5))
    for r in (a, b, c):
        r.pop("solve_time_s")
    assert a == b and a != c


def test_ran_generator_is_used_not_global_state():
    scen = make_scenario("small", 1)
    np.random.seed(0)
    a = ran.solve(scen, rng=np.random.default_rng(3)).objective
    np.random.seed(1)
    b = ran.solve(scen, rng=np.random.default_rng(3)).objective
    assert a == b
