"""The model evaluator against hand-worked formulas, a plain loop, and invariants."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from formulations.core.grid import Grid, grid_from_cells
from formulations.core.model import DC, MD, UAV, Decision, Params, Scenario, evaluate, links, rate, site_costs
from formulations.core.model import evaluate as evaluate_at
from formulations.core.feasibility import random_decisions
from compare.testing import make_scenario

# Explicit constants of the hand-worked case (docs/model.md sections 3-4, paper table).
BETA0, H, B, N0_DBM = 1e-5, 50.0, 1e6, -174.0
KAPPA_M, KAPPA_U, F_DC, R_B, P_B = 1e-27, 1e-28, 10e9, 2e6, 1.0
EPS = 0.4


def one_task_scenario(site_distance=300.0):
    params = Params(S=1000.0, G=10, K=1, eps=EPS)
    grid = grid_from_cells(10, 10, [], 100.0)
    return Scenario(params=params, grid=grid, mds=[[100.0 + site_distance, 100.0]], uav_start=[100.0, 100.0],
                    task_md=[0], s=[2e6], o=[3e5], c=[2e9])


def hand_rate(C, p, d):
    g = BETA0 / (H**2 + d**2)
    n0 = 10 ** ((N0_DBM - 30) / 10)
    return C * B * math.log2(1 + p * g / (C * B * n0))


@pytest.mark.parametrize("site", [MD, UAV, DC])
def test_hand_worked_costs_per_site(site):
    scen = one_task_scenario()
    C, p_md, f_md, p_u, f_u = 1.5, 0.05, 1.2e9, 0.06, 1.6e9
    dec = Decision(site=[site], channels=[C], p_md=[p_md], f_md=[f_md], p_uav=[p_u], f_uav=[f_u])
    ev = evaluate(scen, dec)
    s, o, c, d = 2e6, 3e5, 2e9, 300.0
    up, dl = s / hand_rate(C, p_md, d), o / hand_rate(C, p_u, d)
    if site == MD:
        D, E = c / f_md, KAPPA_M * c * f_md**2
    elif site == UAV:
        D = up + c / f_u + dl
        E = p_md * up + KAPPA_U * c * f_u**2 + p_u * dl
    else:
        D = up + s / R_B + c / F_DC + o / R_B + dl
        E = p_md * up + P_B * s / R_B + p_u * dl
    assert ev.feasible
    assert ev.delay[0] == pytest.approx(D, rel=1e-12)
    assert ev.energy[0] == pytest.approx(E, rel=1e-12)
    assert float(ev.objective) == pytest.approx(D + EPS * E, rel=1e-12)


def loop_objective(scen, dec, q):
    """A plain per-task loop over docs/model.md section 4, independent of the model's arrays."""
    p = scen.params
    n0 = 10 ** ((p.N0_dBm_Hz - 30) / 10)
    total = 0.0
    for i in range(scen.n_tasks):
        j = int(scen.task_md[i])
        d = math.dist(q, scen.mds[j])
        g = p.beta0 / (p.h**2 + d**2)
        s, o, c = scen.s[i], scen.o[i], scen.c[i]
        x = dec.fractions[i]
        cost = 0.0
        if x[MD] > 0:
            f = dec.f_md[j]
            cost += x[MD] * (c / f + p.eps * p.kappa_md * c * f**2)
        if x[UAV] > 0 or x[DC] > 0:
            C = dec.channels[i]
            up = s / (C * p.B * math.log2(1 + dec.p_md[j] * g / (C * p.B * n0)))
            dl = o / (C * p.B * math.log2(1 + dec.p_uav[i] * g / (C * p.B * n0)))
            radio = dec.p_md[j] * up + dec.p_uav[i] * dl
            if x[UAV] > 0:
                f = dec.f_uav[i]
                cost += x[UAV] * (up + c / f + dl + p.eps * (radio + p.kappa_uav * c * f**2))
            if x[DC] > 0:
                cost += x[DC] * (up + s / p.R_b + c / p.f_dc + o / p.R_b + dl + p.eps * (radio + p.P_b * s / p.R_b))
        total += cost
    return total


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), preset=st.sampled_from(["paper", "small"]), partial=st.booleans())
def test_population_matches_plain_loop(seed, preset, partial):
    scen = make_scenario(preset, seed)
    rng = np.random.default_rng(seed)
    q = scen.uav_start
    pop = random_decisions(scen, links(scen, q), rng, 8)
    if partial:
        frac = rng.dirichlet(np.ones(3), size=pop.site.shape) * np.eye(3)[pop.site].clip(0.2, 1)
        frac = frac / frac.sum(-1, keepdims=True)
        allowed = links(scen, q).can_offload[scen.task_md]
        frac = np.where(allowed[None, :, None], frac, np.array([1.0, 0.0, 0.0]))
        filled = dict(channels=np.where(pop.channels > 0, pop.channels, 0.5), p_uav=np.where(pop.p_uav > 0, pop.p_uav, 0.05),
                      f_uav=np.where(pop.f_uav > 0, pop.f_uav, 1e9), p_md=np.where(pop.p_md > 0, pop.p_md, 0.05),
                      f_md=np.where(pop.f_md > 0, pop.f_md, 1e9))
        pop = Decision(site=frac, **filled)
    ev = evaluate(scen, pop, q)
    for k in range(8):
        ref = loop_objective(scen, pop[k], q)
        assert ev.objective[k] == pytest.approx(ref, rel=1e-12, abs=1e-300)
        single = evaluate(scen, pop[k], q)
        assert float(single.objective) == pytest.approx(ref, rel=1e-12, abs=1e-300)


def test_costs_finite_and_positive():
    for seed in range(10):
        scen = make_scenario("paper", seed)
        pop = random_decisions(scen, links(scen), np.random.default_rng(seed), 16)
        ev = evaluate(scen, pop)
        assert np.all(ev.feasible)
        assert np.all(np.isfinite(ev.cost)) and np.all(ev.cost > 0)
        assert np.all(ev.objective > 0)


@settings(max_examples=50, deadline=None)
@given(C=st.floats(0.05, 2.5), dC=st.floats(0.0, 1.0), p=st.floats(0.03, 0.07), dp=st.floats(0.0, 0.04),
       d=st.floats(0.0, 3000.0))
def test_more_channels_or_power_never_lengthen_a_transmission(C, dC, p, dp, d):
    params = Params()
    g = params.beta0 / (params.h**2 + d**2)
    r = rate(C, p, g, params)
    assert rate(C + dC, p, g, params) >= r * (1 - 1e-12)
    assert rate(C, p + dp, g, params) >= r * (1 - 1e-12)


def with_(dec, **changes):
    values = {k: np.array(getattr(dec, k), copy=True) for k in ("site", "channels", "p_md", "f_md", "p_uav", "f_uav")}
    for k, fn in changes.items():
        fn(values[k])
    return Decision(**values)


def busiest_position(scen):
    """The MD position from which the most tasks are in range (so budgets can bind)."""
    counts = [links(scen, q).can_offload[scen.task_md].sum() for q in scen.mds]
    return scen.mds[int(np.argmax(counts))]


def test_every_bound_and_budget_is_reported():
    scen = make_scenario("paper", 3, N_c=20.0)  # a budget that more than 8 tasks at C_max exceed
    q = busiest_position(scen)
    link = links(scen, q)
    base = random_decisions(scen, link, np.random.default_rng(0), 1)[0]
    evaluate = lambda scen, dec: evaluate_at(scen, dec, q)  # noqa: E731
    assert evaluate(scen, base).violations() == []
    p = scen.params
    i_off = int(np.flatnonzero(base.site != MD)[0])
    i_loc = int(np.flatnonzero(base.site == MD)[0])
    j_off, j_loc = int(scen.task_md[i_off]), int(scen.task_md[i_loc])
    cases = {
        "channels": dict(channels=lambda a: a.__setitem__(i_off, p.C_max * 1.01)),
        "p_md": dict(p_md=lambda a: a.__setitem__(j_off, p.p_md_min * 0.9)),
        "f_md": dict(f_md=lambda a: a.__setitem__(j_loc, p.f_md_max * 1.1)),
        "p_uav": dict(p_uav=lambda a: a.__setitem__(i_off, p.p_uav_max * 1.5)),
        "site": dict(site=lambda a: a.__setitem__(i_loc, 7)),
    }
    for name, change in cases.items():
        names = evaluate(scen, with_(base, **change)).violations()
        assert any(v.startswith(name + "[") for v in names), (name, names)
    # f_uav bound: put one offloadable task on the UAV with too low a frequency
    uav_task = with_(base, site=lambda a: a.__setitem__(i_off, UAV), f_uav=lambda a: a.__setitem__(i_off, 0.5e9))
    assert any(v.startswith("f_uav[") for v in evaluate(scen, uav_task).violations())
    # channel budget: every offloaded task at C_max, with enough of them
    off = np.flatnonzero(link.can_offload[scen.task_md])
    many = with_(base, site=lambda a: a.__setitem__(off, DC), channels=lambda a: a.__setitem__(off, p.C_max),
                 p_uav=lambda a: a.__setitem__(off, p.p_uav_min), p_md=lambda a: a.__setitem__(slice(None), p.p_md_min))
    assert len(off) * p.C_max > p.N_c, "the position needs more than 8 offloadable tasks"
    assert "channel_budget" in evaluate(scen, many).violations()
    # UAV CPU budget: 11 UAV tasks at f_uav_min exceed F_U = 10 GHz
    eleven = off[:11]
    cpu = with_(many, site=lambda a: a.__setitem__(eleven, UAV), f_uav=lambda a: a.__setitem__(eleven, p.f_uav_min),
                channels=lambda a: a.__setitem__(off, p.C_min))
    assert evaluate(scen, cpu).violations() == ["uav_cpu_budget"]
    # link: offloading from an MD out of range
    far = np.flatnonzero(~link.can_offload[scen.task_md])
    assert len(far)
    k = int(far[0])
    bad_link = with_(base, site=lambda a: a.__setitem__(k, DC), channels=lambda a: a.__setitem__(k, 0.1),
                     p_uav=lambda a: a.__setitem__(k, 0.05), p_md=lambda a: a.__setitem__(int(scen.task_md[k]), 0.05))
    assert f"link[{k}]" in evaluate(scen, bad_link).violations()


def liang_barsky_hits(p0, p1, cell_lo, cell_hi):
    """Does the open segment meet the open box? Independent clipping oracle."""
    t0, t1 = 0.0, 1.0
    d = np.subtract(p1, p0)
    for k in range(2):
        if d[k] == 0:
            if not (cell_lo[k] < p0[k] < cell_hi[k]):
                return False
            continue
        ta, tb = (cell_lo[k] - p0[k]) / d[k], (cell_hi[k] - p0[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
    return t1 - t0 > 1e-9


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_segment_traversal_matches_clipping_oracle(seed):
    rng = np.random.default_rng(seed)
    cells = rng.integers(0, 8, size=(rng.integers(1, 12), 2))
    grid = grid_from_cells(8, 8, cells, 1.0)
    p0, p1 = rng.uniform(0, 8, 2), rng.uniform(0, 8, 2)
    expected = any(liang_barsky_hits(p0, p1, c, c + 1) for c in np.unique(cells, axis=0))
    assert grid.segment_hits(p0, p1) == expected


def _open_hits_by_crossings(grid, p0, p1):
    """The vectorized crossing-parameter traversal (every piece's cell from its midpoint),
    which the compiled line-of-sight kernel replaced: a reference for it."""
    from formulations.core.grid import _MIN_PIECE, _crossing_parameters

    a, b = p0 / grid.cell, p1 / grid.cell
    t = _crossing_parameters(a, b)
    mids = 0.5 * (t[:, 1:] + t[:, :-1])
    pts = a[:, None, :] + mids[..., None] * (b - a)[:, None, :]
    return np.any(((t[:, 1:] - t[:, :-1]) > _MIN_PIECE) & ~grid.is_free(np.floor(pts).astype(np.int64)), axis=1)


def test_compiled_line_of_sight_equals_the_crossing_traversal():
    rng = np.random.default_rng(11)
    for size, cell in ((5, 1.0), (40, 100.0), (97, 0.37)):
        grid = Grid(rng.random((size, size)) < 0.3, cell)
        a = rng.uniform(-0.2, size + 0.2, (4000, 2)) * cell
        b = rng.uniform(-0.2, size + 0.2, (4000, 2)) * cell
        a[:1000], b[:1000] = np.round(a[:1000] / cell * 2) / 2 * cell, np.round(b[:1000] / cell * 2) / 2 * cell
        b[1000:2000, 0] = a[1000:2000, 0]  # vertical
        b[2000:3000] = a[2000:3000] + rng.integers(-3, 4, (1000, 2)) * cell  # through lattice points
        np.testing.assert_array_equal(grid.segments_hit(a, b), _open_hits_by_crossings(grid, a, b))


def test_link_models_blocked_and_nlos():
    base = make_scenario("paper", 5)
    res = {}
    for model in ("distance", "blocked", "nlos"):
        scen = Scenario(**{**base.__dict__, "params": base.params.with_(link_model=model)})
        res[model] = links(scen)
    assert np.all(res["distance"].los)
    los = res["blocked"].los
    assert not np.all(los), "scenario 5 should have some obstructed MDs"
    in_range = res["distance"].can_offload
    assert np.array_equal(res["blocked"].can_offload, in_range & los)
    assert np.array_equal(res["nlos"].can_offload, in_range)
    ratio = res["nlos"].gain / res["distance"].gain
    assert np.allclose(ratio[los], 1.0) and np.allclose(ratio[~los], 10 ** (-20 / 10))


def test_site_costs_shape_and_population_axis():
    scen = make_scenario("small", 1)
    pop = random_decisions(scen, links(scen), np.random.default_rng(1), 5)
    sc = site_costs(scen, pop, links(scen))
    assert sc.delay.shape == (5, scen.n_tasks, 3)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), preset=st.sampled_from(["paper", "small"]), n_gains=st.sampled_from([0, 1, 4]))
def test_chosen_rows_equal_the_one_hot_sum_of_the_full_table(seed, preset, n_gains):
    """Integer sites are costed at their chosen row only (``_chosen_costs``); the partial
    route weights the full three-row table (``site_costs``) by the one-hot fractions. Both
    must give the same floats, for raw decisions with invalid sites, zero channels, powers
    and frequencies (inf and nan costs), and at a leading axis of gain vectors."""
    from formulations.core.model import task_costs, with_gains

    scen = make_scenario(preset, seed % 50)
    rng = np.random.default_rng(seed)
    P, n, K = 7, scen.n_tasks, scen.K
    link = links(scen, rng.random(2) * scen.params.S)
    if n_gains:
        link = with_gains(link, link.gain * rng.uniform(0.5, 2.0, (n_gains, 1, K)))

    def values(shape, lo, hi):
        v = rng.uniform(lo, hi, shape)
        return np.where(rng.random(shape) < 0.1, 0.0, v)

    d = Decision(site=rng.integers(-1, 4, (P, n)), channels=values((P, n), 0.05, 2.5), p_md=values((P, K), 0.01, 0.2),
                 f_md=values((P, K), 1e8, 1e9), p_uav=values((P, n), 0.01, 1.0), f_uav=values((P, n), 1e8, 3e9))
    one_hot = Decision(site=d.fractions, channels=d.channels, p_md=d.p_md, f_md=d.f_md, p_uav=d.p_uav, f_uav=d.f_uav)
    for got, want in zip(task_costs(scen, d, link), task_costs(scen, one_hot, link)):
        assert got.shape == want.shape == ((n_gains,) if n_gains else ()) + (P, n)
        assert np.array_equal(got, want)


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 43, 128, 129, 200, 1000, 2503, 70001])
def test_compiled_pairwise_sum_is_numpys_sum(n):
    """The compiled kernels sum in numpy's order, so their floats are numpy's: rows of
    mixed magnitudes and signs, with zeros, summed both ways must be the same floats."""
    from formulations.core.model import pairwise_sum

    rng = np.random.default_rng(n)
    x = rng.standard_normal((20, n)) * np.exp(5 * rng.standard_normal((20, n)))
    x = np.where(rng.random((20, n)) < 0.3, 0.0, x)
    got = np.array([0.0 + pairwise_sum(row, 0, n) for row in x])
    assert np.array_equal(got, x.sum(axis=-1))


def _numpy_scale_into_budget(values, used, lower, budget):
    """The numpy expression of ``scale_into_budget`` (its definition, docs/model.md section 8)."""
    v = np.where(used, values, 0.0)
    m = used.sum(axis=-1, keepdims=True)
    total = v.sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = np.where(total > budget, (budget - m * lower) / (total - m * lower), 1.0)
    factor = np.clip(np.where(np.isnan(factor), 1.0, factor), 0.0, 1.0)
    return np.where(used, lower + (values - lower) * factor, values)


def test_a_row_of_used_entries_at_the_lower_bound_over_the_budget_is_scaled_as_numpy_does():
    """More used entries than the budget holds at the lower bound (``m lower > budget``), every
    one at ``lower``: the factor's denominator is 0, numpy's -inf clips to 0 and the entries
    stay at ``lower`` (the nlp starts of a large batch before its repair); no error."""
    from formulations.core.feasibility import normalize, scale_into_budget

    values = np.array([[0.5, 0.5, 0.5, 0.5, 0.5, 2.0], [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]])
    used = np.array([[True] * 5 + [False], [True] * 6])
    got = scale_into_budget(values, used, 0.5, 2.0)
    assert np.array_equal(got, _numpy_scale_into_budget(values, used, 0.5, 2.0)) and np.array_equal(got, values)
    scen = make_scenario("paper", 1, N_c=1.0)
    p, n = scen.params, scen.n_tasks
    assert n * p.C_min > p.N_c
    d = Decision(site=np.full(n, UAV), channels=np.full(n, p.C_min), p_md=np.full(scen.K, p.p_md_max),
                 f_md=np.full(scen.K, p.f_md_max), p_uav=np.full(n, p.p_uav_max), f_uav=np.full(n, p.f_uav_min))
    assert np.array_equal(normalize(scen, d).channels, np.full(n, p.C_min))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.sampled_from([1, 5, 43, 300]))
def test_compiled_repair_steps_give_the_numpy_expressions_floats(seed, n):
    """``scale_into_budget``, ``normalize`` and ``clipped`` are compiled; they must give the
    floats of their numpy expressions (so every stored result stays valid), for rows over,
    at and under the budget, with nan entries and invalid sites."""
    from formulations.core.feasibility import clipped, normalize, scale_into_budget

    rng = np.random.default_rng(seed)
    scen = make_scenario("paper", seed % 20)
    p, K = scen.params, scen.K
    values = rng.uniform(0.0, 3.0, (6, n)) * rng.choice([0.1, 1.0, 50.0], (6, 1))
    values[rng.random((6, n)) < 0.05] = np.nan
    used = rng.random((6, n)) < 0.7
    for lower, budget in ((0.05, 40.0), (p.f_uav_min, p.F_U), (0.5, 2.0)):
        got = scale_into_budget(values, used, lower, budget)
        assert np.array_equal(got, _numpy_scale_into_budget(values, used, lower, budget), equal_nan=True)
    n = scen.n_tasks
    d = Decision(site=rng.integers(-1, 4, (6, n)), channels=rng.uniform(0, 3, (6, n)), p_md=rng.uniform(0, 0.1, (6, K)),
                 f_md=rng.uniform(0, 3e9, (6, K)), p_uav=rng.uniform(0, 0.1, (6, n)), f_uav=rng.uniform(0, 3e9, (6, n)))
    d.channels[0, 0] = np.nan
    c = clipped(scen, d, d.site)
    assert np.array_equal(c.channels, np.clip(d.channels, p.C_min, p.C_max), equal_nan=True)
    assert np.array_equal(c.f_md, np.clip(d.f_md, p.f_md_min, p.f_md_max))
    got = normalize(scen, d)
    offloaded, on_uav, local = (d.site == 1) | (d.site == 2), d.site == 1, d.site == 0
    onehot = np.eye(K, dtype=bool)[scen.task_md]  # (n, K)
    uploads, computes = (np.any(mask[:, :, None] & onehot, axis=1) for mask in (offloaded, local))
    want = {"channels": np.where(offloaded, _numpy_scale_into_budget(d.channels, offloaded, p.C_min, p.N_c), 0.0),
            "f_uav": np.where(on_uav, _numpy_scale_into_budget(d.f_uav, on_uav, p.f_uav_min, p.F_U), 0.0),
            "p_uav": np.where(offloaded, d.p_uav, 0.0), "p_md": np.where(uploads, d.p_md, 0.0),
            "f_md": np.where(computes, d.f_md, 0.0)}
    for name, w in want.items():
        assert np.array_equal(getattr(got, name), w, equal_nan=True), name


def _numpy_excess_tasks(mask, cap, rng):
    """The numpy expression of ``excess_tasks``: the masked tasks of rank ``>= cap`` among the
    row's keys, keys drawn only when some row has more than ``cap``."""
    if not np.any(mask.sum(axis=-1) > cap):
        return np.zeros_like(mask)
    keys = np.where(mask, rng.random(mask.shape), np.inf)
    return mask & (np.argsort(np.argsort(keys, axis=-1), axis=-1) >= cap)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.sampled_from([0, 1, 5, 43, 300]), cap=st.integers(0, 12))
def test_compiled_excess_tasks_are_the_numpy_expressions_choice(seed, n, cap):
    """Same generator state in, the same tasks chosen and the same state out, as numpy's
    ``argsort`` of the keys; also when two keys of a row are equal (numpy's order decides)."""
    from formulations.core.feasibility import excess_tasks

    mask = np.random.default_rng(seed).random((4, 3, n)) < 0.6
    a, b = np.random.default_rng(seed + 1), np.random.default_rng(seed + 1)
    assert np.array_equal(excess_tasks(mask, cap, a), _numpy_excess_tasks(mask, cap, b))
    assert a.bit_generator.state == b.bit_generator.state

    class Tied:  # a generator whose keys repeat within every row
        def random(self, shape):
            return np.floor(np.random.default_rng(seed).random(shape) * 3) / 3

    assert np.array_equal(excess_tasks(mask, cap, Tied()), _numpy_excess_tasks(mask, cap, Tied()))


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_compiled_repair_is_normalize_of_clipped(seed):
    """The repair's last step clips and normalizes in one compiled pass: the floats of
    ``normalize(clipped(...))``'s numpy expressions, on a population with out-of-bound and
    nan entries, a broadcast channel row and leading axes."""
    from formulations.core.feasibility import _site_normalized

    rng = np.random.default_rng(seed)
    scen = make_scenario("paper", seed % 20)
    p, n, K = scen.params, scen.n_tasks, scen.K
    shape = (2, 5)
    d = Decision(site=rng.integers(-1, 4, shape + (n,)), channels=rng.uniform(-1, 4, n), p_md=rng.uniform(-0.1, 0.3, shape + (K,)),
                 f_md=rng.uniform(0, 4e9, shape + (K,)), p_uav=rng.uniform(-0.1, 0.3, shape + (n,)), f_uav=rng.uniform(0, 4e9, shape + (n,)))
    d.f_uav[0, 0, 0] = d.p_md[1, 2, 0] = np.nan
    got = _site_normalized(scen, d, d.site, clip=True)
    c = {name: np.broadcast_to(np.clip(getattr(d, name), lo, hi), shape + getattr(d, name).shape[-1:]) for name, lo, hi in
         (("channels", p.C_min, p.C_max), ("p_md", p.p_md_min, p.p_md_max), ("f_md", p.f_md_min, p.f_md_max),
          ("p_uav", p.p_uav_min, p.p_uav_max), ("f_uav", p.f_uav_min, p.f_uav_max))}
    offloaded, on_uav, local = (d.site == 1) | (d.site == 2), d.site == 1, d.site == 0
    onehot = np.eye(K, dtype=bool)[scen.task_md]
    uploads, computes = (np.any(mask[..., None] & onehot, axis=-2) for mask in (offloaded, local))
    want = {"channels": np.where(offloaded, _numpy_scale_into_budget(c["channels"], offloaded, p.C_min, p.N_c), 0.0),
            "f_uav": np.where(on_uav, _numpy_scale_into_budget(c["f_uav"], on_uav, p.f_uav_min, p.F_U), 0.0),
            "p_uav": np.where(offloaded, c["p_uav"], 0.0), "p_md": np.where(uploads, c["p_md"], 0.0),
            "f_md": np.where(computes, c["f_md"], 0.0)}
    assert np.array_equal(got.site, d.site)
    for name, w in want.items():
        assert np.array_equal(getattr(got, name), w, equal_nan=True), name


@pytest.mark.parametrize("seed", range(3))
def test_scored_objective_is_evaluates_objective_where_feasible(seed):
    """The heuristics' compiled score is ``evaluate``'s objective where it finds a decision
    feasible and inf elsewhere, float for float: repaired candidates (feasible) and raw ones
    breaking every kind of constraint (sites, bounds, budgets, forbidden links, nan)."""
    from formulations.core.feasibility import repair
    from formulations.core.model import scored_objective

    scen = make_scenario("paper", seed)
    rng = np.random.default_rng(seed)
    n, K, P = scen.n_tasks, scen.K, 60
    link = links(scen, scen.mds[seed])
    raw = Decision(site=rng.integers(-1, 4, (P, n)) * (rng.random((P, n)) < 0.5), channels=rng.uniform(0.0, 3.0, (P, n)),
                   p_md=rng.uniform(0.0, 0.12, (P, K)), f_md=rng.uniform(0.0, 3e9, (P, K)), p_uav=rng.uniform(0.0, 0.12, (P, n)),
                   f_uav=rng.uniform(0.0, 3e9, (P, n)))
    raw.f_uav[3, :] = np.nan
    raw.channels[4, :] = np.nan
    repaired = repair(scen, link, raw, rng)
    for d in (raw, repaired, random_decisions(scen, link, rng, P)):
        ev = evaluate(scen, d, link=link)
        want = np.where(ev.feasible, ev.objective, np.inf)
        assert np.array_equal(scored_objective(scen, d, link), want)
        assert np.array_equal(scored_objective(scen, d[0], link), want[0])
    repaired_scores = np.delete(scored_objective(scen, repaired, link), [3, 4])  # rows 3, 4 keep their nan
    assert np.isinf(scored_objective(scen, raw, link)).any() and np.isfinite(repaired_scores).all()
