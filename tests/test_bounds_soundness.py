"""Soundness, the core of the project: no method's feasible objective is below the bound.

On random ``small`` batches (hypothesis) and ``paper`` batches (fixed seeds, random UAV
positions within range of some MDs): ``relax``'s certified lower bound is at most the
objective of RAN, GA, PSO (integer and partial), CA, 50 random feasible decisions and
``exact`` (whose own bound must also be below every one of them).
"""


import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from formulations import registry
from formulations.assignment import exact, relax
from formulations.core.model import evaluate, links
from formulations.core.feasibility import random_decisions
from compare.testing import make_scenario
from tests.support import random_position


#: Every registered paper heuristic: one that cannot be imported fails the test, never drops out.
HEURISTICS = {name: registry.load("assignment", name) for name in registry.names("assignment", capability="paper")}
CHEAP = ("ran", "pso")


def _feasible_objective(scen, q, name, res) -> float:
    """The objective of a heuristic's answer, which must be a feasible decision (every paper
    heuristic returns one): an infeasible or missing one fails, it is never dropped."""
    assert res.decision is not None, f"{name} returned no decision (seed {scen.seed}, q {q})"
    ev = evaluate(scen, res.decision, q)
    assert ev.feasible, f"{name} returned an infeasible decision (seed {scen.seed}, q {q})"
    assert res.objective == pytest.approx(float(ev.objective), rel=1e-9)
    return res.objective


def _objectives(scen, q, rng, methods, with_exact):
    """Objective of the decision each method returns at q (each must be feasible)."""
    link = links(scen, q)
    out = {}
    for name in methods:
        res = HEURISTICS[name].solve(scen, at=q, rng=int(rng.integers(1 << 31)))
        out[name] = _feasible_objective(scen, q, name, res)
    if "pso" in methods:
        res = HEURISTICS["pso"].solve(scen, at=q, rng=int(rng.integers(1 << 31)),
                                      settings=HEURISTICS["pso"].PsoSettings(partial=True))
        out["pso_partial"] = _feasible_objective(scen, q, "pso partial", res)
    pop = random_decisions(scen, link, rng, 50)
    ev = evaluate(scen, pop, link=link)
    assert np.all(ev.feasible)
    out["random50"] = float(ev.objective.min())
    if with_exact:
        res = exact.solve(scen, at=q)
        assert res.status in ("optimal", "feasible")
        out["exact"] = res.objective
        out["exact_bound"] = res.lower_bound
    return out


def _check(scen, q, rng, methods, with_exact):
    lb = relax.solve(scen, at=q).lower_bound
    objs = _objectives(scen, q, rng, methods, with_exact)
    bounds = {"relax": lb, **({"exact": objs.pop("exact_bound")} if with_exact else {})}
    for bname, b in bounds.items():
        for name, value in objs.items():
            assert b <= value, f"{bname} bound {b} above {name} objective {value} (seed {scen.seed}, q {q})"


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**7))
def test_bound_below_cheap_methods_on_random_small_batches(seed):
    scen = make_scenario("small", seed)
    _check(scen, scen.uav_start, np.random.default_rng(seed), CHEAP, with_exact=False)


@pytest.mark.parametrize("seed", range(20))
def test_bound_below_every_method_and_exact_on_small_batches(seed):
    scen = make_scenario("small", 1000 + seed)
    _check(scen, scen.uav_start, np.random.default_rng(seed), tuple(HEURISTICS), with_exact=True)


@pytest.mark.parametrize("seed", range(10))
def test_bound_below_every_method_and_exact_on_paper_batches(seed):
    scen = make_scenario("paper", seed)
    rng = np.random.default_rng(seed)
    _check(scen, random_position(scen, rng), rng, tuple(HEURISTICS), with_exact=True)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(10, 40))
def test_bound_below_every_method_and_exact_on_30_more_paper_batches(seed):
    scen = make_scenario("paper", seed)
    rng = np.random.default_rng(seed)
    _check(scen, random_position(scen, rng), rng, tuple(HEURISTICS), with_exact=True)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10**7))
def test_bound_below_every_method_and_exact_on_200_random_small_batches(seed):
    scen = make_scenario("small", seed)
    _check(scen, scen.uav_start, np.random.default_rng(seed), tuple(HEURISTICS), with_exact=True)
