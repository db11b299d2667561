"""Per-task, per-site optimal continuous costs with certified lower bounds (docs/formulations.md).

With the per-MD sharing of ``p_j`` and ``f_j`` relaxed to per-task copies, the cost of task
i (docs/model.md section 4, ``D + eps E``) splits into one-dimensional pieces:

- MD:      ``h_M(f) = c/f + eps kappa_M c f^2``, f in ``[f_md_min, f_md_max]``;
- uplink:  ``U(C, p) = s (1 + eps p) / r(C, p)``, p in ``[p_md_min, p_md_max]``;
- downlink ``W(C, p) = o (1 + eps p) / r(C, p)``, p in ``[p_uav_min, p_uav_max]``;
- UAV:     ``h_U(f) = c/f + eps kappa_U c f^2`` (+ a price ``mu f`` in the Lagrangian);
- DC:      the constant ``(s + o)/R_b + c/f_DC + eps P_b s/R_b``.

Each piece is strictly quasi-convex in its variable (proof in docs/formulations.md), so a
golden-section search keeps the minimiser inside a bracket ``[u, v]``; a certified lower
bound on the minimum is then the piece's decreasing part evaluated at ``v`` plus (or times)
its increasing part at ``u``. ``T(C) = min_p U + min_p W`` is non-increasing in C, which
gives the channel-level staircase: on ``[l_k, l_{k+1}]``, ``T(C) >= T(l_{k+1})``.
Every piece and its derivative come from the cost table ``formulations.core.costs``
(rates through ``formulations.core.model.rate``); tests check every piece against
``formulations.core.model.site_costs``.

A fleet (docs/model.md section 12; docs/formulations.md section 9): the radio pieces
depend on the serving UAV's gain, so they are taken per (task, UAV) *pair* ``p = u n + i``
(UAV-major; one UAV: ``p = i``), the MD, UAV-compute and DC pieces per task; the budget
prices ``lam``, ``mu`` are one per UAV (a float each for one UAV, U of them for a fleet).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from formulations.core import costs
from formulations.core.deadline import NEVER, Deadline
from formulations.core.model import Links, Scenario, rate

#: Golden-section iterations: the bracket shrinks by 0.618^48 ~ 1e-10.
GOLDEN_ITERS = 48
#: Relative safety margin subtracted from every certified bound (covers float64 rounding
#: of sums of a few hundred positive terms and the bracket comparisons; docs, section 6).
SAFETY = 1e-9
_PHI = (np.sqrt(5.0) - 1.0) / 2.0


def golden_bracket(fun, lo, hi, iters: int = GOLDEN_ITERS):
    """Vectorized golden-section search on a strictly quasi-convex ``fun`` over ``[lo, hi]``.

    Returns ``(u, v, x)``: a bracket that contains the minimiser and the best point found.
    ``lo``/``hi`` broadcast to the shape of the problem.
    """
    a, b = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    a, b = a.copy(), b.copy()
    x1 = b - _PHI * (b - a)
    x2 = a + _PHI * (b - a)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(iters):
        left = f1 <= f2  # the minimiser is in [a, x2]: drop (x2, b]; else drop [a, x1)
        a = np.where(left, a, x1)
        b = np.where(left, x2, b)
        kept, f_kept = np.where(left, x1, x2), np.where(left, f1, f2)
        new = np.where(left, b - _PHI * (b - a), a + _PHI * (b - a))
        f_new = fun(new)
        x1, f1 = np.where(left, new, kept), np.where(left, f_new, f_kept)
        x2, f2 = np.where(left, kept, new), np.where(left, f_kept, f_new)
    x = np.where(f1 <= f2, x1, x2)
    return np.minimum(a, x), np.maximum(b, x), x


@dataclass(frozen=True, kw_only=True, eq=False)
class PerTask:
    """The per-task pieces at one UAV position (or a fleet's), on the channel levels
    ``levels`` (m+1,).

    ``md`` (n,) lower bound of ``min h_M``, ``f_md`` its minimiser; ``dc`` (n,) the DC
    constant; ``c``, ``s``, ``o`` (n,) the tasks. Per pair (task ``task[p]`` served by UAV
    ``uav[p]``; one UAV: the tasks themselves): ``offload`` (pairs, m+1) lower bound of
    ``T(l)`` (inf where the MD cannot offload to that UAV), ``offload_ub`` the value at the
    found powers, ``p_up``/``p_down`` those powers, ``can`` bool, ``gain``; ``n_uav`` the UAVs.
    """

    eps: float
    levels: np.ndarray
    md: np.ndarray
    f_md: np.ndarray
    offload: np.ndarray
    offload_ub: np.ndarray
    p_up: np.ndarray
    p_down: np.ndarray
    dc: np.ndarray
    can: np.ndarray
    c: np.ndarray
    s: np.ndarray
    o: np.ndarray
    gain: np.ndarray
    task: np.ndarray
    uav: np.ndarray
    n_uav: int = 1

    def pair_prices(self, price) -> np.ndarray:
        """A price per UAV (a float for one UAV, U of them) as one per pair (pairs,)."""
        return np.broadcast_to(np.asarray(price, dtype=float), (self.n_uav,))[self.uav]


def channel_levels(C_min: float, C_max: float, n_levels: int) -> np.ndarray:
    """``n_levels + 1`` geometric levels ``l_0 = C_min < ... < l_m = C_max``."""
    lv = np.geomspace(C_min, C_max, n_levels + 1)
    lv[0], lv[-1] = C_min, C_max
    return lv


#: Certification of a golden bracket: widen by this share of the interval, then require the
#: derivative's sign at the widened ends to exceed this relative size (docs, section 2).
_WIDEN, _SIGN_TOL = 1e-7, 1e-9


def certified_ends(u, v, lo, hi, slope):
    """``[u, v]`` widened by ``_WIDEN (hi - lo)`` and whether each widened end is certain:
    the derivative's sign there (``slope(x) -> (value, scale)``) is beyond ``_SIGN_TOL *
    scale``, negative on the left and positive on the right, or the end is the interval's."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    w = _WIDEN * (hi - lo)
    u2, v2 = np.maximum(lo, u - w), np.minimum(hi, v + w)
    left_ok, right_ok = u2 <= lo, v2 >= hi
    if not np.all(left_ok):
        du, su = slope(u2)
        left_ok = left_ok | (du < -_SIGN_TOL * su)
    if not np.all(right_ok):
        dv, sv = slope(v2)
        right_ok = right_ok | (dv > _SIGN_TOL * sv)
    return u2, v2, left_ok, right_ok


def certified_bracket(u, v, lo, hi, slope):
    """A bracket that provably contains the minimiser of a function whose derivative changes
    sign once (from - to +): ``certified_ends``, an uncertain end moved to the interval's end."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    u2, v2, left_ok, right_ok = certified_ends(u, v, lo, hi, slope)
    return np.where(left_ok, u2, lo), np.where(right_ok, v2, hi)


def bracket_from_guesses(guesses, fun, slope, lo, hi):
    """Certified brackets (1-D arrays) around cheap guesses of the minimiser, golden search
    where none is certain. ``guesses`` are functions ``idx -> candidates at entries idx``,
    tried in order on the entries not yet certified; a candidate ``x`` (clipped to
    ``[lo, hi]``) is accepted when both ends of ``certified_ends(x, x)`` are certain, which
    proves the minimiser within ``_WIDEN (hi - lo)`` of it. ``fun(t, idx)``, ``slope(t, idx)``
    evaluate at entries ``idx``. Returns ``(u, v, x)`` like ``golden_bracket``."""
    u, v, x = lo.copy(), hi.copy(), hi.copy()
    todo = slice(None)  # every entry (a slice: no copies) until a guess certifies some
    for guess in guesses:
        if isinstance(todo, np.ndarray) and not len(todo):
            break
        t_lo, t_hi = lo[todo], hi[todo]
        cand = guess(todo)
        cand = np.clip(np.where(np.isnan(cand), t_lo, cand), t_lo, t_hi)
        cu, cv, left_ok, right_ok = certified_ends(cand, cand, t_lo, t_hi, lambda t, ix=todo: slope(t, ix))
        ok = left_ok & right_ok
        todo = np.arange(len(lo))[todo]
        done = todo[ok]
        u[done], v[done], x[done] = cu[ok], cv[ok], cand[ok]
        todo = todo[~ok]
    if not isinstance(todo, np.ndarray):
        todo = np.arange(len(lo))
    if len(todo):
        t_lo, t_hi = lo[todo], hi[todo]
        gu, gv, gx = golden_bracket(lambda t: fun(t, todo), t_lo, t_hi)
        u[todo], v[todo] = certified_bracket(gu, gv, t_lo, t_hi, lambda t: slope(t, todo))
        x[todo] = gx
    return u, v, x


def lambert_w0(z: np.ndarray, iters: int = 8) -> np.ndarray:
    """Principal branch of Lambert W (``w e^w = z``, ``w >= -1``) for real ``z >= -1/e``.

    Halley's iteration from the branch-point series ``-1 + q - q^2/3``, ``q = sqrt(2 (e z + 1))``
    (below 1) or ``log1p(z)``; ``scipy.special.lambertw`` is complex-valued and ~10x slower.
    Callers certify what they use it for, so an inaccurate entry costs time, never validity.
    """
    z = np.asarray(z, dtype=float)
    q = np.sqrt(np.maximum(2.0 * (np.e * z + 1.0), 0.0))
    w = np.where(z < 1.0, -1.0 + q - q * q / 3.0, np.log1p(np.maximum(z, 0.0)))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for _ in range(iters):
            ew = np.exp(w)
            r = w * ew - z
            w1 = w + 1.0
            step = r / (ew * w1 - (w + 2.0) * r / (2.0 * w1))
            w = np.where(w1 > 0, w - step, w)
    return w


def radio_argmin(gain, C, eps, params):
    """The unconstrained minimiser of ``(1 + eps p) / r(C, p)`` over ``p >= 0`` (closed form).

    ``psi(p) = eps (1 + a p) ln(1 + a p) - a (1 + eps p)`` (module doc of ``_radio_min``) is
    zero where ``y = 1 + a p`` solves ``y ln y - y = k``, ``k = a / eps - 1 > -1``: with
    ``y = e^(t + 1)``, ``t e^t = k / e``, so ``t = W0(k / e)`` (Lambert W, principal branch,
    ``t > -1`` so ``y > 1``) and ``p* = expm1(1 + t) / a``. At ``eps = 0`` the cost falls in
    p everywhere (``p* = inf``).
    """
    a = gain / (C * params.B * params.N0)
    if eps == 0:
        return np.full(np.shape(a), np.inf)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        t = lambert_w0((a / eps - 1.0) / np.e)
        return np.expm1(1.0 + t) / a


def _radio_min(bits, gain, C, p_lo, p_hi, eps, params):
    """``min_p bits (1 + eps p) / r(C, p)`` over ``[p_lo, p_hi]``: (lower bound, value, argmin).

    Strictly quasi-convex in p: the derivative has the sign of ``eps r - (1 + eps p) dr/dp``
    (``costs.shannon_rate_slope``), i.e. of ``psi(p) = eps (1 + a p) ln(1 + a p) - a (1 + eps p)``,
    ``a = g / (C B N0)``, and ``psi`` is increasing (docs, section 2). The minimiser is
    ``p_hi`` (usual: full power) or ``radio_argmin`` clipped to the interval, certified by
    ``bracket_from_guesses`` (golden search where neither is certain). On the
    certified bracket ``[u, v]`` the numerator is >= its value at u and the rate <= its value
    at v, so ``bits (1 + eps u) / r(C, v)`` is a lower bound.
    """
    shape = np.broadcast(bits, gain, C).shape
    bits, gain, C = (np.broadcast_to(np.asarray(t, dtype=float), shape).reshape(-1) for t in (bits, gain, C))

    def fun(p, idx=()):
        return bits[idx] * (1.0 + eps * p) / rate(C[idx], p, gain[idx], params)

    def slope(p, idx=()):
        c, g = C[idx], gain[idx]
        pos, neg = eps * rate(c, p, g, params), (1.0 + eps * p) * costs.shannon_rate_slope(c, p, g, params)
        return pos - neg, pos + neg

    lo, hi = np.full(bits.shape, float(p_lo)), np.full(bits.shape, float(p_hi))
    guesses = (lambda idx: hi[idx], lambda idx: radio_argmin(gain[idx], C[idx], eps, params))
    u, v, x = bracket_from_guesses(guesses, fun, slope, lo, hi)
    r_v = rate(C, v, gain, params)
    lb = bits * (1.0 + eps * u) / r_v
    value = bits * (1.0 + eps * x) / r_v  # x == v at full power, the usual case
    moved = np.flatnonzero(x != v)
    value[moved] = fun(x[moved], moved)
    return lb.reshape(shape), value.reshape(shape), x.reshape(shape)


def compute_argmin(c, kappa, eps, mu, iters: int = 30):
    """The minimiser over ``f > 0`` of ``c/f + eps kappa c f^2 + mu f``: the root of the
    increasing convex ``g(f) = 2 eps kappa c f^3 + mu f^2 - c`` (``costs.compute_slope`` times
    ``f^2``), by Newton's method from ``min(cbrt(1 / (2 eps kappa)), sqrt(c / mu))``, where
    each term alone gives a root, so the start is right of the root and Newton descends to
    it monotonically (stopping when no step exceeds 1e-15 f). ``inf`` when ``eps kappa = mu = 0``."""
    c, mu = np.broadcast_arrays(np.asarray(c, dtype=float), np.asarray(mu, dtype=float))
    ek = eps * kappa
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.minimum(np.cbrt(1.0 / (2.0 * ek)) if ek > 0 else np.inf, np.sqrt(c / mu))
        finite = np.isfinite(f)
        f, cf, mf = f[finite], c[finite], mu[finite]
        for _ in range(iters):
            f2 = f * f
            step = (2.0 * ek * cf * f2 * f + mf * f2 - cf) / (6.0 * ek * cf * f2 + 2.0 * mf * f)
            f = f - step
            if not np.any(np.abs(step) > 1e-15 * f):
                break
    out = np.full(c.shape, np.inf)
    out[finite] = f
    return out


def _compute_min(c, kappa, eps, f_lo, f_hi, mu=0.0):
    """``min_f c/f + eps kappa c f^2 + mu f`` over ``[f_lo, f_hi]``: (lower bound, argmin).

    Convex (``costs.compute``, ``costs.compute_slope``); the minimiser is ``compute_argmin``
    clipped to the interval, certified by ``bracket_from_guesses`` (golden search where it
    fails); on the certified bracket ``[u, v]`` the bound is ``c/v + eps kappa c u^2 + mu u``.
    """
    c, mu = np.broadcast_arrays(np.asarray(c, dtype=float), np.asarray(mu, dtype=float))
    shape = c.shape
    c, mu = c.reshape(-1), mu.reshape(-1)

    def fun(f, idx):
        return costs.weighted(costs.compute(c[idx], f, kappa), eps) + mu[idx] * f

    def slope(f, idx):
        rising, falling = costs.compute_slope(c[idx], f, kappa, eps)
        pos, neg = rising + mu[idx], falling
        return pos - neg, pos + neg

    lo, hi = np.full(c.shape, float(f_lo)), np.full(c.shape, float(f_hi))
    guess = (lambda idx: compute_argmin(c[idx], kappa, eps, mu[idx]),)
    u, v, x = bracket_from_guesses(guess, fun, slope, lo, hi)
    falling, _ = costs.compute(c, v, kappa)
    _, rising = costs.compute(c, u, kappa)
    return (falling + eps * rising + mu * u).reshape(shape), x.reshape(shape)


def uav_compute_min(scenario: Scenario, mu=0.0):
    """Lower bound and argmin of ``c/f^U + eps kappa_U c (f^U)^2 + mu f^U`` per task (n,)."""
    p = scenario.params
    return _compute_min(scenario.c, p.kappa_uav, p.eps, p.f_uav_min, p.f_uav_max, mu)


def uav_compute_cost(scenario: Scenario, f):
    """``c/f + eps kappa_U c f^2`` at frequencies ``f`` (..., n) (UAV compute part of D + eps E)."""
    p = scenario.params
    return costs.weighted(costs.compute(scenario.c, f, p.kappa_uav), p.eps)


def per_task(scenario: Scenario, link: Links, n_levels: int = 600) -> PerTask:
    """Every per-task piece at the position of ``link``, the radio pieces per (task, UAV)
    pair for a fleet's links (see the module doc)."""
    p = scenario.params
    eps = p.eps
    lv = channel_levels(p.C_min, p.C_max, n_levels)
    j = scenario.task_md
    U, n = link.n_uav, scenario.n_tasks
    task, uav = np.tile(np.arange(n), U), np.repeat(np.arange(U), n)
    gain = link.uav_gain()[uav, j[task]]
    g = gain[:, None]
    s, o = scenario.s[task][:, None], scenario.o[task][:, None]
    can = link.uav_can()[uav, j[task]]
    shape = (len(task), len(lv))
    up_lb, up_val, p_up, dn_lb, dn_val, p_dn = (np.full(shape, np.inf) for _ in range(6))
    if np.any(can):
        up_lb[can], up_val[can], p_up[can] = _radio_min(s[can], g[can], lv[None, :], p.p_md_min, p.p_md_max, eps, p)
        dn_lb[can], dn_val[can], p_dn[can] = _radio_min(o[can], g[can], lv[None, :], p.p_uav_min, p.p_uav_max, eps, p)
    md_lb, f_md = _compute_min(scenario.c, p.kappa_md, eps, p.f_md_min, p.f_md_max)
    dc = costs.weighted(costs.dc_cost(scenario.s, scenario.o, scenario.c, costs.NO_RADIO, p), eps)
    return PerTask(
        eps=eps, levels=lv, md=md_lb, f_md=f_md,
        offload=up_lb + dn_lb, offload_ub=up_val + dn_val,
        p_up=p_up, p_down=p_dn, dc=dc, can=can, c=scenario.c, s=scenario.s, o=scenario.o, gain=gain, task=task, uav=uav,
        n_uav=U,
    )


def offload_at(scenario: Scenario, pt: PerTask, rows: np.ndarray, C: np.ndarray):
    """Lower bound and value of ``T(C) = min_p U + min_p W`` for the pairs (tasks) ``rows`` at channels ``C``."""
    p = scenario.params
    g, s, o = pt.gain[rows], pt.s[pt.task[rows]], pt.o[pt.task[rows]]
    up_lb, up_val, _ = _radio_min(s, g, C, p.p_md_min, p.p_md_max, p.eps, p)
    dn_lb, dn_val, _ = _radio_min(o, g, C, p.p_uav_min, p.p_uav_max, p.eps, p)
    return up_lb + dn_lb, up_val + dn_val


def offload_price(pt: PerTask, lam):
    """``min_k T_lb(l_{k+1}) + lam l_k`` per pair (pairs,) at each UAV's price ``lam`` and
    its level index k (the staircase)."""
    vals = pt.offload[:, 1:] + pt.pair_prices(lam)[:, None] * pt.levels[:-1]
    k = np.argmin(vals, axis=-1)
    return np.take_along_axis(vals, k[..., None], axis=-1)[..., 0], k


def refined_offload_price(scenario: Scenario, pt: PerTask, lam, rounds: int = 2, split: int = 8,
                          tasks: np.ndarray | None = None):
    """A certified lower bound on ``min_{C in [C_min, C_max]} T(C) + lam C`` per pair
    (pairs,) at its UAV's price, for the offloadable pairs ``tasks`` (default all; inf
    elsewhere).

    One-dimensional branch and bound on the staircase: an interval ``[a, b]`` has the bound
    ``T_lb(b) + lam a``; ``UB`` is the best value ``T(l) + lam l`` seen at a level. Intervals
    whose bound exceeds ``UB`` cannot hold the minimum and are dropped; the others are split
    into ``split`` geometric pieces, ``rounds`` times. The result is the least bound of the
    surviving intervals, so it stays a lower bound while the interval gap shrinks by
    ``split^rounds``.
    """
    n = len(pt.can)
    out = np.full(n, np.inf)
    rows = np.flatnonzero(pt.can) if tasks is None else np.asarray(tasks, dtype=np.int64)
    if not len(rows):
        return out
    price = pt.pair_prices(lam)
    lv = pt.levels
    task = np.repeat(rows, len(lv) - 1)
    a = np.tile(lv[:-1], len(rows))
    b = np.tile(lv[1:], len(rows))
    bound = pt.offload[rows, 1:].reshape(-1) + price[task] * a
    ub = np.full(n, np.inf)
    ub[rows] = np.min(pt.offload_ub[rows] + price[rows, None] * lv, axis=1)
    for _ in range(rounds):
        keep = bound <= ub[task] * (1 + 1e-12)
        task, a, b = task[keep], a[keep], b[keep]
        grid = a[:, None] * (b / a)[:, None] ** (np.arange(split + 1) / split)
        grid[:, 0], grid[:, -1] = a, b
        t_rows = np.repeat(task, split)
        lo_pts, hi_pts = grid[:, :-1].reshape(-1), grid[:, 1:].reshape(-1)
        t_lb, t_val = offload_at(scenario, pt, t_rows, hi_pts)
        np.minimum.at(ub, t_rows, t_val + price[t_rows] * hi_pts)
        task, a, b, bound = t_rows, lo_pts, hi_pts, t_lb + price[t_rows] * lo_pts
    np.minimum.at(out, task, bound)
    return out


@dataclass(frozen=True, kw_only=True)
class LagrangeBound:
    """A certified lower bound ``value`` from weak duality at multipliers ``lam``, ``mu`` (a
    float each for one UAV, a tuple of one per UAV for a fleet).

    ``site`` (n,) is each task's best site under those prices (a rounding of the bound), one
    of the ``2U + 1`` sites of ``formulations.core.model.fleet_sites`` (one UAV: MD, UAV, DC).
    """

    value: float
    raw: float
    lam: float | tuple
    mu: float | tuple
    site: np.ndarray


def uav_prices(price, n_uav: int) -> np.ndarray:
    """Budget prices as one non-negative float per UAV (a float serves one UAV)."""
    return np.maximum(np.broadcast_to(np.asarray(price, dtype=float), (n_uav,)), 0.0)


def reported_prices(prices: np.ndarray):
    """Prices as a bound reports them: a float for one UAV, a tuple for a fleet."""
    return float(prices[0]) if len(prices) == 1 else tuple(float(v) for v in prices)


def pair_compute_min(scenario: Scenario, pt: PerTask, mu) -> np.ndarray:
    """``uav_compute_min`` per pair (pairs,) at its UAV's price ``mu`` (the piece depends on
    the task and the price only)."""
    mus = uav_prices(mu, pt.n_uav)
    uav, _ = uav_compute_min(scenario, mus[:, None])
    return uav.reshape(-1)


def site_options(pt: PerTask, off: np.ndarray, uav: np.ndarray) -> np.ndarray:
    """(n, 2U + 1): each task's cost at its ``2U + 1`` sites (``fleet_sites``) from the pairs'
    channel prices ``off`` and UAV compute prices ``uav`` (pairs,): its MD piece, then per
    UAV u ``off + uav`` (on u) and ``off + dc`` (via u)."""
    n = len(pt.md)
    via = np.stack([off + uav, off + pt.dc[pt.task]], axis=-1).reshape(pt.n_uav, n, 2)
    return np.concatenate([pt.md[:, None], via.transpose(1, 0, 2).reshape(n, 2 * pt.n_uav)], axis=1)


def lagrangian(scenario: Scenario, pt: PerTask, lam, mu) -> LagrangeBound:
    """Weak-duality bound (docs/formulations.md, sections 4 and 9), valid for any
    ``lam, mu >= 0`` (one pair per UAV for a fleet):

    ``L = sum_i min(md_i, min_u off_iu(lam_u) + min(uav_i(mu_u), dc_i)) - sum_u (lam_u N_c +
    mu_u F_U)``, with ``off_iu(lam)`` a certified bound of ``min_C T_iu(C) + lam C`` (the
    pair's staircase at UAV u's gain) and ``uav_i(mu)`` the certified bound of ``min_f h_U(f)
    + mu f``. ``off_iu`` is the staircase price (``offload_price``), sharpened by
    ``refined_offload_price`` (the larger of the two valid bounds) for the contested pairs,
    those with ``md_i > off_iu + min(uav_i, dc_i)``: elsewhere the pair cannot attain the
    minimum and a larger ``off_iu`` cannot change it. A relative margin ``SAFETY`` covers
    float64 rounding.
    """
    lams, mus = uav_prices(lam, pt.n_uav), uav_prices(mu, pt.n_uav)
    options = priced_site_options(scenario, pt, lams, mus)
    site = np.argmin(options, axis=-1)
    value, raw = dual_value(scenario, np.min(options, axis=-1), lams, mus)
    return LagrangeBound(value=value, raw=raw, lam=reported_prices(lams), mu=reported_prices(mus), site=site)


def priced_site_options(scenario: Scenario, pt: PerTask, lams: np.ndarray, mus: np.ndarray) -> np.ndarray:
    """(n, 2U + 1): each task's priced cost at its sites (``site_options``) at the UAVs'
    prices ``lams``, ``mus`` (U,), the contested pairs' channel prices refined
    (``lagrangian``). Every entry depends on its own pair only."""
    off, _ = offload_price(pt, lams)
    uav = pair_compute_min(scenario, pt, mus)
    md, dc = pt.md[pt.task], pt.dc[pt.task]
    contested = np.flatnonzero(pt.can & (md > off + np.minimum(uav, dc)))
    off[contested] = np.maximum(off[contested], refined_offload_price(scenario, pt, lams, tasks=contested)[contested])
    return site_options(pt, off, uav)


def dual_value(scenario: Scenario, best: np.ndarray, lams: np.ndarray, mus: np.ndarray) -> tuple[float, float]:
    """``(value, raw)``: the dual ``raw = sum best - sum_u (lam_u N_c + mu_u F_U)`` of the
    tasks' least priced costs ``best`` (n,), and ``value`` = raw less the ``SAFETY`` margin."""
    p = scenario.params
    raw = float(np.sum(best) - np.sum(lams * p.N_c) - np.sum(mus * p.F_U))
    margin = SAFETY * float(np.sum(np.abs(best)) + np.sum(lams * p.N_c) + np.sum(mus * p.F_U))
    return raw - margin, raw


def staircase_dual(scenario: Scenario, pt: PerTask, lams: np.ndarray, mus: np.ndarray,
                   stairs: Staircase | None = None, *, uav: int = 0, floor: np.ndarray | None = None,
                   others: float = 0.0) -> np.ndarray:
    """The staircase dual on the grid ``lams x mus`` of UAV ``uav``'s prices (a (len(lams),
    len(mus)) array):

    ``D(lam, mu) = sum_i min(floor_i, off_i(lam) + min(uav_i(mu), dc_i)) - lam N_c - mu F_U
    - others`` over the pairs of UAV ``uav``, with the plain staircase price ``off_i(lam) =
    min_k T_lb(l_{k+1}) + lam l_k`` (``staircase_support``; ``offload_price``) instead of
    ``lagrangian``'s refined one: a lower bound too, cheaper, and concave in ``(lam, mu)`` (a
    sum of minima of concave functions minus a linear term). ``floor`` (n,): each task's
    cost without this UAV (default ``md``: one UAV); ``others``: the other UAVs' priced
    budgets (``block_floor``). No safety margin: it chooses multipliers, it is not reported.
    ``stairs``: ``offload_stairs(pt, uav)``, prepared once for repeated calls.
    """
    p = scenario.params
    lams, mus = np.asarray(lams, dtype=float), np.asarray(mus, dtype=float)
    pairs = np.flatnonzero(pt.can & (pt.uav == uav))
    rows = pt.task[pairs]
    floor = pt.md if floor is None else floor
    alone = np.ones(len(floor), dtype=bool)
    alone[rows] = False
    fixed_md = float(np.sum(floor[alone]))
    stairs = stairs or offload_stairs(pt, uav)
    off = stairs.support(np.broadcast_to(lams, (len(rows), len(lams)))).T
    uav_cost, _ = uav_compute_min(scenario, mus[:, None])
    md, dc = floor[rows], pt.dc[rows]
    fixed = np.minimum(md, off + dc)  # (lams, rows)
    via_uav = off[:, None, :] + uav_cost[None, :, rows]  # (lams, mus, rows)
    total = np.sum(np.minimum(fixed[:, None, :], via_uav), axis=-1) + fixed_md
    return total - lams[:, None] * p.N_c - mus[None, :] * p.F_U - others


def offload_stairs(pt: PerTask, uav: int = 0) -> Staircase:
    """The staircase ``T_lb(l_{k+1})`` over ``l_k`` of UAV ``uav``'s pairs that can offload."""
    return Staircase(pt.offload[pt.can & (pt.uav == uav), 1:], pt.levels[:-1])


def block_floor(scenario: Scenario, pt: PerTask, lams: np.ndarray, mus: np.ndarray, uav: int) -> tuple[np.ndarray, float]:
    """Each task's staircase-priced cost without UAV ``uav`` (n,), ``min(md_i, min_{v != uav}
    off_iv(lam_v) + min(uav_i(mu_v), dc_i))``, and the other UAVs' priced budgets ``sum_{v !=
    uav} lam_v N_c + mu_v F_U``: what ``staircase_dual`` holds fixed while it searches UAV
    ``uav``'s prices."""
    p = scenario.params
    off, _ = offload_price(pt, lams)
    options = site_options(pt, np.where(pt.uav == uav, np.inf, off), pair_compute_min(scenario, pt, mus))
    others = np.arange(pt.n_uav) != uav
    return np.min(options, axis=-1), float(np.sum(lams[others] * p.N_c) + np.sum(mus[others] * p.F_U))


#: Grid points per coordinate and zoom rounds of ``improve_multipliers``.
DUAL_POINTS, DUAL_ROUNDS = 17, 6


def improve_multipliers(scenario: Scenario, pt: PerTask, lam, mu, points: int = DUAL_POINTS, rounds: int = DUAL_ROUNDS,
                        deadline: Deadline = NEVER):
    """Multipliers at least as good as ``(lam, mu)`` for ``staircase_dual`` (concave): UAV by
    UAV (one sweep; one UAV: one step), a grid of ``points x points`` over ``[lam_u / 2, 2
    lam_u] x [mu_u / 2, 2 mu_u]`` (from 0 to ``max_i md_i / C_min`` resp. ``max_i md_i /
    f_U,min`` for a zero start: beyond those nothing is offloaded, resp. sent to the UAV),
    zoomed ``rounds`` times onto the cells around its best point, the other UAVs' prices held
    (``block_floor``), no round started once ``deadline`` has passed. Returns the best prices
    evaluated, the start included, as ``LagrangeBound`` reports them. Any prices give a valid
    bound through ``lagrangian``; this only chooses them (docs/formulations.md, sections 4
    and 9).
    """
    lams, mus = uav_prices(lam, pt.n_uav).copy(), uav_prices(mu, pt.n_uav).copy()
    for u in range(pt.n_uav):
        floor, others = (None, 0.0) if pt.n_uav == 1 else block_floor(scenario, pt, lams, mus, u)
        lams[u], mus[u] = _improve_block(scenario, pt, float(lams[u]), float(mus[u]), u, floor, others, points, rounds,
                                         deadline)
    return reported_prices(lams), reported_prices(mus)


def _improve_block(scenario: Scenario, pt: PerTask, lam: float, mu: float, uav: int, floor, others: float, points: int,
                   rounds: int, deadline: Deadline) -> tuple[float, float]:
    """``improve_multipliers``'s grid search over UAV ``uav``'s prices (``staircase_dual``)."""
    p = scenario.params
    if not np.any(pt.can & (pt.uav == uav)):
        return lam, mu
    top = float(np.max(pt.md, initial=0.0))
    ranges = [(x / 2, 2 * x) if x > 0 else (0.0, top / scale) for x, scale in ((lam, p.C_min), (mu, p.f_uav_min))]
    stairs = offload_stairs(pt, uav)

    def dual(lams, mus):
        return staircase_dual(scenario, pt, lams, mus, stairs, uav=uav, floor=floor, others=others)

    best_value, best = float(dual([lam], [mu])[0, 0]), (lam, mu)
    for _ in range(rounds):
        if deadline.expired():
            break
        grids = [np.linspace(lo, hi, points) for lo, hi in ranges]
        values = dual(*grids)
        a, b = np.unravel_index(np.argmax(values), values.shape)
        if values[a, b] > best_value:
            best_value, best = float(values[a, b]), (float(grids[0][a]), float(grids[1][b]))
        ranges = [(g[max(j - 1, 0)], g[min(j + 1, points - 1)]) for g, j in ((grids[0], a), (grids[1], b))]
    return best


@dataclass(frozen=True, kw_only=True, eq=False)
class Cuts:
    """Linear under-estimators shared by ``relax`` and ``exact`` (docs/formulations.md, s. 3).

    Channel cost of an offloaded task (o_i = x_UAV + x_DC): ``t_i >= b[i, s] o_i - slope[i, s]
    C_i`` for every s, with ``C_min o_i <= C_i <= l_{m-1} o_i``; ``b[i, s] = min_k T_lb(l_{k+1})
    + slope[i, s] l_k``, so every staircase point lies above every line. UAV compute (in GHz,
    seconds): ``h_U(F/x) x >= (h(f0) - f0 h'(f0)) x + h'(f0) F`` at tangent points f0. Rows are
    ``PerTask``'s pairs (one UAV: its tasks).
    """

    slope: np.ndarray
    b: np.ndarray
    C_hi: float
    f0: np.ndarray
    tangent_value: np.ndarray
    tangent_slope: np.ndarray


#: Elements of the temporary array per block of ``_support_brute`` (bounds its memory).
_BLOCK = 1 << 21


def _support_brute(T, lv, slope):
    """``min_k T[i, k] + slope[i, s] lv[k]`` over every k, in blocks of rows (bounded memory)."""
    n, m = T.shape
    b = np.empty(slope.shape)
    step = max(1, _BLOCK // max(1, slope.shape[1] * m))
    for i in range(0, n, step):
        rows = slice(i, i + step)
        b[rows] = np.min(T[rows, None, :] + slope[rows, :, None] * lv[None, None, :], axis=-1)
    return b


class Staircase:
    """Rows ``T`` (n, m) over increasing levels ``lv`` (m,), prepared for
    ``support(slope) = min_k T[i, k] + slope[i, s] lv[k]`` (n, S).

    Where row i is convex (its chord slopes ``(T[k+1] - T[k]) / (lv[k+1] - lv[k])`` are
    non-decreasing), ``T[k] + s lv[k]`` changes by ``width_k (chord_k + s)`` from k to k+1, so
    it is unimodal and least at the first k with ``chord_k >= -s`` (``searchsorted``); that
    k and its two neighbours are evaluated with the same arithmetic as the full minimum, so
    rounding near a tie cannot pick a worse level. Other rows take the full minimum.
    """

    def __init__(self, T: np.ndarray, lv: np.ndarray):
        self.T, self.lv = T, lv
        n, m = T.shape
        with np.errstate(invalid="ignore"):
            self.chord = np.diff(T, axis=1) / np.diff(lv)
        self.convex = np.zeros(n, dtype=bool) if m < 3 else (
            np.all(np.isfinite(self.chord), axis=1) & np.all(np.diff(self.chord, axis=1) >= 0, axis=1))

    def support(self, slope: np.ndarray) -> np.ndarray:
        T, lv, m = self.T, self.lv, self.T.shape[1]
        b = np.empty(slope.shape)
        rows = np.flatnonzero(self.convex)
        if len(rows):
            first = np.stack([np.searchsorted(self.chord[i], -slope[i], side="left") for i in rows])
            cand = np.clip(first[:, :, None] + np.arange(-1, 2), 0, m - 1)
            vals = np.take_along_axis(T[rows], cand.reshape(len(rows), -1), axis=1).reshape(cand.shape)
            b[rows] = np.min(vals + slope[rows, :, None] * lv[cand], axis=-1)
        other = np.flatnonzero(~self.convex)
        if len(other):
            b[other] = _support_brute(T[other], lv, slope[other])
        return b


def staircase_support(T: np.ndarray, lv: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """``b[i, s] = min_k T[i, k] + slope[i, s] lv[k]`` (``Staircase``)."""
    return Staircase(T, lv).support(slope)


def thinned(cu: Cuts, n_lines: int) -> Cuts:
    """``cu`` with about ``n_lines`` of its channel lines per task (evenly spaced in the slope
    order, slope 0 and the steepest kept): still valid under-estimators, a smaller program."""
    keep = np.unique(np.round(np.linspace(0, cu.slope.shape[1] - 1, max(2, n_lines))).astype(int))
    return replace(cu, slope=cu.slope[:, keep], b=cu.b[:, keep])


def near_price(cu: Cuts, lam, n_lines: int) -> Cuts:
    """``cu`` with, per row, slope 0 and the ``n_lines`` lines whose slopes are nearest to
    ``lam`` (a price, or one per row: a pair's UAV's) in log scale: at channel price ``lam``
    a task's channel sits where the staircase falls at rate ``lam``, so those lines carry
    the model there; all stay valid lines."""
    S = cu.slope.shape[1]
    if n_lines + 1 >= S:
        return cu
    price = np.log(np.maximum(np.asarray(lam, dtype=float), 1e-300))
    with np.errstate(divide="ignore"):
        dist = np.abs(np.log(cu.slope[:, 1:]) - (price[:, None] if price.ndim else price))
    nearest = np.sort(np.argsort(dist, axis=1, kind="stable")[:, :n_lines], axis=1) + 1
    keep = np.concatenate([np.zeros((len(nearest), 1), dtype=int), nearest], axis=1)
    return replace(cu, slope=np.take_along_axis(cu.slope, keep, axis=1), b=np.take_along_axis(cu.b, keep, axis=1))


def cuts(scenario: Scenario, pt: PerTask, n_channel: int = 128, n_uav: int = 32) -> Cuts:
    """Supporting lines of the channel staircase (per pair, geometric slopes spanning its
    chord slopes, plus slope 0) and tangents of the UAV compute cost (``n_uav`` points, the
    pair's task's)."""
    p = scenario.params
    lv = pt.levels
    T = np.where(pt.can[:, None], pt.offload, 0.0)
    width = np.diff(lv[:-1])
    drop = T[:, 1:-1] - T[:, 2:]
    chord = np.divide(drop, width, out=np.zeros_like(drop), where=width > 0)  # C_min == C_max: one level
    lo = np.maximum(np.min(chord, axis=1), 1e-12)
    hi = np.maximum(np.max(chord, axis=1), lo * (1 + 1e-9))
    frac = np.linspace(0.0, 1.0, n_channel - 1)
    slope = np.concatenate([np.zeros((len(T), 1)), lo[:, None] * (hi / lo)[:, None] ** frac], axis=1)
    b = staircase_support(T[:, 1:], lv[:-1], slope)
    f0 = np.linspace(p.f_uav_min, p.f_uav_max, n_uav) / 1e9
    c = scenario.c[pt.task][:, None] / 1e9
    kap = p.kappa_uav * 1e27
    value = costs.weighted(costs.compute(c, f0, kap), p.eps)
    rising, falling = costs.compute_slope(c, f0, kap, p.eps)
    deriv = rising - falling
    return Cuts(slope=slope, b=b, C_hi=float(lv[-2]), f0=f0, tangent_value=value, tangent_slope=deriv)
