"""One cost table, two evaluators: the NLP's CasADi expressions against the model's numpy.

``formulations.core.costs`` is evaluated by the model (numpy, vectorized) and built into
CasADi expressions by ``formulations.assignment.nlp.task_costs``. Every task's cost at every
site must agree on random decisions, under every link model.
"""

import casadi as ca
import numpy as np
import pytest

from formulations.assignment import nlp
from formulations.core.links import names as link_model_names
from formulations.core.model import DC, MD, UAV, Decision, links, site_costs
from compare.testing import make_scenario


def uniform_decision(scen, site, rng):
    """Every variable drawn uniformly in its bounds (docs/model.md section 4), sites given."""
    p, n, K = scen.params, scen.n_tasks, scen.K
    return Decision(site=site, channels=rng.uniform(p.C_min, p.C_max, n),
                    p_md=rng.uniform(p.p_md_min, p.p_md_max, K), f_md=rng.uniform(p.f_md_min, p.f_md_max, K),
                    p_uav=rng.uniform(p.p_uav_min, p.p_uav_max, n), f_uav=rng.uniform(p.f_uav_min, p.f_uav_max, n))


@pytest.mark.parametrize("link_model", list(link_model_names()))
@pytest.mark.parametrize("seed", range(3))
def test_nlp_expressions_match_the_model_per_task_and_site(link_model, seed):
    scen = make_scenario("paper", seed, R_comm=20000.0, link_model=link_model)
    rng = np.random.default_rng(seed)
    link = links(scen, rng.uniform(0, scen.params.S, 2))
    if link_model != "distance":
        assert not np.all(link.los), "the draw should include obstructed MDs"
    for site in (np.full(scen.n_tasks, MD), np.full(scen.n_tasks, UAV), np.full(scen.n_tasks, DC),
                 rng.integers(0, 3, scen.n_tasks)):
        lay = nlp._Layout(scen, site)
        z = ca.SX.sym("z", lay.size)
        expressions = ca.Function("costs", [z], [nlp.task_costs(scen, site, link, lay, z)])
        for _ in range(3):
            d = uniform_decision(scen, site, rng)
            symbolic = np.asarray(expressions(nlp._to_z(lay, d))).reshape(-1)
            per_site = site_costs(scen, d, link)
            rows = np.arange(scen.n_tasks)
            numeric = per_site.delay[rows, site] + scen.params.eps * per_site.energy[rows, site]
            np.testing.assert_allclose(symbolic, numeric, rtol=1e-9, atol=0)
