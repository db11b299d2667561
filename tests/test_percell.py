"""The fast paths of ``percell``: the closed-form power minimiser and the staircase support,
each against an independent oracle (scipy's Lambert W, brute force over fine grids)."""

import numpy as np
import pytest
from scipy.special import lambertw

from formulations.assignment import percell
from formulations.core.model import links, rate
from compare.testing import make_scenario


def test_lambert_w0_matches_scipy():
    z = np.concatenate([-1 / np.e + np.geomspace(1e-12, 1, 500), -np.geomspace(1e-300, 0.36, 500),
                        [0.0], np.geomspace(1e-300, 1e300, 2000)])
    w, ref = percell.lambert_w0(z), lambertw(z).real
    near_branch = z < -1 / np.e + 1e-6
    assert np.allclose(w[~near_branch], ref[~near_branch], rtol=1e-12, atol=1e-300)
    assert np.allclose(w[near_branch], ref[near_branch], rtol=1e-5)


def _random_radio(seed, n=400):
    """Random gains, channels and weights with the minimiser mostly inside [p_lo, p_hi]."""
    params = make_scenario("paper", 0).params
    rng = np.random.default_rng(seed)
    C = rng.uniform(0.5, 20, n)
    eps = float(rng.uniform(0.05, 3))
    # a = g / (C B N0) spread so that p* = expm1(1 + W((a/eps - 1)/e)) / a covers (1e-3, 10)
    a = np.exp(rng.uniform(np.log(1e-1), np.log(1e5), n))
    gain = a * C * params.B * params.N0
    bits = rng.uniform(1e5, 1e7, n)
    return params, bits, gain, C, eps


@pytest.mark.parametrize("seed", range(3))
def test_closed_form_power_matches_brute_force(seed):
    params, bits, gain, C, eps = _random_radio(seed)
    p_lo, p_hi = 1e-3, 10.0
    lb, val, x = percell._radio_min(bits, gain, C, p_lo, p_hi, eps, params)
    grid = np.geomspace(p_lo, p_hi, 20001)
    vals = bits[:, None] * (1 + eps * grid) / rate(C[:, None], grid, gain[:, None], params)
    best = vals.min(axis=1)
    interior = (x > p_lo * 1.01) & (x < p_hi / 1.01)
    assert interior.mean() > 0.3  # the closed form, not the interval ends, is what is tested
    assert np.all(lb <= best)  # a lower bound of the true minimum (the grid min is above it)
    assert np.all(lb <= val) and np.all(val <= best * (1 + 1e-9))  # and the found power is optimal
    free = np.clip(percell.radio_argmin(gain, C, eps, params), p_lo, p_hi)
    assert np.allclose(free, x, rtol=1e-9)
    assert np.all(np.abs(np.log(x / grid[np.argmin(vals, axis=1)])) <= 2 * np.log(p_hi / p_lo) / 20000)


def test_power_falls_back_to_golden_when_the_closed_form_is_wrong(monkeypatch):
    params, bits, gain, C, eps = _random_radio(7, 200)
    good = percell._radio_min(bits, gain, C, 1e-3, 10.0, eps, params)
    monkeypatch.setattr(percell, "radio_argmin", lambda gain, C, eps, params: np.full(np.shape(gain), 0.5))
    lb, val, x = percell._radio_min(bits, gain, C, 1e-3, 10.0, eps, params)
    assert np.allclose(x, good[2], rtol=1e-6)
    assert np.allclose(lb, good[0], rtol=1e-6) and np.allclose(val, good[1], rtol=1e-12)


def _support_brute(T, lv, slope):
    return np.min(T[:, None, :] + slope[:, :, None] * lv[None, None, :], axis=-1)


def test_staircase_support_equals_the_full_minimum():
    rng = np.random.default_rng(1)
    lv = np.geomspace(1.0, 50.0, 300)
    convex = rng.uniform(1, 5, (60, 1)) / lv + rng.uniform(0, 0.1, (60, 1))
    bumpy = convex + rng.uniform(0, 0.2, convex.shape)  # not convex: the brute-force branch
    T = np.concatenate([convex, bumpy])
    slope = np.sort(np.exp(rng.uniform(-8, 2, (len(T), 40))), axis=1)
    slope[:, 0] = 0.0
    assert np.array_equal(percell.staircase_support(T, lv, slope), _support_brute(T, lv, slope))


def test_cuts_support_lines_equal_the_definition():
    scen = make_scenario("paper", 3)
    pt = percell.per_task(scen, links(scen, scen.mds[scen.task_md[0]]), 80)
    cu = percell.cuts(scen, pt, n_channel=24)
    T = np.where(pt.can[:, None], pt.offload, 0.0)
    assert np.array_equal(cu.b, _support_brute(T[:, 1:], pt.levels[:-1], cu.slope))


def _paper_pieces(seed, n_levels=60):
    scen = make_scenario("paper", seed)
    return scen, percell.per_task(scen, links(scen, scen.mds[scen.task_md[0]]), n_levels)


def test_staircase_dual_matches_its_definition():
    scen, pt = _paper_pieces(4)
    p = scen.params
    lams, mus = np.array([0.0, 0.03, 0.4]), np.array([0.0, 1e-10, 2e-9])
    grid = percell.staircase_dual(scen, pt, lams, mus)
    for a, lam in enumerate(lams):
        off, _ = percell.offload_price(pt, lam)
        for b, mu in enumerate(mus):
            uav, _ = percell.uav_compute_min(scen, mu)
            direct = np.sum(np.minimum(pt.md, off + np.minimum(uav, pt.dc))) - lam * p.N_c - mu * p.F_U
            assert grid[a, b] == pytest.approx(direct, rel=1e-12)


@pytest.mark.parametrize("seed", [0, 5])
def test_improved_multipliers_reach_the_dual_maximum(seed):
    scen, pt = _paper_pieces(seed)
    lam, mu = percell.improve_multipliers(scen, pt, 0.0, 0.0)
    found = percell.staircase_dual(scen, pt, [lam], [mu])[0, 0]
    # brute force: the concave dual on a fine grid around the found point and over the whole range
    top = np.max(pt.md)
    wide = percell.staircase_dual(scen, pt, np.linspace(0, top / scen.params.C_min, 201),
                                  np.linspace(0, top / scen.params.f_uav_min, 201))
    near = percell.staircase_dual(scen, pt, np.linspace(0.9 * lam, 1.1 * lam + 1e-9, 81),
                                  np.linspace(0.9 * mu, 1.1 * mu + 1e-18, 81))
    assert found >= wide.max() - 1e-9 * abs(found)
    assert found >= near.max() - 1e-6 * abs(found)
    # and the certified value there is a lower bound no smaller than at the start (0, 0)
    assert percell.lagrangian(scen, pt, lam, mu).value >= percell.lagrangian(scen, pt, 0.0, 0.0).value


def test_lines_near_the_price_are_a_subset_holding_the_nearest():
    scen, pt = _paper_pieces(2)
    cu = percell.cuts(scen, pt)
    lam = 0.07
    near = percell.near_price(cu, lam, 10)
    assert near.slope.shape == (len(pt.can), 11)
    assert np.all(near.slope[:, 0] == 0)
    for i in range(len(pt.can)):
        sel = set(near.slope[i].tolist())
        assert sel <= set(cu.slope[i].tolist())
        nearest = cu.slope[i, 1 + np.argmin(np.abs(np.log(cu.slope[i, 1:] / lam)))]
        assert nearest in sel
        assert np.array_equal(near.b[i], cu.b[i, np.searchsorted(cu.slope[i], near.slope[i])])


@pytest.mark.parametrize("seed", [1, 6])
def test_lagrangian_refines_only_where_it_can_matter(seed):
    scen, pt = _paper_pieces(seed, 80)
    p = scen.params
    for lam, mu in ((0.0, 0.0), (0.05, 1e-10), (0.6, 3e-9)):
        off = percell.refined_offload_price(scen, pt, lam)  # every task refined
        uav, _ = percell.uav_compute_min(scen, mu)
        full = np.sum(np.minimum(pt.md, off + np.minimum(uav, pt.dc))) - lam * p.N_c - mu * p.F_U
        assert percell.lagrangian(scen, pt, lam, mu).raw == pytest.approx(full, rel=1e-12)
