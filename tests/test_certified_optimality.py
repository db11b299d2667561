"""Status ``optimal`` is certified by the gap, whatever the settings say (docs/interface.md
section 4, docs/formulations.md section 5, docs/plugins.md "What the gate checks").

The oracle is the documented rule, recomputed here from the printed numbers: ``optimal``
only when ``(objective - lower_bound) / lower_bound <= 1e-3`` (``lower_bound > 0``), or
``objective <= lower_bound`` when ``lower_bound <= 0``. It must hold for every value of the
tolerance options (``optimality_gap``, ``mip_rel_gap``, ``target_gap``) and of the
discretisation that widens the gap (``relax.n_levels``), for ``exact``, ``best`` and the
global stop with either as its assignment method.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import uavfog
from compare.cli import main
from compare.testing import make_scenario
from formulations import gate, registry
from formulations.core.errors import InputError
from formulations.core.model import MD, Decision, links
from formulations.core.result import OPTIMALITY_TOLERANCE, SolveResult, certified, within_tolerance

#: The tolerance docs/interface.md and docs/formulations.md publish.
DOCUMENTED_TOLERANCE = 1e-3


def within_documented_tolerance(objective, lower_bound) -> bool:
    """The documented rule, written out independently of the code under test."""
    if objective is None or lower_bound is None or not (math.isfinite(objective) and math.isfinite(lower_bound)):
        return False
    if lower_bound <= 0:
        return objective <= lower_bound
    return (objective - lower_bound) / lower_bound <= DOCUMENTED_TOLERANCE


def gap_text(objective, lower_bound) -> str:
    return f"objective {objective!r}, lower bound {lower_bound!r}"


#: Small channel-tight batches (paper parameters, K = 10 MDs, 4 channels, a 4 x 4 grid) where
#: loose options leave gaps of 1 % to 9 %: a few tenths of a second per solve, a few
#: candidate cells per global stop.
TIGHT = [make_scenario("paper", seed, K=10, N_c=4, R_comm=5000, G=4, N_o_min=1, N_o_max=2) for seed in (0, 1, 3)]
#: The same batches with 250 s slots, so that a path mission's stop search has a few slots.
TIGHT_SLOTS = {"global": TIGHT, "ours": [make_scenario("paper", seed, K=10, N_c=4, R_comm=5000, G=4, N_o_min=1,
                                                        N_o_max=2, L=250.0) for seed in (0, 1, 3)]}

#: Every value a tolerance option may be given, absurd ones included.
GAPS = st.one_of(st.sampled_from([0.0, 1e-3, 0.05, 0.9, 1.0, 1e308]), st.floats(min_value=-1.0, max_value=1e308))
LEVELS = st.integers(min_value=2, max_value=64)
#: The tolerance options of each certified method (``--option`` keys, nested as ``options=`` takes them).
OPTIONS = {
    "exact": st.fixed_dictionaries({"optimality_gap": GAPS, "mip_rel_gap": GAPS,
                                    "relax": st.fixed_dictionaries({"n_levels": LEVELS})}),
    "best": st.fixed_dictionaries({"optimality_gap": GAPS, "target_gap": GAPS,
                                   "relax": st.fixed_dictionaries({"n_levels": LEVELS})}),
}
PROPERTY = settings(max_examples=10, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def refused(method: str, options: dict) -> bool:
    """Whether the method's settings refuse these values (exit 2: no status is printed);
    the solve itself runs unguarded, so any failure of it fails the test."""
    try:
        registry.get("assignment", method).make_settings(options)
    except InputError:
        return True
    return False


def test_the_tolerance_is_the_documented_one():
    assert OPTIMALITY_TOLERANCE == DOCUMENTED_TOLERANCE


@pytest.mark.parametrize(("objective", "lower_bound", "certified_"), [
    (10.0, 10.0, True), (10.0099, 10.0, True), (10.0101, 10.0, False), (9.0, 10.0, True),
    (0.0, 0.0, True), (1e-12, 0.0, False), (-1.0, -1.0, True), (0.5, -1.0, False),
    (10.0, None, False), (None, 10.0, False), (math.inf, 10.0, False), (10.0, -math.inf, False),
    (math.nan, 10.0, False), (10.0, math.nan, False),
])
def test_within_tolerance_follows_the_documented_rule(objective, lower_bound, certified_):
    assert within_tolerance(objective, lower_bound) is certified_
    assert within_documented_tolerance(objective, lower_bound) is certified_


@pytest.mark.parametrize("method", sorted(OPTIONS))
@PROPERTY
@given(data=st.data())
def test_no_tolerance_option_makes_a_solve_claim_optimality_above_the_tolerance(method, data):
    options = data.draw(OPTIONS[method], label="options")
    scen = data.draw(st.sampled_from(TIGHT), label="scenario")
    if refused(method, options):
        return
    res = uavfog.solve(scen, method, options=options, seed=0)
    if res.status == "optimal":
        assert within_documented_tolerance(res.objective, res.lower_bound), gap_text(res.objective, res.lower_bound)


def claims(res) -> list[tuple[str, float, float]]:
    """A mission's ``(status, value, bound)`` claims: the mission's own when it has a lower
    bound (the global stop) and the assignment's at the stop."""
    stop = res.result if hasattr(res, "lower_bound") else res.stop_result.result
    own = [(res.status, res.L, res.lower_bound)] if hasattr(res, "lower_bound") else []
    return [*own, (stop.status, stop.objective, stop.lower_bound)]


@pytest.mark.parametrize("mission", ["global", "ours"])
@pytest.mark.parametrize("method", sorted(OPTIONS))
@settings(PROPERTY, max_examples=4)
@given(data=st.data())
def test_no_tolerance_option_makes_a_mission_claim_optimality_above_the_tolerance(mission, method, data):
    options = data.draw(OPTIONS[method], label="assign options")
    scen = data.draw(st.sampled_from(TIGHT_SLOTS[mission]), label="scenario")
    if refused(method, options):
        return
    res = uavfog.mission(scen, mission, assign=method, assign_options=options, seed=0)
    for status, value, bound in claims(res):
        if status == "optimal":
            assert within_documented_tolerance(value, bound), gap_text(value, bound)


def test_the_global_stop_is_optimal_only_within_the_tolerance_of_its_own_bound():
    """The stop's assignment is proven optimal at the stop, but another solved position's
    wider gap leaves the global lower bound 0.5 % below L_glob: not optimal."""
    res = uavfog.mission(TIGHT[2], "global", assign="best", assign_options={"target_gap": 1.0, "relax.n_levels": 8},
                         seed=0)
    assert res.result.status == "optimal"
    assert within_documented_tolerance(res.result.objective, res.result.lower_bound)
    assert not within_documented_tolerance(res.L, res.lower_bound)
    assert res.status == "feasible" and "exceeds the tolerance" in res.message


# ---------------------------------------------------------------------------------------
# Loose options on a scenario where they leave a wide gap
# ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def seed400():
    """A scenario where loose options leave a wide gap: ``uavfog scenario --preset paper --seed 400 --set N_c=10 --set R_comm=5000``."""
    return make_scenario("paper", 400, N_c=10, R_comm=5000)


#: The loosest values the settings accept: optimality_gap at the tolerance itself (its
#: range's top), mip_rel_gap 0.9, target_gap 1 (no local search at these gaps), 2 levels.
@pytest.mark.parametrize(("method", "options"), [
    ("exact", {"optimality_gap": OPTIMALITY_TOLERANCE, "mip_rel_gap": 0.9}),
    ("exact", {"optimality_gap": OPTIMALITY_TOLERANCE, "mip_rel_gap": 0.9, "relax.n_levels": 2}),
    ("best", {"optimality_gap": OPTIMALITY_TOLERANCE, "target_gap": 1.0, "relax.n_levels": 2}),
])
def test_loose_options_leave_a_wide_gap_feasible_not_optimal(seed400, method, options):
    """Loose options within their ranges: the gap they leave is reported, never called optimal."""
    res = uavfog.solve(seed400, method, options=options)
    assert not within_documented_tolerance(res.objective, res.lower_bound)  # the options did widen the gap
    assert res.status == "feasible" and "exceeds the tolerance" in res.message


def test_the_cli_prints_feasible_for_a_wide_gap(tmp_path, capsys):
    path = tmp_path / "s400.json"
    assert main(["scenario", "--preset", "paper", "--seed", "400", "--set", "N_c=10", "--set", "R_comm=5000",
                 "--out", str(path)]) == 0
    capsys.readouterr()
    assert main(["solve", str(path), "--method", "exact", "--option", f"optimality_gap={OPTIMALITY_TOLERANCE}",
                 "--option", "mip_rel_gap=0.9", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert not within_documented_tolerance(out["objective"], out["lower_bound"])
    assert out["status"] == "feasible" and "exceeds the tolerance" in out["message"]


@pytest.mark.slow
def test_the_global_stop_with_loose_exact_options_is_not_optimal(seed400):
    options = {"optimality_gap": OPTIMALITY_TOLERANCE, "mip_rel_gap": 0.9, "relax.n_levels": 2}
    res = uavfog.mission(seed400, "global", assign="exact", assign_options=options, seed=0)
    assert not within_documented_tolerance(res.L, res.lower_bound)
    assert res.status == "feasible"


# ---------------------------------------------------------------------------------------
# The gate: what a method declared ``exact`` may claim
# ---------------------------------------------------------------------------------------


def all_local_answer(scen, status: str, lower_bound) -> SolveResult:
    """An answer as a method would return it: the all-local decision, the model's objective."""
    n, K, p = scen.n_tasks, scen.K, scen.params
    decision = Decision(site=[MD] * n, channels=[0.0] * n, p_md=[0.0] * K, f_md=[p.f_md_max] * K,
                        p_uav=[0.0] * n, f_uav=[0.0] * n)
    objective, feasible = certified(scen, decision, links(scen))
    assert feasible
    bound = lower_bound(objective) if callable(lower_bound) else lower_bound
    return SolveResult(method="exact", status=status, objective=objective, lower_bound=bound, decision=decision)


@pytest.mark.parametrize(("lower_bound", "kept"), [
    (lambda v: v, True),                  # objective == lower bound
    (lambda v: v / (1 + 1e-4), True),     # within the tolerance
    (lambda v: v / (1 + 1e-2), False),    # a 1 % gap
    (0.0, False),                         # a bound <= 0: the absolute rule
    (None, False),                        # no bound: nothing certifies optimality
])
def test_the_gate_keeps_optimal_only_within_the_tolerance(lower_bound, kept):
    scen = make_scenario("small", 1)
    answer = all_local_answer(scen, "optimal", lower_bound)
    vetted = gate.vet(registry.get("assignment", "exact"), scen, None, answer)
    assert vetted.status == ("optimal" if kept else "feasible")
    assert vetted.objective == answer.objective and vetted.lower_bound == answer.lower_bound
    if not kept:
        assert vetted.message.startswith("status 'optimal' read as 'feasible'") and vetted.info["gate"] == [vetted.message]


@pytest.mark.parametrize("method", sorted(OPTIONS))
def test_an_empty_batch_is_optimal_at_objective_equal_to_its_bound(method):
    empty = make_scenario("small", 1, lam=0.0)
    assert empty.n_tasks == 0
    res = uavfog.solve(empty, method)
    assert res.status == "optimal" and res.objective == res.lower_bound == 0.0
