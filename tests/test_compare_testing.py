"""compare.testing itself (docs/plugins.md): its scenario factory does what its arguments
say, and its assertions fail with AssertionError, never another exception, on a bad result."""

import math
from dataclasses import replace

import numpy as np
import pytest

import compare.testing as t
from formulations.core.model import Decision, evaluate
from formulations.core.result import SolveResult


def test_make_scenario_fixes_eps_when_given():
    """``eps=`` fixes the weight (as ``--set eps=`` does); without it the weight is drawn."""
    drawn = t.make_scenario("small", 1)
    fixed = t.make_scenario("small", 1, eps=0.123)
    assert fixed.params.eps == 0.123 and drawn.params.eps != 0.123
    assert np.array_equal(fixed.s, drawn.s) and np.array_equal(fixed.mds, drawn.mds)  # the same world


# ---------------------------------------------------------------------------------------
# Bad results fail with AssertionError (a plug-in's bug is a failed test, not a crash)
# ---------------------------------------------------------------------------------------


def _good(scen, rng=None):
    """All local at f_max: feasible, and the model's objective."""
    n, K, p = scen.n_tasks, scen.K, scen.params
    d = Decision(site=np.zeros(n, dtype=int), channels=np.zeros(n), p_md=np.zeros(K), f_md=np.full(K, p.f_md_max),
                 p_uav=np.zeros(n), f_uav=np.zeros(n))
    return SolveResult(method="toy", status="feasible", objective=float(evaluate(scen, d).objective), decision=d,
                       at=tuple(scen.uav_start.tolist()))


def _bad_results(scen):
    good = _good(scen)
    d = good.decision
    one_task = Decision(site=d.site[:1], channels=d.channels[:1], p_md=d.p_md, f_md=d.f_md, p_uav=d.p_uav[:1],
                        f_uav=d.f_uav[:1])
    return {
        "None": None,
        "a string": "optimal",
        "a string objective": replace(good, objective="0.5"),
        "a 1-task decision": replace(good, decision=one_task),
        "a decision of strings": replace(good, decision={"site": "MD", "channels": [], "p_md": [], "f_md": [],
                                                         "p_uav": [], "f_uav": []}),
        "no decision": replace(good, decision=None),
        "a JSON decision of wrong length": {**good.to_json(), "decision": {**good.to_json()["decision"], "p_md": [1.0]}},
    }


SCEN = t.make_scenario("small", 1)
assert SCEN.n_tasks >= 2  # the 1-task decision is a wrong shape


@pytest.mark.parametrize("case", sorted(_bad_results(SCEN)))
def test_result_checks_fail_with_assertion_error_only(case):
    """Each check either passes or raises AssertionError (any other exception fails this
    test), and at least one of them rejects the bad result."""
    result = _bad_results(SCEN)[case]
    failed = []
    for check in (t.assert_feasible, t.assert_objective_reevaluated):
        try:
            check(SCEN, result)
        except AssertionError:
            failed.append(check.__name__)
    assert failed, f"{case}: accepted by every check"


@pytest.mark.parametrize("case", sorted(_bad_results(SCEN)))
def test_method_checks_fail_with_assertion_error_only(case):
    def solve(scenario, *, at=None, settings=None, rng=None, callback=None):
        return _bad_results(scenario)[case]

    with pytest.raises(AssertionError):
        t.assert_within_bound(solve, seeds=[1], pct=100)
    if case in ("None", "a string"):
        with pytest.raises(AssertionError):
            t.assert_same_seed_same_answer(solve, SCEN, seed=1)


def test_the_good_result_passes_the_same_checks():
    """The checks above fail for the bad results, not for every result."""
    good = _good(SCEN)
    t.assert_feasible(SCEN, good)
    t.assert_objective_reevaluated(SCEN, good)
    t.assert_objective_reevaluated(SCEN, good.to_json())


def test_same_seed_same_answer_accepts_nan_twice():
    """A deterministic method whose answer holds NaN (an unused entry) is still the same answer."""
    def solve(scenario, *, at=None, settings=None, rng=None, callback=None):
        good = _good(scenario)
        return replace(good, decision=replace(good.decision, p_uav=np.full(scenario.n_tasks, math.nan)))

    assert np.isnan(solve(SCEN).decision.p_uav).all()
    t.assert_same_seed_same_answer(solve, SCEN, seed=1)

    def solve_json(scenario, *, at=None, settings=None, rng=None, callback=None):  # a plug-in answering JSON
        return {**_good(scenario).to_json(), "objective": math.nan}

    t.assert_same_seed_same_answer(solve_json, SCEN, seed=1)


def test_same_seed_same_answer_still_fails_on_different_answers():
    calls = []

    def solve(scenario, *, at=None, settings=None, rng=None, callback=None):
        calls.append(1)
        good = _good(scenario)
        return replace(good, decision=replace(good.decision, f_md=good.decision.f_md * (1 - 0.1 * len(calls))))

    with pytest.raises(AssertionError, match="f_md"):
        t.assert_same_seed_same_answer(solve, SCEN, seed=1)
