"""CA: PSO (Algorithm 1) plus the paper's Gamma channel rule (docs/model.md section 8, paper eq. 1).

Every particle is decoded and repaired as in PSO; then the channels of its offloaded
tasks (the tasks that use channels, after repair) are set by

    w_ij = beta^alpha / Gamma(alpha) * s_ij^(alpha-1) * exp(-beta s_ij),   s_ij in Mbit,
    C_ij = N_c w_ij / sum_{offloaded} w,

alpha = beta = 2 (the paper prints ``e^{+beta s}``, a typo: docs/model.md), so all ``N_c``
channels go to the tasks that transmit, and finally projected onto ``[C_min, C_max]``
keeping the sum at ``N_c`` (``project_onto_budget``). Local tasks get 0 channels. A fleet
shares each UAV's ``N_c`` channels among the tasks offloaded through it (docs/model.md
section 12).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache, partial

import numpy as np

from formulations.core.jit import njit
from formulations.core.model import Scenario, as_rows, pairwise_sum, read_only, zero_uavs
from formulations.core.result import Callback, SolveResult
from formulations.core.ranges import Range
from formulations.core.settings import setting
from heuristics.assignment import pso, replay

#: The Gamma rule's shape and rate.
GAMMA = Range(lo=0.0, hi=20.0, lo_open=True)


@dataclass(frozen=True, kw_only=True)
class CaSettings(pso.PsoSettings):
    """PSO's settings plus the Gamma rule's shape ``alpha`` and rate ``beta`` (paper: 2, 2)."""

    alpha: float = setting(2.0, GAMMA)
    beta: float = setting(2.0, GAMMA)


def gamma_weights(s_mbit, alpha: float, beta: float) -> np.ndarray:
    """Paper eq. (1): ``w = beta^alpha / Gamma(alpha) s^(alpha-1) exp(-beta s)``, s in Mbit."""
    s = np.asarray(s_mbit, dtype=float)
    return _gamma_scale(alpha, beta) * s ** (alpha - 1.0) * np.exp(-beta * s)


@lru_cache(maxsize=8)
def _gamma_scale(alpha: float, beta: float) -> float:
    """``beta^alpha / Gamma(alpha)`` (scipy's Gamma), once per shape and rate."""
    from scipy.special import gamma as gamma_fn

    return beta**alpha / gamma_fn(alpha)


def project_onto_budget(values, used, lower: float, upper: float, total: float) -> np.ndarray:
    """Euclidean projection of each row's used entries onto ``{lower <= C <= upper, sum C = total}``.

    The projection is ``clip(C + tau, lower, upper)`` with ``tau`` solving
    ``g(tau) = sum clip(C + tau) = total``; ``g`` is piecewise linear and non-decreasing with
    breakpoints ``a_i = lower - C_i`` (entry i leaves ``lower``) and ``b_i = upper - C_i``
    (it reaches ``upper``). With the breakpoints of a row sorted, ``g`` at the k-th one is

        g(t_k) = lower #{a_i > t_k} + upper #{b_i <= t_k} + sum_{a_i <= t_k < b_i} (C_i + t_k),

    running counts and sums over the sorted events (O(n log n) per row, ``_project_rows``);
    ``tau`` is found exactly by interpolating in the segment where ``g`` first reaches
    ``total``. If ``m upper <= total`` every used entry is ``upper``; if ``m lower >= total``
    every used entry is ``lower``. Unused entries are returned unchanged. Rows (..., n).
    """
    v = np.asarray(values, dtype=float)
    used = np.broadcast_to(np.asarray(used, dtype=bool), v.shape)
    if v.shape[-1] == 0:
        return v.copy()
    rows = np.ascontiguousarray(v.reshape(-1, v.shape[-1]))
    out = _project_rows(rows, np.ascontiguousarray(used.reshape(rows.shape)), float(lower), float(upper), float(total))
    return out.reshape(v.shape)


@njit(cache=True)
def _project_rows(v, used, lower, upper, total):  # pragma: no cover - compiled
    """``project_onto_budget`` on rows (R, n): per row, the stable sort of the 2n breakpoints,
    the running ``g(t_k)`` up to the first ``g >= total``, the interpolated ``tau``."""
    R, n = v.shape
    out = v.copy()
    bp = np.empty(2 * n)
    t_live = np.empty(2 * n)
    g = np.empty(2 * n)
    for i in range(R):
        m = 0
        for k in range(n):
            if used[i, k]:
                m += 1
                bp[k], bp[n + k] = lower - v[i, k], upper - v[i, k]
            else:
                bp[k], bp[n + k] = np.inf, np.inf
        order = np.argsort(bp, kind="mergesort")
        n_in = n_out = 0
        sum_in = sum_out = 0.0
        hit = -1
        for j in range(2 * n):
            o = order[j]
            t = bp[o]
            live = np.isfinite(t)
            if live:
                if o < n:
                    n_in += 1
                    sum_in += v[i, o]
                else:
                    n_out += 1
                    sum_out += v[i, o - n]
            t_live[j] = t if live else 0.0
            g[j] = (lower * (m - n_in) + upper * n_out + (sum_in - sum_out) + t_live[j] * (n_in - n_out)
                    if live else np.inf)
            if g[j] >= total:
                hit = j
                break
        i_hi = max(hit, 0)
        i_lo = max(i_hi - 1, 0)
        t_lo, t_hi, g_lo, g_hi = t_live[i_lo], t_live[i_hi], g[i_lo], g[i_hi]
        slope = (t_hi - t_lo) / (g_hi - g_lo) if g_hi > g_lo else 0.0
        tau = t_lo if g_lo >= total else t_lo + (total - g_lo) * slope
        for k in range(n):
            if not used[i, k]:
                continue
            if m * upper <= total:
                out[i, k] = upper
            elif m * lower >= total:
                out[i, k] = lower
            else:
                out[i, k] = min(max(v[i, k] + tau, lower), upper)
    return out


def gamma_channels(scenario: Scenario, offloaded: np.ndarray, uav: np.ndarray | None = None, *, alpha: float = 2.0,
                   beta: float = 2.0) -> np.ndarray:
    """CA's channels (P, n) for the offloaded tasks (P, n) of each candidate; 0 elsewhere.

    Per row and UAV (``uav`` (P, n), each task's; None: UAV 0): the weights ``w`` of the tasks
    offloaded through it (0 elsewhere), the shares ``w / sum w`` (``1 / m`` each when the sum
    is not positive), ``N_c`` times them projected onto its budget
    (``project_onto_budget``). One compiled pass (``_gamma_rows``) with numpy's floats: the
    weights from ``gamma_weights``, ``sum w`` in numpy's pairwise order."""
    p = scenario.params
    off = np.asarray(offloaded, dtype=bool)
    if off.shape[-1] == 0:
        return np.zeros(off.shape)
    rows = as_rows(off)
    uav = zero_uavs(off.shape) if uav is None else np.asarray(uav, np.int64)
    groups = as_rows(uav if uav.shape == off.shape else np.broadcast_to(uav, off.shape))
    w = read_only(np.ascontiguousarray(gamma_weights(scenario.s / 1e6, alpha, beta), dtype=float))
    C = _gamma_rows(rows, groups, scenario.n_uav, w, float(p.N_c), float(p.C_min), float(p.C_max))
    return C.reshape(off.shape)


@njit(cache=True)
def _gamma_rows(offloaded, uav, U, weights, N_c, C_min, C_max):  # pragma: no cover - compiled
    """``gamma_channels`` on rows (R, n), UAV by UAV: ``np.where(offloaded & (uav == u),
    weights, 0)``, its sum, the shares, ``N_c`` times them through ``_project_rows``, 0 where
    not offloaded."""
    R, n = offloaded.shape
    values = np.zeros((R, n))
    w = np.empty(n)
    for r in range(R):
        for u in range(U):
            m = 0
            for i in range(n):
                if offloaded[r, i] and uav[r, i] == u:
                    w[i] = weights[i]
                    m += 1
                else:
                    w[i] = 0.0
            total = 0.0 + pairwise_sum(w, 0, n)
            for i in range(n):
                if uav[r, i] == u:
                    share = w[i] / total if total > 0 else 1.0 / max(m, 1)
                    values[r, i] = N_c * share
    C = values
    for u in range(U):
        C = _project_rows(C, offloaded & (uav == u), C_min, C_max, N_c)
    for r in range(R):
        for i in range(n):
            if not offloaded[r, i]:
                C[r, i] = 0.0
    return C


def solve(scenario: Scenario, *, at=None, settings: CaSettings | None = None, rng=None, callback: Callback | None = None,
          on_scored=None, memo=None) -> SolveResult:
    """CA on one batch at UAV position ``at`` (default: the UAV start); ``on_scored``, ``memo``: ``pso.run``."""
    settings = settings or CaSettings()
    rule = partial(gamma_channels, alpha=settings.alpha, beta=settings.beta)
    return pso.run(scenario, at=at, settings=settings, rng=rng, callback=callback, method="ca", channel_rule=rule,
                   on_scored=on_scored, memo=memo)


def replayer(scenario: Scenario, *, settings: CaSettings | None = None, seed: int, callback=None) -> replay.TracedReplay:
    """The traced solves of this method at fixed ``seed`` (the ``replay`` capability,
    ``heuristics.assignment.replay``: CA is a PSO run, so its comparisons are ``pso.comparisons``)."""
    return replay.TracedReplay(solve, scenario, settings=settings or CaSettings(), seed=seed,
                               comparisons=pso.comparisons, callback=callback)
