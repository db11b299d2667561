"""CA: the Gamma channel rule (paper eq. 1, docs/model.md section 8) and its bounded projection."""

import cvxpy as cp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.stats import gamma

from formulations.core.model import MD, links
from heuristics.assignment import ca
from heuristics.assignment.encoding import offloaded_mask
from formulations.core.termination import Termination
from compare.testing import make_scenario


def test_gamma_weights_are_the_gamma_density_with_rate_beta():
    s = np.linspace(0.01, 8, 50)
    assert np.allclose(ca.gamma_weights(s, 2.0, 2.0), gamma.pdf(s, a=2.0, scale=0.5))
    assert np.allclose(ca.gamma_weights(s, 3.0, 1.5), gamma.pdf(s, a=3.0, scale=1 / 1.5))
    # alpha = beta = 2: w = 4 s exp(-2 s), largest at s = 1/2 Mbit
    assert s[np.argmax(ca.gamma_weights(s, 2.0, 2.0))] == pytest.approx(0.5, abs=0.1)


def reference_projection(v, lo, hi, total):
    """argmin ||C - v||^2 s.t. lo <= C <= hi, sum C = total, as a QP in cvxpy (independent route)."""
    c = cp.Variable(len(v))
    problem = cp.Problem(cp.Minimize(cp.sum_squares(c - v)), [c >= lo, c <= hi, cp.sum(c) == total])
    # tight tolerances: at Clarabel's defaults an entry at a bound can be off by ~3e-5
    problem.solve(solver=cp.CLARABEL, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12, tol_ktratio=1e-10)
    return c.value


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-2.0, 5.0), min_size=1, max_size=12), st.floats(0.0, 1.0), st.integers(0, 2**31))
def test_projection_is_the_euclidean_projection(values, where, seed):
    v = np.array(values)
    lo, hi = 0.05, 2.5
    total = len(v) * (lo + where * (hi - lo))
    got = ca.project_onto_budget(v[None], np.ones((1, len(v)), bool), lo, hi, total)[0]
    assert got.sum() == pytest.approx(total, abs=1e-9)
    assert np.all(got >= lo - 1e-12) and np.all(got <= hi + 1e-12)
    assert np.allclose(got, reference_projection(v, lo, hi, total), atol=1e-5)


def test_projection_rows_masks_and_saturation():
    rng = np.random.default_rng(0)
    v = rng.uniform(0, 4, (6, 9))
    used = rng.random((6, 9)) < 0.6
    used[0] = False
    used[1] = [True] * 3 + [False] * 6          # 3 * 2.5 < 10: all at the upper bound
    used[2:, :4] = True                          # >= 4 * 2.5 = 10: the budget is met with equality
    got = ca.project_onto_budget(v, used, 0.05, 2.5, 10.0)
    assert np.array_equal(got[~used], v[~used])
    assert np.allclose(got[1, :3], 2.5)
    for row in range(2, 6):
        u = used[row]
        assert got[row, u].sum() == pytest.approx(10.0)
        assert np.allclose(got[row, u], reference_projection(v[row, u], 0.05, 2.5, 10.0), atol=1e-5)
    # too many entries for the total: all at the lower bound
    assert np.allclose(ca.project_onto_budget(np.ones((1, 5)), np.ones((1, 5), bool), 0.05, 2.5, 0.1), 0.05)


def test_gamma_channels_use_the_whole_budget_over_offloaded_tasks():
    scen = make_scenario("paper", 3)
    rng = np.random.default_rng(1)
    offloaded = rng.random((20, scen.n_tasks)) < 0.7
    C = ca.gamma_channels(scen, offloaded)
    p = scen.params
    assert np.all(C[~offloaded] == 0)
    assert np.all((C[offloaded] >= p.C_min - 1e-12) & (C[offloaded] <= p.C_max + 1e-12))
    m = offloaded.sum(axis=1)
    assert np.allclose(C.sum(axis=1), np.minimum(p.N_c, m * p.C_max))


def test_gamma_channels_follow_the_weights_when_no_bound_binds():
    """With weights whose shares stay inside the bounds the projection does nothing."""
    scen = make_scenario("paper", 3)
    offloaded = np.ones((1, scen.n_tasks), bool)
    p = scen.params.with_(N_c=0.3 * scen.n_tasks, C_min=1e-6, C_max=100.0)
    scen2 = type(scen)(**{**scen.__dict__, "params": p})
    C = ca.gamma_channels(scen2, offloaded)[0]
    w = ca.gamma_weights(scen.s / 1e6, 2.0, 2.0)
    assert np.allclose(C, p.N_c * w / w.sum())


def test_ca_decision_channels_are_the_rule_of_its_offloaded_tasks():
    scen = make_scenario("paper", 7)
    q = scen.mds[int(np.argmax(np.bincount(scen.task_md, minlength=scen.K)))]
    res = ca.solve(scen, at=q, settings=ca.CaSettings(termination=Termination(max_iterations=10, patience=5)), rng=4)
    off = offloaded_mask(res.decision.site[None])
    assert off.any()
    assert np.allclose(res.decision.channels, ca.gamma_channels(scen, off)[0])
    assert np.all(res.decision.site[~links(scen, q).can_offload[scen.task_md]] == MD)


def test_ca_settings_extend_pso():
    s = ca.CaSettings()
    assert (s.alpha, s.beta, s.inertia, s.c1, s.c2) == (2.0, 2.0, 0.65, 2.0, 2.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 4), st.integers(1, 10), st.sampled_from([0.5, 4.0, 10.0, 25.0]))
def test_projection_with_tied_breakpoints_per_row(seed, rows, n, total):
    """Entries drawn from a few values (tied breakpoints, entries on a bound), each row with
    its own mask, against the QP of each row."""
    rng = np.random.default_rng(seed)
    lo, hi = 0.05, 2.5
    v = rng.choice([0.05, 1.0, 1.0, 2.5, 3.0, -1.0], (rows, n))
    used = rng.random((rows, n)) < 0.7
    got = ca.project_onto_budget(v, used, lo, hi, total)
    assert np.array_equal(got[~used], v[~used])
    for r in range(rows):
        u = used[r]
        m = int(u.sum())
        if m == 0:
            continue
        if m * hi <= total:
            assert np.all(got[r, u] == hi)
        elif m * lo >= total:
            assert np.all(got[r, u] == lo)
        else:
            assert got[r, u].sum() == pytest.approx(total, abs=1e-9)
            assert np.allclose(got[r, u], reference_projection(v[r, u], lo, hi, total), atol=1e-5)


def _numpy_gamma_channels(scen, offloaded, alpha=2.0, beta=2.0):
    """The numpy expression of ``gamma_channels`` (paper eq. 1, docs/model.md section 8)."""
    p = scen.params
    w = np.where(offloaded, ca.gamma_weights(scen.s / 1e6, alpha, beta), 0.0)
    total = w.sum(axis=-1, keepdims=True)
    m = offloaded.sum(axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total > 0, w / total, 1.0 / np.maximum(m, 1))
    return np.where(offloaded, ca.project_onto_budget(p.N_c * share, offloaded, p.C_min, p.C_max, p.N_c), 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_gamma_channels_give_the_numpy_expressions_floats(seed):
    """The compiled rule is the numpy expression float for float: rows with no, few, most
    and all tasks offloaded, leading axes, and a budget that no bound binds."""
    scen = make_scenario("paper", seed)
    rng = np.random.default_rng(seed)
    n = scen.n_tasks
    offloaded = rng.random((3, 7, n)) < rng.choice([0.0, 0.1, 0.5, 0.9, 1.0], (3, 7, 1))
    for s in (scen, type(scen)(**{**scen.__dict__, "params": scen.params.with_(N_c=0.3 * n, C_min=1e-6, C_max=100.0)})):
        for alpha, beta in ((2.0, 2.0), (3.5, 0.7)):
            got = ca.gamma_channels(s, offloaded, alpha=alpha, beta=beta)
            assert got.shape == offloaded.shape
            assert np.array_equal(got, _numpy_gamma_channels(s, offloaded, alpha, beta))
